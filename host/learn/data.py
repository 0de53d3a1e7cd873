"""Detection windows cut from simulated scenarios, with ground truth.

``iter_windows`` runs the simulator and, like the receiver, cuts the stream into steps of
``step_us`` (5 ms), runs the receiver's event filters (high-pass, neighbourhood, hot pixels) with
its configuration, and after every ``stride`` steps yields the detection-kept events of the last
``window_us`` (20 ms): the same events the receiver's detector sees. The truth per LED comes from
the simulator's ``truth["samples"]`` (``led_px`` every 10 ms, interpolated to each event's time):

- ``centre``: the mean true image position of the LED over its events in the window (what a
  perfect detector would report; the LED moves up to ~1 px in a window on the UAV), or the true
  position at the window's middle when it has no events;
- ``visible``: in the image and at least ``vis_min`` of its (detection-kept) events in the window.

LED events are told apart by the simulator's event source and assigned to the nearest LED.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, replace

import numpy as np

from npulse.host.events.dtype import EVENT_DTYPE
from npulse.host.receiver.config import ReceiverConfig
from npulse.host.receiver.filters import HotPixelCensus, PixelState, filter_events
from npulse.host.receiver.receiver import Receiver

from .errors import LearnError

VIS_MIN = 8  # detection-kept events of a LED in a window for it to count as visible
ASSIGN_PX = 8.0  # a LED-source event farther than this from every LED is not assigned


@dataclass
class Window:
    scenario: str
    seed: int
    t_end_us: int
    x: np.ndarray  # detection-kept events of the window (uint16)
    y: np.ndarray
    t: np.ndarray  # int64 µs
    centre: np.ndarray  # (P, 2) px
    visible: np.ndarray  # (P,) bool
    led_events: np.ndarray  # (P,) int
    width: int
    height: int


def _interp_truth(ts: np.ndarray, px: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Linear interpolation of (n, P, 2) samples at times t -> (len(t), P, 2)."""
    i = np.clip(np.searchsorted(ts, t, side="right") - 1, 0, ts.size - 2)
    f = ((t - ts[i]) / (ts[i + 1] - ts[i]))[:, None, None]
    return px[i] * (1 - f) + px[i + 1] * f


def iter_windows(scenario, seed: int = 0, duration_s: float = 2.0, stride: int = 2,
                 cfg: ReceiverConfig | None = None, vis_min: int = VIS_MIN, skip_us: int = 20_000):
    """Yield ``Window`` objects every ``stride`` steps (after the first ``skip_us``)."""
    from npulse.host.sim import World

    world = World(scenario, seed, duration_s)
    W, H = world.cam.width, world.cam.height
    cfg = replace(cfg or ReceiverConfig(), width=W, height=H, scheme=world.scn.scheme, detector="grid")
    cfg = Receiver(world.cb, cfg).cfg  # the receiver's own resolution of derived settings (high-pass)
    truth = world.truth()
    s = truth["samples"]
    ts = np.asarray(s["t_us"], dtype=np.float64)
    px = np.asarray(s["led_px"], dtype=np.float64)
    inside = np.asarray(s["led_in_image"], dtype=bool)
    P = px.shape[1]
    pixels = PixelState(W, H)
    hot = HotPixelCensus(pixels, cfg.hot_pixel_period_us, cfg.hot_pixel_ratio, cfg.hot_pixel_min)
    n_hist = max(1, cfg.detect_window_us // cfg.step_us)
    steps: deque = deque()
    step = 0
    pend_ev = np.zeros(0, dtype=EVENT_DTYPE)
    pend_src = np.zeros(0, dtype=np.int8)

    def run_step(ev, src, k):
        hot.tick(k * cfg.step_us)
        _, keep_det, _ = filter_events(ev, pixels, cfg, hot)
        steps.append((ev[keep_det], src[keep_det]))
        if len(steps) > n_hist:
            steps.popleft()

    def make_window(k):
        ev = np.concatenate([e for e, _ in steps])
        src = np.concatenate([q for _, q in steps])
        t_end = (k + 1) * cfg.step_us
        t_mid = t_end - cfg.detect_window_us / 2
        led = src == 0
        counts = np.zeros(P, dtype=np.int64)
        centre = _interp_truth(ts, px, np.array([t_mid]))[0]
        if led.any():
            tl = ev["t"][led].astype(np.float64)
            pos = _interp_truth(ts, px, tl)  # (n, P, 2)
            d = np.hypot(pos[..., 0] - ev["x"][led][:, None], pos[..., 1] - ev["y"][led][:, None])
            near = np.argmin(d, axis=1)
            ok = d[np.arange(d.shape[0]), near] <= ASSIGN_PX
            for p in range(P):
                sel = ok & (near == p)
                counts[p] = int(sel.sum())
                if counts[p]:
                    centre[p] = pos[sel, p].mean(axis=0)
        j = min(int(round(t_mid / (ts[1] - ts[0]))), ts.size - 1)
        vis = (counts >= vis_min) & inside[j]
        return Window(str(truth["scenario"]), int(seed), int(t_end), ev["x"].copy(), ev["y"].copy(),
                      ev["t"].copy(), centre, vis, counts, W, H)

    for ev, src in world.iter_events(with_source=True):
        ev = np.concatenate((pend_ev, ev))
        src = np.concatenate((pend_src, src))
        t = ev["t"]
        while True:
            end = (step + 1) * cfg.step_us
            i = int(np.searchsorted(t, end, side="left"))
            if i == t.size:
                break
            run_step(ev[:i], src[:i], step)
            ev, src, t = ev[i:], src[i:], t[i:]
            if (step + 1) * cfg.step_us >= skip_us + cfg.detect_window_us and step % stride == 0:
                yield make_window(step)
            step += 1
        pend_ev, pend_src = ev, src


def parse_scenarios(spec) -> list[str]:
    """A comma-separated list (or list) of scenario names; 'uav' and 'lab' name the groups."""
    from npulse.host.sim import SCENARIOS

    names = spec.split(",") if isinstance(spec, str) else list(spec)
    out = []
    for n in (s.strip() for s in names):
        if not n:
            continue
        if n == "uav":
            out += ["uav-mode1", "uav-mode2", "uav-mode3"]
        elif n == "lab":
            out += LAB_DEFAULT
        elif n in SCENARIOS:
            out.append(n)
        else:
            raise LearnError(f"unknown scenario {n!r} (see `npulse simulate --list`; or 'uav', 'lab')")
    if not out:
        raise LearnError("no scenarios given")
    return out


LAB_DEFAULT = ["indoor-dark", "indoor-lamps", "outdoor-d2", "outdoor-d4", "outdoor-d6", "outdoor-d8",
               "outdoor-d10", "outdoor-d12", "outdoor-d15"]
