"""The pose track of an event stream: receiver (mode 3) -> certified LED positions -> PnP per window.

``decode_observations`` runs the receiver over event chunks and collects the LED-ID-certified
positions (``track.py``). ``estimate`` solves one pose every ``step_us`` where observations exist:
each LED's position is the mean of its samples within ``window_us`` around the time; fewer than 3
LEDs give a ``too-few`` entry (a gap), and the status of ``solve.solve`` says whether a pose is good.
``summary`` gives the totals (Fig. 8: the rotation about the yaw axis and the altitude).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from npulse.protocol.errors import EncodeError

from .camera import CameraModel
from .errors import PoseError
from .layout import Layout, check_codebook
from .solve import GOOD, Pose, solve
from .track import ObservationCollector, Observations, positions_at

WINDOW_US = 20_000
STEP_US = 10_000
CONTINUITY_US = 2_000_000


def decode_observations(chunks, codebook, config=None, max_message_us: int | None = None):
    """(Observations, receiver) from an iterable of EVENT_DTYPE chunks."""
    from npulse.host.receiver import Receiver, ReceiverConfig

    cfg = config or ReceiverConfig(leds=codebook.link.leds)
    rx = Receiver(codebook, cfg)
    col = ObservationCollector() if max_message_us is None else ObservationCollector(max_message_us)
    for ev in chunks:
        col.add_messages(rx.feed(ev))
        col.see_tracks(rx.tracker.tracks)
    col.add_messages(rx.flush())
    col.see_tracks(rx.tracker.tracks)
    return col.result(), rx


def observations_from_file(path, codebook, detector: str = "grid", fmt: str | None = None,
                           detector_weights=None):
    """(Observations, receiver, file meta) of an event file decoded in mode 3."""
    from npulse.host.events.open import iter_events
    from npulse.host.receiver import ReceiverConfig

    with iter_events(path, fmt=fmt) as stream:
        meta = dict(stream.meta)
        cfg = ReceiverConfig(detector=detector, detector_weights=detector_weights, leds=codebook.link.leds)
        geom = meta.get("geometry")
        if geom:
            cfg = replace(cfg, width=int(geom[0]), height=int(geom[1]))
        obs, rx = decode_observations(stream, codebook, cfg)
    return obs, rx, meta


def estimate(obs: Observations, layout: Layout, cam: CameraModel, window_us: int = WINDOW_US,
             step_us: int = STEP_US, continuity_us: int = CONTINUITY_US, max_reproj_px: float = 2.0) -> list[Pose]:
    """One ``Pose`` per ``step_us`` at which some LED was observed (see module doc)."""
    if window_us <= 0 or step_us <= 0:
        raise PoseError("window and step must be positive")
    unknown = sorted(set(obs.ids()) - set(layout.ids))
    if unknown:
        raise PoseError(f"{layout.path}: decoded LED IDs {', '.join(map(str, unknown))} are not in the layout")
    times = set()
    for a in obs.by_id.values():
        times.update((np.round(a[:, 0] / step_us).astype(np.int64) * step_us).tolist())
    out: list[Pose] = []
    prev: Pose | None = None
    for t in sorted(times):
        ids, pts, conflicts = positions_at(obs, t, window_us / 2)
        p = solve(layout, ids, pts, cam, t, prev if prev is not None and t - prev.t_us <= continuity_us else None,
                  max_reproj_px=max_reproj_px)
        if conflicts:
            p.reason = (p.reason + "; " if p.reason else "") + "conflicting positions for LED " + ", ".join(
                map(str, conflicts))
        out.append(p)
        if p.good:
            prev = p
    return out


def summary(poses: list[Pose]) -> dict:
    counts: dict[str, int] = {}
    for p in poses:
        counts[p.status] = counts.get(p.status, 0) + 1
    good = [p for p in poses if p.status in GOOD]
    d = {"times": len(poses), "good": len(good), "status": counts}
    if good:
        yaw = np.unwrap(np.radians([p.angles()[2] for p in good]))
        alt = np.array([p.t[2] for p in good])
        d.update(first_us=int(good[0].t_us), last_us=int(good[-1].t_us),
                 yaw_start_deg=round(float(np.degrees(yaw[0])), 3),
                 yaw_end_deg=round(float(np.degrees(yaw[-1])), 3),
                 delta_yaw_deg=round(float(np.degrees(yaw[-1] - yaw[0])), 3),
                 altitude_mean_m=round(float(alt.mean()), 4), altitude_min_m=round(float(alt.min()), 4),
                 altitude_max_m=round(float(alt.max()), 4),
                 reproj_median_px=round(float(np.median([p.reproj_px for p in good])), 3))
    return d


def check_inputs(layout: Layout, codebook) -> None:
    """The layout must match the codebook's LEDs, and the codebook must have mode 3 (LED IDs)."""
    check_codebook(layout, codebook)
    try:
        codebook.require_mode(3)
    except EncodeError as exc:
        raise PoseError(str(exc)) from None
