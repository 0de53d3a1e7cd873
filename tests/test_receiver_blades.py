"""A LED kept apart from a propeller blade a few pixels away (issue 12 item 2): the per-pixel sweep
rule (host/receiver/sweeps.py), proven tracks (track.py ``Tracker.proven``), the dark gate
(darkgate.py) and votes within one transmission (transmissions.py), on small synthetic arrays."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings, strategies as st

from npulse.host.receiver import Receiver, ReceiverConfig
from npulse.host.receiver.stream_decode import StreamDecoder
from npulse.host.receiver.sweeps import SweepMask
from npulse.protocol import messages
from npulse.protocol.generated import Paper90Codec
from npulse.protocol.timeline import build_timeline

from blade_synth import blade
from receiver_synth import events as _events, render

CB = Paper90Codec.codebook()
LED = (400, 300)


def _sorted(*parts) -> np.ndarray:
    ev = np.concatenate(parts)
    return ev[np.argsort(ev["t"], kind="stable")]


def _message(values, t0_us: int) -> tuple[tuple, np.ndarray]:
    tr = messages.mode2_values(CB, "accelerometer", values)
    return tr.per_led[0], build_timeline(CB, [tr]).edges[0] + t0_us


def _led_beside_blade(gap_px: int, seed: int, values=(0.12, -9.81, 0.53)):
    want, edges = _message(values, 100_000)
    ev = render([edges], [LED], seed=seed)
    return want, _sorted(ev, blade(LED, gap_px, int(ev["t"][-1]), seed=seed))


def _decode(ev, **cfg):
    rx = Receiver(CB, ReceiverConfig(**cfg))
    return rx, rx.feed(ev) + rx.flush()


values = st.tuples(*[st.sampled_from([0.12, -9.81, 0.53, 1.5, -0.25, 3.0])] * 3)


@settings(max_examples=6, deadline=None)
@given(gap=st.sampled_from([1, 2, 4]), seed=st.integers(0, 2**16), vals=values,
       dwell=st.sampled_from([150, 300, 450]))
def test_a_led_beside_a_blade_is_decoded_and_never_misread(gap, seed, vals, dwell):
    want, edges = _message(vals, 100_000)
    ev = render([edges], [LED], seed=seed)
    ev = _sorted(ev, blade(LED, gap, int(ev["t"][-1]), seed=seed, dwell_us=dwell))
    _, msgs = _decode(ev)
    ok = [m for m in msgs if m.status == "ok"]
    assert any(m.symbols == want for m in ok)
    assert all(m.symbols == want for m in ok)  # never a wrong ok


def test_without_the_sweep_rule_a_blade_one_pixel_away_corrupts_the_led():
    """The same scene with the sweep rule off: the blade's pixels, inside the LED's disc, make edges."""
    want, ev = _led_beside_blade(1, seed=0)
    assert any(m.status == "ok" and m.symbols == want for m in _decode(ev)[1])
    assert not any(m.status == "ok" and m.symbols == want for m in _decode(ev, sweep_rule=False)[1])


def test_sweeps_are_per_pixel_and_a_slow_led_tail_is_not_one():
    mask = SweepMask(16, 16, sweep_us=500, hold_max_us=66_000)
    # pixel (1, 1): a blade, OFF then ON 300 µs later, every 5 ms; pixel (5, 5): a LED pulse whose ON
    # events trail for 900 µs (slow pixel) before its fall at 1 ms, then its next rise 1 ms after
    xs, ys, ts, ps = [], [], [], []
    for t0 in range(0, 20_000, 5_000):
        xs += [1, 1]; ys += [1, 1]; ts += [t0, t0 + 300]; ps += [0, 1]
    for t0 in range(0, 20_000, 4_000):
        for dt, p in ((0, 1), (450, 1), (900, 1), (1_000, 0), (1_100, 0)):
            xs.append(5); ys.append(5); ts.append(t0 + dt); ps.append(p)
    ev = _sorted(_events(xs, ys, ts, ps))
    clutter = mask.run(ev, np.ones(ev.size, dtype=bool))
    blade_px = ev["x"] == 1
    assert clutter[blade_px & (ev["t"] > 5_300)].all()  # swept from its second pass on
    assert not clutter[blade_px & (ev["t"] < 5_000)].any()  # one pass alone marks nothing
    assert not clutter[~blade_px].any()  # the LED's pixel: two changes never closer than 1 ms


def _dark_gate_scene(seed=5):
    """A LED sends a message, is dark for 600 ms, and sends another; 12 ms before the second one's
    first pulse a blade's pass dims the LED's pixels (an OFF burst, its ON 600 µs later: slower
    than the sweep rule's bound)."""
    want1, e1 = _message((0.12, -9.81, 0.53), 100_000)
    want2, e2 = _message((1.5, -0.25, 3.0), int(e1[-1]) + 600_000)
    led = render([np.concatenate([e1, e2])], [LED], seed=seed)
    rng = np.random.default_rng(seed)
    t0 = int(e2[0]) - 12_000
    px = [(LED[0] + dx, LED[1] + dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1)]
    xs, ys, ts, ps = [], [], [], []
    for x, y in px:
        for dt, p in ((0, 0), (600, 1)):
            for _ in range(2):
                xs.append(x); ys.append(y); ts.append(t0 + dt + int(rng.integers(0, 60))); ps.append(p)
    return (want1, want2), _sorted(led, _events(xs, ys, ts, ps))


def test_a_dark_leds_track_does_not_merge_clutter_into_the_first_copy():
    (want1, want2), ev = _dark_gate_scene()
    rx, msgs = _decode(ev)
    got = {m.symbols: m for m in msgs if m.status == "ok" and m.kind == "led"}
    assert want2 in got
    assert got[want2].agree == 3  # the first copy is the LED's own: all three copies agree
    assert got[want2].copy_symbols[0] == want2
    assert rx.stats["dark_edges_dropped"] > 0


def test_copies_are_voted_only_within_one_transmission():
    """One copy of a message at 0.1 s, one at 1.2 s (the other copies of both transmissions lost),
    and between them clutter pulses every 40 ms (darks of the copy-gap class, outside its band): no
    transmission-class dark separates them, yet they are two transmissions, not one message."""
    want, e = _message((0.12, -9.81, 0.53), 0)
    L = CB.link
    first = e[: e.size // 3 + (0 if (e.size // 3) % 2 == 0 else 1)]
    n1 = next(i for i in range(2, e.size, 2) if e[i] - e[i - 1] > L.t_off + L.G / 2)  # end of copy 1
    copy = e[:n1] - e[0]
    edges = [copy + 100_000]
    t = int(edges[0][-1]) + 40_000
    while t < 1_200_000 - 40_000:
        edges.append(np.array([t, t + L.t_on], dtype=np.int64))
        t += 40_000
    edges.append(copy + 1_200_000)
    dec = StreamDecoder(CB, "dynamic")
    dec.add(np.concatenate(edges))
    out = dec.poll(1_400_000, final=True)
    assert out and first.size
    for m, copies in out:
        assert not (m.status == "ok" and m.agree >= 2)  # no copy of one transmission agrees with the other's
        assert m.end_us - m.start_us < 1_000_000


def test_a_copy_that_lost_its_first_pulses_does_not_cut_copy_1_from_copy_3():
    """uav-mode2 seed 1 at 6.2 s: copy 2 of a value lost its first 3 pulses, so the dark after copy 1
    was 3 t_p too long (outside the message-gap band). Copies 1 and 3 still agree and are one
    transmission: the value is ok (2 of 3). Before, the band rule cut copy 1 off and it was lost."""
    want, e = _message((0.12, -9.81, 0.53), 100_000)
    L = CB.link
    starts = [0] + [i for i in range(2, e.size, 2) if e[i] - e[i - 1] > L.t_off + L.G / 2]
    assert len(starts) == L.redundancy == 3
    c2 = starts[1]
    edges = np.concatenate([e[:c2], e[c2 + 6:]])  # copy 2 without its first 3 pulses (6 edges)
    dec = StreamDecoder(CB, "dynamic")
    dec.add(edges)
    out = dec.poll(int(e[-1]) + 200_000, final=True)
    ok = [m for m, _ in out if m.status == "ok"]
    assert [m.symbols for m in ok] == [want] and ok[0].agree == 2


def test_a_newer_locked_clutter_track_does_not_take_over_a_proven_one():
    """Between transmissions the LED's track is not locked (dark longer than ``lock_us``) while a
    clutter track born 3 px from it is (stray good pulses): the merge keeps the track that carried an
    ok message; before, the locked newcomer was kept and the LED's next message went to it."""
    from npulse.host.receiver.detect import Cluster
    from npulse.host.receiver.track import Tracker

    tk = Tracker(merge_px=4.0, lock_us=250_000)
    tk.update([Cluster(400.0, 300.0, 50, 1.0)], 0)
    led = tk.tracks[0]
    led.last_good_us, led.proven_us = 0, 0  # it carried an ok message; dark since
    tk.update([Cluster(460.0, 300.0, 50, 1.0)], 400_000)  # a cluster far away: a new track ...
    clutter = next(t for t in tk.tracks if t is not led)
    clutter.x, clutter.last_good_us = 403.0, 400_000  # ... now 3 px from the LED, locked by clutter
    left = tk.update([], 405_000)
    assert led in left and clutter not in left


def test_a_clutter_track_racing_along_a_blade_does_not_drag_the_dark_leds():
    """The rigid-body rule takes the median of the pulsing tracks' residuals: three LEDs say the body
    moved 1 px right, a locked clutter track following a blade's bursts says 12 px up; a dark LED
    moves with the three (the mean moved it 3 px up, and its next pulses fell outside its disc)."""
    from npulse.host.receiver.detect import Cluster
    from npulse.host.receiver.track import Tracker

    tk = Tracker(gate_px=10.0, position_gain=0.5, velocity_gain=0.25)
    tk.update([Cluster(100.0, 100.0, 50, 1.0)], 0)
    dark = tk.tracks[0]
    residuals = [(140.0, 100.0, 1.0, 0.0, 5_000, 0.0, 0.0), (100.0, 140.0, 1.0, 0.0, 5_000, 0.0, 0.0),
                 (140.0, 140.0, 1.0, 0.0, 5_000, 0.0, 0.0), (120.0, 120.0, 0.0, -12.0, 5_000, 0.0, 0.0)]
    tk.share(residuals, [dark], gain=1.0, within_px=150.0, t_us=5_000)
    assert np.allclose((dark.x, dark.y), (100.5, 100.0))


def test_the_dark_gate_closing_mid_pulse_leaves_no_half_pulse():
    """uav-mode3 seed 3000 (issue 12): a stray rise on a LED's track just before its lock ran out
    (``lock_us`` after the last good pulse) went to the decoder; the gate closed at the next step and
    dropped its fall, so the decoder held an odd edge count, waited (held edges ending ON) for the
    stream's end and lost the LED's next message. The gate takes the half pulse back when it closes."""
    want1, e1 = _message((0.12, -9.81, 0.53), 100_000)
    lock = Receiver(CB, ReceiverConfig()).tracker.lock_us
    ta = int(e1[-1]) + lock - 10_000
    stray = np.array([ta, ta + 40_000], dtype=np.int64)  # ON 40 ms: no good pulse; its fall is after the lock
    want2, e2 = _message((1.5, -0.25, 3.0), ta + 400_000)
    ev = render([np.concatenate([e1, stray, e2])], [LED], seed=3)
    rx = Receiver(CB, ReceiverConfig())
    live = rx.feed(ev)  # before the stream's end: the message is not held until flush
    assert [m.agree for m in live if m.kind == "led" and m.status == "ok" and m.symbols == want2] == [3]
    assert [m.status for m in live + rx.flush() if m.kind == "led" and m.symbols == want1] == ["ok"]


def test_take_back_rise_drops_only_half_a_pulse():
    dec = StreamDecoder(CB, "dynamic")
    dec.add(np.array([100, 1100], dtype=np.int64), np.array([1, 0], dtype=np.int8))
    assert not dec.take_back_rise() and dec.n == 2
    dec.add(np.array([5000], dtype=np.int64), np.array([1], dtype=np.int8))
    assert dec.take_back_rise()
    assert dec.n == 2 and dec.last == 1100 and list(np.concatenate(dec.parts)) == [100, 1100]
    assert list(np.concatenate(dec.levels)) == [1, 0]


def test_ascii_frames_pass_without_a_dark_gate():
    """uav-mode2-ascii regression (issue 12 branch): an ASCII frame's ON runs last 1..8 t_p, never
    t_on, so no ASCII pulse is a dark gate's good pulse; a gate made for the ASCII scheme held every
    edge back and the message was lost (SAR 69.6 % -> 24.6 % on uav-mode2-ascii seed 0). A clean LED
    sending two ASCII transmissions decodes ok both times, and nothing is dropped as dark."""
    tr = messages.mode2_values(CB, "accelerometer", (0.12, -9.81, 0.53))
    edges = build_timeline(CB, [tr, tr], scheme="ascii").edges[0] + 100_000
    ev = render([edges], [LED], seed=3)
    rx = Receiver(CB, ReceiverConfig(scheme="ascii"))
    msgs = rx.feed(ev) + rx.flush()
    right = [m for m in msgs if m.symbols == tr.per_led[0]]
    assert len(right) == 2 and right[1].status == "ok"  # both read; no ok message is wrong
    assert not any(m.status == "ok" and m.symbols != tr.per_led[0] for m in msgs)
    # the first: its copy 1 is misread while the track forms, so copy 2's leading gap is out of its band
    # and only copy 3 vouches for the first character (SPEC.md Sect. 5, what a copy vouches for)
    assert right[0].status in ("ok", "incomplete")
    assert rx.stats["dark_edges_dropped"] == 0


def test_a_pixel_repeating_one_polarity_is_swept_and_a_dip_before_a_led_is_not():
    """The repeat rule (sweeps.py): a blade edge whose reverse transition never fires makes the same
    polarity on each pass (uav-mode2 seed 4: OFF every 4.7 ms, 5 px from LED 0, took its track's
    second copy); a LED's pixel alternates. Pixel (1, 1): OFF only, every 5 ms; pixel (5, 5): one
    slow dip (OFF, ON 600 µs later) 12 ms before a LED's pulses (its ON after the dip's ON is a
    single repeat: marks nothing)."""
    mask = SweepMask(16, 16, sweep_us=500, hold_max_us=66_000)
    xs, ys, ts, ps = [], [], [], []
    for t0 in range(0, 30_000, 5_000):
        xs += [1, 1]; ys += [1, 1]; ts += [t0, t0 + 40]; ps += [0, 0]
    xs += [5, 5]; ys += [5, 5]; ts += [0, 600]; ps += [0, 1]
    for t0 in range(12_600, 30_000, 2_000):  # the LED: ON at t0, OFF 1 ms later
        xs += [5, 5]; ys += [5, 5]; ts += [t0, t0 + 1_000]; ps += [1, 0]
    ev = _sorted(_events(xs, ys, ts, ps))
    clutter = mask.run(ev, np.ones(ev.size, dtype=bool))
    blade_px = ev["x"] == 1
    # its first run is a change, the second pass the first repeat: swept from the second repeat on
    assert clutter[blade_px & (ev["t"] >= 10_000)].all()
    assert not clutter[blade_px & (ev["t"] < 10_000)].any()
    assert not clutter[~blade_px].any()
    no_repeats = SweepMask(16, 16, sweep_us=500, hold_max_us=66_000, repeats=False)
    assert not no_repeats.run(ev, np.ones(ev.size, dtype=bool)).any()  # without the rule: nothing


def test_a_blade_edge_that_fires_only_off_beside_a_led_does_not_corrupt_it():
    """The blade of ``blade_synth`` with its ON events gone (only the OFF as it enters fires), 1 px
    beside the LED: with the repeat rule the LED's message is ok; without it, it is lost."""
    want, edges = _message((0.12, -9.81, 0.53), 100_000)
    ev = render([edges], [LED], seed=1)
    b = blade(LED, 1, int(ev["t"][-1]), seed=1, per_pixel=3)
    ev = _sorted(ev, b[b["p"] == 0])
    assert any(m.status == "ok" and m.symbols == want for m in _decode(ev)[1])
    assert not any(m.status == "ok" and m.symbols == want for m in _decode(ev, sweep_repeats=False)[1])


def test_the_ascii_baseline_uses_no_repeats():
    """Repeats (sweeps.py) only where the bright level lasts t_on: an ASCII frame holds it up to 8 t_p,
    and a stray event of the other polarity a little before a LED's fall (shot noise on the bright
    pixel: uav-mode2-ascii seed 0) makes the fall a repeat; two such falls and the LED's own pixel was
    swept. Since a polarity change forgets the last repeat (sweeps.py; issue 14, t_p 100 µs) the
    rise between the falls keeps these two apart, so the rule no longer marks this case either; the
    receiver's mask for the ASCII scheme still has no repeats (a stray on each side of a fall within
    one long level would still make two), the dynamic one has."""
    xs, ys, ts, ps = [], [], [], []
    for t0 in range(0, 60_000, 18_000):  # ON for 8 t_p, a stray OFF 1.8 ms before the fall, the fall
        xs += [3] * 3; ys += [3] * 3; ts += [t0, t0 + 14_200, t0 + 16_000]; ps += [1, 0, 0]
    ev = _events(xs, ys, ts, ps)
    keep = np.ones(ev.size, dtype=bool)
    assert not SweepMask(8, 8, 500, 66_000, repeats=True).run(ev, keep).any()  # the rise between: no sweep
    assert not SweepMask(8, 8, 500, 66_000, repeats=False).run(ev, keep).any()
    assert Receiver(CB, ReceiverConfig(scheme="ascii")).sweeps.repeats is False
    assert Receiver(CB, ReceiverConfig()).sweeps.repeats is True
