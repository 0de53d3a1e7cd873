"""Receiver rules against clutter: blades at the rim of a LED's disc, stray events before a burst,
the detection band-pass, and tentative tracks (host/receiver/pulses.py, filters.py, track.py)."""

from __future__ import annotations

import numpy as np

from npulse.host.receiver import Receiver, ReceiverConfig
from npulse.host.receiver.detect import Cluster
from npulse.host.receiver.filters import HotPixelCensus, PixelState, filter_events
from npulse.host.receiver.track import Tracker
from npulse.protocol import messages
from npulse.protocol.generated import Paper90Codec
from npulse.protocol.timeline import build_timeline

from receiver_synth import events as _events, render

CB = Paper90Codec.codebook()
LED = (400, 300)


def _blades(t_end: int, period_us: int = 6_000, dwell_us: int = 300, seed: int = 0) -> np.ndarray:
    """A propeller blade sweeping the rim of the LED's disc, 4-5 px to its right, every ``period_us``:
    OFF events as it enters the pixels, ON events ``dwell_us`` later as it leaves."""
    rng = np.random.default_rng(seed)
    rim = [(LED[0] + 4, LED[1] + dy) for dy in (-2, -1, 0, 1, 2)] + [(LED[0] + 5, LED[1])]
    xs, ys, ts, ps = [], [], [], []
    for t0 in range(1_000, t_end, period_us):
        for k, (x, y) in enumerate(rim):
            t_in = t0 + 40 * k + int(rng.integers(0, 20))
            xs += [x, x]
            ys += [y, y]
            ts += [t_in, t_in + dwell_us]
            ps += [0, 1]
    return _events(xs, ys, ts, ps)


def _scene(extra=None, seed=2):
    trs = [messages.mode2_values(CB, "accelerometer", (0.12, -9.81, 0.53))]
    tl = build_timeline(CB, trs)
    edges = [tl.edges[0]] + [np.zeros(0, dtype=np.int64)] * 3
    ev = render(edges, [LED], seed=seed)
    if extra is not None:
        ev = np.concatenate([ev, extra(int(ev["t"][-1]))])
        ev = ev[np.argsort(ev["t"], kind="stable")]
    return trs[0].per_led[0], ev


def _decode(ev, **cfg):
    rx = Receiver(CB, ReceiverConfig(**cfg))
    msgs = rx.feed(ev) + rx.flush()
    return [m for m in msgs if m.kind == "led" and m.position is not None
            and np.hypot(m.position[0] - LED[0], m.position[1] - LED[1]) < 3]


def test_blades_at_the_rim_do_not_corrupt_the_led():
    want, ev = _scene(_blades)
    got = _decode(ev)
    assert [(m.symbols, m.status, m.agree) for m in got] == [(want, "ok", 3)]


def test_without_the_centroid_rule_the_blades_corrupt_it():
    """The same scene with the spatial-coincidence rule switched off: the blades' bursts become
    edges (the rule above is what keeps them out; the per-pixel sweep rule, which keeps these
    blades out too, is off here: tests/test_receiver_blades.py)."""
    want, ev = _scene(_blades)
    got = _decode(ev, burst_offset_min_px=100.0, sweep_rule=False)
    assert not any(m.symbols == want and m.status == "ok" and m.agree == 3 for m in got)


def test_a_stray_event_before_a_burst_does_not_move_the_edge():
    def strays(t_end):
        tl = build_timeline(CB, [messages.mode2_values(CB, "accelerometer", (0.12, -9.81, 0.53))])
        rises = tl.edges[0][0::2]
        return _events([LED[0]] * rises.size, [LED[1]] * rises.size, rises - 280, [1] * rises.size)

    want, ev = _scene(strays)
    got = _decode(ev)
    assert [(m.symbols, m.status) for m in got] == [(want, "ok")]
    tl = build_timeline(CB, [messages.mode2_values(CB, "accelerometer", (0.12, -9.81, 0.53))])
    assert abs(got[0].start_us - int(tl.edges[0][0])) <= 200  # the renderer's latency, not the stray's lead


