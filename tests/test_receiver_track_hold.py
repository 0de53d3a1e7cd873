"""A LED's track keeps its place while its LED is dark (issues 12 and 14): it is moved by its body's
motion (``Tracker.share``: the motion of the LEDs that pulse, not a sum of their filters'
corrections) and by its own LED's bursts, never by clusters (``TrackConfig.hold_dark``)."""

from __future__ import annotations

import numpy as np

from npulse.host.receiver.detect import Cluster
from npulse.host.receiver.track import Tracker

STEP = 5_000


def _pulse(tk: Tracker, tr, true_xy, noise, t):
    """What the receiver's ``_move_tracks`` does for a track whose LED pulsed in the step at ``t``:
    its residual for the body share, then the alpha-beta step towards its burst centroid."""
    px, py = tr.predict(t)
    mx, my = true_xy[0] + noise[0], true_xy[1] + noise[1]
    res = (px, py, mx - px, my - py, t - tr.t_us, tr.vx, tr.vy)
    tk.follow(tr, mx, my, t)
    return res


def test_a_dark_leds_track_is_not_carried_off_by_its_neighbours_centroid_jitter():
    """uav-mode2 seed 1 at 6.36 s: the body hovers (~15 px/s), two LEDs 40 and 85 px away pulse,
    one or the other in a step, their burst centroids jittering by ~1 px; LED 2 is dark for its 30 ms
    copy gap. Its track must stay on the LED (within its disc's centred radius): before, it summed the
    neighbours' velocity corrections (b r / dt, 60 px/s per px of jitter) and was carried 10 px off."""
    rng = np.random.default_rng(1)
    tk = Tracker(position_gain=0.6, velocity_gain=0.3, follow_max_dt_us=50_000)
    tk.update([Cluster(754.0, 338.0, 50, 1.0), Cluster(707.0, 300.0, 50, 1.0), Cluster(790.0, 324.0, 50, 1.0)], 0)
    a, b, dark = sorted(tk.tracks, key=lambda tr: tr.x)[1], sorted(tk.tracks, key=lambda tr: tr.x)[0], \
        max(tk.tracks, key=lambda tr: tr.x)
    worst = 0.0
    for k in range(1, 40):  # 200 ms: longer than a copy gap, as a lock lasts
        t = k * STEP
        who = [a, b] if k % 3 == 0 else ([a] if k % 2 else [b])
        res = [_pulse(tk, tr, (754.0, 338.0) if tr is a else (707.0, 300.0), rng.normal(0.0, 1.0, 2), t)
               for tr in who]
        tk.share(res, [dark], gain=1.0, within_px=150.0, t_us=t)
        worst = max(worst, float(np.hypot(*(np.array(dark.predict(t)) - (790.0, 324.0)))))
    assert worst < 3.0  # the disc's centred pixels: max(2, 0.6 x 5 px)


def test_a_dark_led_track_moves_with_its_body():
    """The body moves at 300 px/s: the three LEDs that pulse show it, and the dark one goes with them."""
    tk = Tracker(position_gain=0.6, velocity_gain=0.3, follow_max_dt_us=50_000)
    tk.update([Cluster(100.0, 100.0, 50, 1.0), Cluster(140.0, 100.0, 50, 1.0), Cluster(100.0, 140.0, 50, 1.0),
               Cluster(60.0, 100.0, 50, 1.0)], 0)
    dark = next(tr for tr in tk.tracks if tr.x == 140.0)
    pulsing = [tr for tr in tk.tracks if tr is not dark]
    v = 300e-6  # px/µs
    for k in range(1, 41):
        t = k * STEP
        res = [_pulse(tk, tr, (tr.history[0][1] + v * t, tr.history[0][2]), (0.0, 0.0), t) for tr in pulsing]
        tk.share(res, [dark], gain=1.0, within_px=150.0, t_us=t)
    assert abs(dark.x - (140.0 + v * 40 * STEP)) < 1.5 and abs(dark.y - 100.0) < 0.5


