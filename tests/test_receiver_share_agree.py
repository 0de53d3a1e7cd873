"""The rigid-body share moves a dark LED's track only by a motion three or more of the tracks that
pulsed agree on (``TrackConfig.kite_agree_px``, ``Tracker.share``; issue 14, the far UAV points).

UAV at 40 m, t_p 100 µs, seed 6000 at 90.1-91.1 ms: in the copy gap of LEDs 0-2 only LED 3 and two
locked tracks following propeller blades pulsed; the median of the three was the blades' motion
(3 px a step), it carried the dark LEDs' tracks 9 px off in 1 ms and their next copies went to new
tracks (1 of 3 copies agree each: lost)."""

from __future__ import annotations

import numpy as np

from npulse.host.receiver import Receiver, ReceiverConfig
from npulse.host.receiver.detect import Cluster
from npulse.host.receiver.track import Tracker
from npulse.protocol import messages
from npulse.protocol.generated import Paper90Codec
from npulse.protocol.timeline import build_timeline

from receiver_synth import render

CB = Paper90Codec.codebook()


def test_one_led_and_two_blade_tracks_racing_alike_do_not_move_the_dark_leds():
    """Tracker level, the 40 m case's numbers: one LED still, two blade-following tracks 3 px a
    250 µs step the same way. Their median is the blades' motion, but only two tracks moved with it:
    the dark tracks keep their place. Three LEDs moving alike (with 0.3 px of centroid jitter) still
    carry a dark one."""
    tk = Tracker(position_gain=0.6, velocity_gain=0.3, follow_max_dt_us=2_500)
    tk.update([Cluster(100.0, 100.0, 50, 1.0), Cluster(130.0, 110.0, 50, 1.0)], 0)
    dark, other = tk.tracks
    v = 3.0 / 250  # px/µs: 3 px a step
    res = [(660.8 - 560, 369.5 - 260, 0.0, -0.1, 250, 0.0, 0.0),  # LED 3: still
           (120.0, 130.0, 0.2, 0.1, 250, 0.0, v), (90.0, 60.0, -0.1, 0.3, 250, 0.0, v)]  # blades
    tk.share(res, [dark], gain=1.0, within_px=150.0, t_us=250)
    assert (dark.x, dark.y) == (100.0, 100.0)
    loose = Tracker(position_gain=0.6, velocity_gain=0.3, follow_max_dt_us=2_500, kite_agree_px=float("inf"))
    loose.update([Cluster(100.0, 100.0, 50, 1.0)], 0)
    loose.share(res, [loose.tracks[0]], gain=1.0, within_px=150.0, t_us=250)
    assert loose.tracks[0].y > 102.0  # without the agreement the blades' median carries it
    body = [(x, y, rx, 0.0, 250, 1e-3, 0.0) for (x, y), rx in zip([(60.0, 100.0), (100.0, 140.0), (140.0, 100.0)],
                                                                  (0.3, -0.2, 0.0))]
    tk.share(body, [other], gain=1.0, within_px=150.0, t_us=500)
    assert other.x > 130.0 and other.y == 110.0


def _train(start: int, end: int, period: int, t_on: int) -> np.ndarray:
    t = np.arange(start, end, period, dtype=np.int64)
    return np.stack([t, t + t_on], axis=1).reshape(-1)


def _scene(seed: int = 0):
    """One LED sends a mode-2 value (three copies, copy gaps G); a LED of its body 40 px away pulses
    all along, still; two emitters 80 px above and below it, each pulse of t_on (good pulses, as a
    blade's passes can be), race the same way at 600 px/s (3 px a 5 ms step) while the value is sent."""
    link = CB.link
    tr = messages.mode2_values(CB, "accelerometer", (0.12, -9.81, 0.53))
    e = build_timeline(CB, [tr]).edges[0] + 100_000
    end = int(e[-1]) + 100_000
    parts = [render([e], [(400.0, 300.0)], seed=seed, noise_hz=0.0)]
    still = _train(50_000, end, 3 * link.t_p, link.t_on)
    parts.append(render([still], [(440.0, 310.0)], seed=seed + 1, noise_hz=0.0))
    race = _train(60_000, end, link.t_p, link.t_on)
    for k, y in enumerate((220.0, 380.0)):
        for i in range(0, race.size, 2):
            x = 330.0 + 600e-6 * (race[i] - 60_000)  # px: 600 px/s to the right
            parts.append(render([race[i:i + 2]], [(x, y)], seed=seed + 10 + i + 100_000 * k, noise_hz=0.0))
    parts.append(render([np.zeros(0, dtype=np.int64)], [(0, 0)], seed=seed, t_end=end))
    ev = np.concatenate(parts)
    return tr.per_led[0], ev[np.argsort(ev["t"], kind="stable")]


def test_a_leds_copies_stay_on_its_track_while_two_racers_and_one_still_led_pulse():
    """From events: the value's three copies land on one track and agree; without the agreement
    (``kite_agree_px`` = inf) the racers' median carries its track off in the copy gaps and the value
    is lost."""
    want, ev = _scene()

    def ok_values(cfg):
        rx = Receiver(CB, cfg)
        msgs = [m for m in rx.feed(ev) + rx.flush() if m.kind == "led" and len(m.symbols) >= 3]
        return [(m.symbols, m.agree) for m in msgs if m.status == "ok"]

    assert ok_values(ReceiverConfig()) == [(want, 3)]
    assert (want, 3) not in ok_values(ReceiverConfig(kite_agree_px=float("inf")))