def test_detection_band_pass_keeps_pulse_edges_and_drops_blade_dips():
    """For detection a pixel's event is kept when the pixel fired the other polarity 0.5 to 1.5
    x the shortest ON/OFF interval before (and a neighbour fired recently)."""
    cfg = ReceiverConfig(highpass_us=1_500, highpass_min_us=500).resolved(CB.link)  # the link's times (neighbour_us)
    block = [(x, y) for x in range(10, 13) for y in range(10, 13)]
    xs, ys, ts, ps = [], [], [], []
    for t0, dt, first in ((10_000, 1_000, 1), (20_000, 300, 0)):  # a LED pulse, then a blade's dip
        for i, (x, y) in enumerate(block):
            xs += [x, x]
            ys += [y, y]
            ts += [t0 + i, t0 + dt + i]
            ps += [first, 1 - first]
    ev = _events(xs, ys, ts, ps)
    ev = ev[np.argsort(ev["t"], kind="stable")]
    state = PixelState(64, 64)
    _, keep_det, _ = filter_events(ev, state, cfg, HotPixelCensus(state, 10**9, 20.0, 10**9))
    kept = ev[keep_det]
    second_led = (ev["t"] >= 11_000) & (ev["t"] < 12_000)
    second_blade = ev["t"] >= 20_300
    assert keep_det[second_led].sum() >= len(block) - 1  # the LED's falling edge (its first pixel has no neighbour yet)
    assert not keep_det[second_blade].any()
    assert kept.size and kept["t"].max() < 20_000


def test_tentative_tracks_end_after_their_timeout_locked_ones_do_not():
    tr = Tracker(gate_px=10.0, timeout_us=10_000_000, position_gain=0.6, velocity_gain=0.3,
                 tentative_timeout_us=100_000)
    tr.update([Cluster(100.0, 100.0, 50, 1.0), Cluster(300.0, 100.0, 50, 1.0)], 0)
    led = next(t for t in tr.tracks if t.x > 200)
    led.last_good_us = 0  # this one has shown a good pulse
    assert len(tr.update([], 50_000)) == 2
    left = tr.update([], 150_000)
    assert [t.id for t in left] == [led.id]


def _hub(t_end: int, centre=(700, 400), radius=20, seed=1) -> np.ndarray:
    """A rotor hub: a disc of pixels, each dipping at pulse-like timing (OFF, then ON 1 ms later) at
    random times — busy enough for the histogram, far wider than any LED."""
    rng = np.random.default_rng(seed)
    n = 400 * t_end // 1000
    ang, r = rng.uniform(0, 2 * np.pi, n), radius * np.sqrt(rng.uniform(0, 1, n))
    x = (centre[0] + r * np.cos(ang)).astype(int)
    y = (centre[1] + r * np.sin(ang)).astype(int)
    t0 = rng.integers(0, t_end, n)
    return _events(np.concatenate([x, x]), np.concatenate([y, y]), np.concatenate([t0, t0 + 1_000]),
                   np.concatenate([np.zeros(n, int), np.ones(n, int)]))


def test_clusters_wider_than_a_led_are_not_tracked():
    want, ev = _scene(_hub)
    rx = Receiver(CB, ReceiverConfig())
    msgs = rx.feed(ev) + rx.flush()
    near_hub = [t for t in rx.track_obj.values() if np.hypot(t.x - 700, t.y - 400) < 25]
    assert near_hub == []
    assert [(m.symbols, m.status) for m in msgs if m.kind == "led" and m.position is not None
            and np.hypot(m.position[0] - LED[0], m.position[1] - LED[1]) < 3] == [(want, "ok")]
    rx = Receiver(CB, ReceiverConfig(max_cluster_radius_px=None))  # without the cap the hub is tracked
    rx.feed(ev)
    rx.flush()
    assert any(np.hypot(t.x - 700, t.y - 400) < 25 for t in rx.track_obj.values())


def test_dark_locked_tracks_move_with_the_ones_that_pulse():
    tr = Tracker(gate_px=10.0, timeout_us=10_000_000, position_gain=0.5, velocity_gain=0.25)
    tr.update([Cluster(100.0, 100.0, 50, 1.0), Cluster(140.0, 100.0, 50, 1.0), Cluster(900.0, 100.0, 50, 1.0)], 0)
    near, far = (next(t for t in tr.tracks if abs(t.x - x) < 1) for x in (140.0, 900.0))
    near.vx = 1e-4  # px/µs: 0.5 px over the 5 ms to the next step
    residuals = [(100.0, 100.0, 2.0, -1.0, 5_000, 0.0, 0.0), (100.0, 140.0, 1.0, -1.0, 5_000, 0.0, 0.0),
                 (60.0, 100.0, 1.5, -0.5, 5_000, 0.0, 0.0)]
    tr.share(residuals, [near, far], gain=1.0, within_px=150.0, t_us=5_000)
    # the pulsing tracks moved by a x their residuals over 5 ms (median (0.75, -0.5) px): so does the dark
    # one, and it takes their velocity after the update (b x the median residual / 5 ms), not its own
    assert np.allclose((near.x, near.y, near.t_us), (140.0 + 0.75, 99.5, 5_000))
    assert np.allclose((near.vx, near.vy), (0.25 * 1.5 / 5_000, -0.25 / 5_000))
    assert (far.x, far.y) == (900.0, 100.0)  # not within 150 px of any LED that pulsed: another body
    before = (near.x, near.y, near.vx)
    tr.share(residuals, [near], gain=0.0, within_px=150.0, t_us=10_000)
    assert (near.x, near.y, near.vx) == before
    tr.share(residuals[:2], [near], gain=1.0, within_px=150.0, t_us=15_000)  # two: one could be clutter
    assert (near.x, near.y, near.vx) == before