def test_a_dark_leds_track_is_not_dragged_by_clutter_clusters():
    """Fast link, UAV at 20 m (t_p 100 µs): a LED is dark ~45 ms between transmissions, longer than
    its lock; propeller clusters pass 6-9 px from it. Its track (it has shown good pulses) stays where
    its LED is; the clutter gets tracks of its own. Before, the clusters moved it off (10 px gate) and
    the LED's next transmission was split over new tracks."""
    tk = Tracker(gate_px=10.0, lock_us=12_500, merge_px=4.0, tentative_timeout_us=5_000,
                 reacquire_after_us=10_000, hold_dark=True)
    tk.update([Cluster(500.0, 400.0, 50, 1.0)], 0)
    led = tk.tracks[0]
    led.last_good_us = 0  # its LED pulsed; dark from here on
    for k in range(1, 60):
        t = k * 250
        tk.update([Cluster(507.0 + 2.0 * np.sin(k / 5.0), 400.0 + (k % 7) - 3.0, 40, 1.5)], t)
    assert led in tk.tracks and (led.x, led.y) == (500.0, 400.0)
    assert any(tr is not led for tr in tk.tracks)  # the clutter is tracked apart
    off = Tracker(gate_px=10.0, lock_us=12_500, merge_px=4.0, tentative_timeout_us=5_000,
                  reacquire_after_us=10_000, hold_dark=False)
    off.update([Cluster(500.0, 400.0, 50, 1.0)], 0)
    off.tracks[0].last_good_us = 0
    for k in range(1, 60):
        off.update([Cluster(507.0 + 2.0 * np.sin(k / 5.0), 400.0 + (k % 7) - 3.0, 40, 1.5)], k * 250)
    assert abs(off.tracks[0].x - 500.0) > 3.0  # without the rule the clusters drag it


def test_one_clutter_track_racing_beside_one_led_does_not_move_the_dark_leds():
    """Fast link, UAV at 20 m (t_p 100 µs, 250 µs steps; tuning seed 5000 at 13.6 ms): in a step only
    one LED and one locked clutter track following a blade (2-3 px a step) pulsed; the median of two
    is their mean, and it moved three dark LEDs' tracks 4 px in one step, in their first copy. A median
    of fewer than three tracks decides nothing: the dark tracks keep their place."""
    tk = Tracker(position_gain=0.6, velocity_gain=0.3, follow_max_dt_us=2_500)
    tk.update([Cluster(512.0, 465.0, 50, 1.0), Cluster(548.0, 523.0, 50, 1.0), Cluster(535.0, 406.0, 50, 1.0),
               Cluster(561.0, 463.0, 50, 1.0)], 0)
    led, blade = tk.tracks[0], tk.tracks[1]
    dark = tk.tracks[2:]
    for k in range(1, 9):
        t = k * 250
        res = [_pulse(tk, led, (512.0, 465.0), (0.1, -0.1), t),
               _pulse(tk, blade, (548.0 - 2.5 * k, 523.0 - 2.5 * k), (0.0, 0.0), t)]
        tk.share(res, dark, gain=1.0, within_px=150.0, t_us=t)
    for tr, xy in zip(dark, [(535.0, 406.0), (561.0, 463.0)]):
        assert np.hypot(tr.x - xy[0], tr.y - xy[1]) < 0.5


def test_a_leds_copies_stay_on_its_track_while_two_neighbours_pulse_with_jitter():
    """The uav-mode2 seed 1 class (z at 6.2 s) from small event arrays: one LED sends a value (three
    copies, 30 ms copy gaps); two LEDs of its body 40-80 px away pulse all along, each pulse's blob
    jittering by ~1 px. Before, the dark LED's track summed the two's velocity corrections in its copy
    gaps, drifted off and its copies split over two tracks (1 of 3 agree each: lost); now all three
    copies land on one track and agree."""
    from npulse.host.receiver import Receiver, ReceiverConfig
    from npulse.protocol import messages
    from npulse.protocol.generated import Paper90Codec
    from npulse.protocol.timeline import build_timeline

    from receiver_synth import render

    cb = Paper90Codec.codebook()
    link = cb.link
    tr = messages.mode2_values(cb, "accelerometer", (0.12, -9.81, 0.53))
    e = build_timeline(cb, [tr]).edges[0] + 100_000
    end = int(e[-1]) + 100_000
    train = np.arange(50_000, end, 3 * link.t_p, dtype=np.int64)
    train = np.stack([train, train + link.t_on], axis=1).reshape(-1)
    rng = np.random.default_rng(0)
    parts = [render([e], [(400.0, 300.0)], seed=0, noise_hz=0.0)]
    for k, base in enumerate([(440.0, 310.0), (380.0, 360.0)]):
        for i in range(0, train.size, 2):
            pos = (base[0] + rng.normal(0, 1.0), base[1] + rng.normal(0, 1.0))
            parts.append(render([train[i:i + 2]], [pos], seed=i + 100_000 * k, noise_hz=0.0))
    parts.append(render([np.zeros(0, dtype=np.int64)], [(0, 0)], seed=0, t_end=end))
    ev = np.concatenate(parts)
    ev = ev[np.argsort(ev["t"], kind="stable")]
    rx = Receiver(cb, ReceiverConfig())
    msgs = [m for m in rx.feed(ev) + rx.flush() if m.kind == "led" and len(m.symbols) >= 3]
    ok = [m for m in msgs if m.status == "ok"]
    assert [(m.symbols, m.agree) for m in ok] == [(tr.per_led[0], 3)]


def _mode1_with_blade_followers():
    """Four LEDs 40 px apart send one mode-1 value (three copies, 30 ms copy gaps: all four are dark
    together in each gap). Three clutter sources 50-90 px from them blink 1.4 ms ON / 1.4 ms OFF (not
    a good pulse, t_on ± 25 %; every pixel's intervals in the detection band, no sweep) and each
    shows one good pulse (t_on) 14-18 ms before copy 1 ends — locked clutter tracks, as a stray good
    pulse makes beside the blades — then race off at 0.5 px/ms through the copy gap, their tracks
    following their bursts."""
    from npulse.protocol import messages
    from npulse.protocol.generated import Paper90Codec
    from npulse.protocol.timeline import build_timeline

    from receiver_synth import render

    cb = Paper90Codec.codebook()
    L = cb.link
    tr = messages.mode1_value(cb, "accelerometer", "x", 0.53)
    e = build_timeline(cb, [tr]).edges[0] + 100_000
    dark = e[2::2] - e[1:-1:2]
    gap0 = int(e[1::2][np.flatnonzero(dark >= L.t_off + L.G - 2 * L.jitter_us)[0]])  # copy 1's last fall
    leds = [(400.0, 300.0), (440.0, 300.0), (400.0, 340.0), (440.0, 340.0)]
    parts = [render([e] * 4, leds, seed=0, noise_hz=0.0)]
    v = (0.4e-3, 0.3e-3)  # px/µs
    for k, (cx, cy) in enumerate([(360.0, 240.0), (480.0, 250.0), (350.0, 390.0)]):
        good_at = gap0 - 18_000 + 2_000 * k  # apart: their one-pulse messages do not overlap (no vote)
        t, i = gap0 - 60_000, 0
        while t < gap0 + L.G:
            if abs(t - good_at) < 1_400:
                a, b, t = good_at, good_at + L.t_on, good_at + L.t_on + 1_400
            else:
                a, b, t = t, t + 1_400, t + 2_800
            mv = max(0, a - gap0)
            pos = (cx + v[0] * mv, cy + v[1] * mv)
            parts.append(render([np.array([a, b], dtype=np.int64)], [pos], seed=1000 + 100 * k + i, noise_hz=0.0))
            i += 1
    parts.append(render([np.zeros(0, dtype=np.int64)], [(0, 0)], seed=0, t_end=int(e[-1]) + 100_000))
    ev = np.concatenate(parts)
    return cb, tr.per_led[0], ev[np.argsort(ev["t"], kind="stable")]


def test_blade_followers_do_not_carry_the_dark_leds_off_in_a_mode1_copy_gap():
    """uav-mode1-near-props tuning seed 1020 (0.62 and 1.80 s) from a small event array: in a mode-1
    copy gap every LED is dark, so the only tracks whose bursts moved were clutter tracks locked by a
    stray good pulse; their median (three of them, within ``kite_px``) carried the four dark LEDs'
    tracks off, the next copies fell outside their discs and went to new tracks (each LED's copies
    split: 1 of 3 agree on every track). A track's bursts measure its body's motion only while its
    LED is pulsing — a good pulse within the longest dark inside a copy (``Receiver._pulsing_window``)
    — so now every LED keeps its three copies on one track."""
    from npulse.host.receiver import Receiver, ReceiverConfig

    cb, want, ev = _mode1_with_blade_followers()
    rx = Receiver(cb, ReceiverConfig())
    L = rx.cb.link  # the receiver's link: its jitter tolerance J (config.LINK_RULES)
    assert rx._within_tx == L.t_off + L.B + L.t_on + 4 * L.jitter_us  # 13.8 ms (J = 450 µs)
    msgs = rx.feed(ev) + rx.flush()
    led = [m for m in msgs if m.kind == "led" and len(m.symbols) >= 3]
    assert sorted((m.symbols, m.status, m.agree) for m in led) == [(want, "ok", 3)] * 4
    assert all(m.symbols == want for m in msgs if m.status == "ok" and len(m.symbols) >= 3)


def test_the_pulsing_window_keeps_the_transmission_span_where_copies_hold_long_darks():
    """Fixed frames and the ASCII baseline hold darks longer than a symbol gap inside a copy: their
    window stays t_off + G + 2J; dynamic timing's is t_off + B + t_on + 4J."""
    from npulse.host.receiver import Receiver
    from npulse.protocol.generated import Paper90Codec

    L = Paper90Codec.codebook().link
    assert Receiver._pulsing_window(L, "dynamic") == L.t_off + L.B + L.t_on + 4 * L.jitter_us
    for scheme in ("fixed", "ascii"):
        assert Receiver._pulsing_window(L, scheme) == L.t_off + L.G + 2 * L.jitter_us