def test_a_track_no_longer_locked_stops_where_its_motion_carried_it():
    tr = Tracker(gate_px=10.0, timeout_us=10_000_000, position_gain=0.6, velocity_gain=0.3)
    t = tr.update([Cluster(100.0, 100.0, 50, 1.0)], 0)[0]
    t.vx, t.vy = 1e-5, -2e-5  # px/µs
    tr.settle(t, 300_000)
    assert np.allclose((t.x, t.y, t.vx, t.vy, t.t_us), (103.0, 94.0, 0.0, 0.0, 300_000))
    assert t.predict(3_000_000) == (103.0, 94.0)  # a LED dark for seconds is not extrapolated away


def _moving_kite(v_px_per_s=(300.0, 150.0), move_us=(150_000, 180_000), dark_us=300_000, seed=3):
    """Four LEDs 40 px apart on a body that is jolted: it moves at ``v_px_per_s`` during ``move_us``
    only. LEDs 2-4 pulse on (t_on every t_p); LED 1 sends its ID, is dark for ``dark_us`` while
    the body moves, and sends it again."""
    one = build_timeline(CB, [messages.mode3_ids(CB)]).edges[0]
    link = CB.link
    train = np.arange(0, dark_us + 200_000, link.t_p, dtype=np.int64)
    train = np.stack([train, train + link.t_on], axis=1).reshape(-1)
    edges = [np.concatenate([one, one + dark_us]), train, train, train]
    base = [(400.0, 300.0), (440.0, 300.0), (400.0, 340.0), (440.0, 340.0)]
    parts = []
    for k, e in enumerate(edges):
        for i in range(0, e.size, 2):
            moving_s = (min(max(int(e[i]), move_us[0]), move_us[1]) - move_us[0]) / 1e6
            pos = (base[k][0] + v_px_per_s[0] * moving_s, base[k][1] + v_px_per_s[1] * moving_s)
            parts.append(render([e[i:i + 2]], [pos], seed=seed + i + 100_000 * k, noise_hz=0.0))
    parts.append(render([np.zeros(0, dtype=np.int64)], [(0, 0)], seed=seed, t_end=int(train[-1]) + 50_000))
    ev = np.concatenate(parts)
    return ev[np.argsort(ev["t"], kind="stable")]


def test_a_led_dark_while_its_body_moves_keeps_its_track():
    ev = _moving_kite()
    led1 = []
    for gain, absorb in ((1.0, True), (0.0, False), (0.0, True)):
        rx = Receiver(CB, ReceiverConfig(kite_gain=gain, lock_us=400_000, dark_absorb=absorb))  # locked through the dark
        led1.append([m for m in rx.feed(ev) + rx.flush() if m.kind == "led" and m.symbols == ("LED_1",)])
    shared, alone, alone_absorb = led1
    # every copy of LED 1 read (agree 3); the messages are incomplete only because no other LED sends
    # an ID here (LEDs 2-4 pulse on): an LED ID needs another LED's ID to be ok (host/receiver/ledids.py)
    assert [(m.agree, m.status) for m in shared] == [(3, "incomplete")] * 2
    assert all("no other LED ID" in m.reason for m in shared)
    assert shared[0].track == shared[1].track  # carried along by the three LEDs that kept pulsing
    # without, and without the dark-absorb rule (track.py ``Tracker._absorb_px``): its track stays where
    # the LED was, absorbs the LED's new cluster (locked tracks are not moved by clusters) and reads
    # nothing: the second message is lost
    assert [m.agree for m in alone] == [3]
    # with that rule (the default) the track, dark for 300 ms and never ok, takes only a cluster within
    # merge_px: the LED's new cluster gets a track of its own, which reads the second message
    assert [m.agree for m in alone_absorb] == [3, 3] and alone_absorb[0].track != alone_absorb[1].track
