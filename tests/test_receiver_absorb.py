"""A locked track that is dark absorbs only a cluster at its place (host/receiver/track.py
``Tracker.update``, ``TrackConfig.absorb_px``): a clutter track locked by stray good pulses, dark
now, does not swallow a LED that starts to send a few pixels beside it (issue 12, mode 3)."""

from __future__ import annotations

import numpy as np

from npulse.host.receiver import Receiver, ReceiverConfig
from npulse.protocol import messages
from npulse.protocol.generated import Paper90Codec
from npulse.protocol.timeline import build_timeline

from receiver_synth import render

CB = Paper90Codec.codebook()


def _scene(off_px: float):
    """LED_1 (LED 0, at 400, 300) and LED_3 (LED 2, 200 px away) send one mode-3 transmission from
    200 ms; a clutter source ``off_px`` right of LED 0 shows good pulses (LED 1's ID copy, 1 ms ON)
    that end 30 ms before LED 0's first copy: its track is locked (within 250 ms of a good pulse),
    dark (no good pulse within the pulsing window), and never carried an ok message."""
    tl = build_timeline(CB, [messages.mode3_ids(CB, start_us=200_000)])
    first = min(c.start_us for c in tl.copies if c.led == 0)
    e1 = tl.edges[1]
    c1 = next(c for c in tl.copies if c.led == 1)
    stray = e1[(e1 >= c1.start_us) & (e1 <= c1.end_us + 1_500)]
    stray = stray - stray[-1] + first - 30_000
    edges = [tl.edges[0], tl.edges[2], stray]
    pos = [(400, 300), (600, 300), (400 + off_px, 300)]
    return render(edges, pos, seed=5, noise_hz=500.0)


def _ids(ev, **cfg):
    rx = Receiver(CB, ReceiverConfig(**cfg))
    msgs = rx.feed(ev) + rx.flush()
    return sorted((m.content.led_id, m.status, round(m.position[0])) for m in msgs
                  if m.content.kind == "led_id" and m.agree >= 2)


def test_a_dark_locked_clutter_track_does_not_swallow_a_led_beside_it():
    """8 px: the clutter track's disc (5 px) misses the LED's blob, so before the rule (absorb_px
    None: any cluster within the 10 px gate) the LED's clusters went to it and no track of the LED's
    own was born in time: LED_1 lost, and LED_3 with it (no partner, ledids.py)."""
    ev = _scene(8.0)
    ids = _ids(ev)
    assert [i[:2] for i in ids] == [(1, "ok"), (3, "ok")]
    assert abs(ids[0][2] - 400) <= 2
    assert (1, "ok") not in [i[:2] for i in _ids(ev, dark_absorb=False)]


def _tracker(last_good_us: int, proven: bool = False, window: int | None = 33_800):
    from npulse.host.receiver.track import Track, Tracker
    tk = Tracker()
    tk.dark_absorb_us = window
    tk.tracks.append(Track(0, 400.0, 300.0, last_seen_us=0, t_us=0, last_good_us=last_good_us,
                           proven_us=0 if proven else None))
    tk.next_id = 1
    return tk


def _after_cluster_at(tk, dx: float, t_us: int = 100_000):
    from npulse.host.receiver.detect import Cluster
    tk.update([Cluster(400.0 + dx, 300.0, 40, 1.5)], t_us)
    return sorted((tr.id, round(tr.x)) for tr in tk.tracks)


def test_only_a_dark_unproven_locked_track_has_the_narrow_gate():
    """Tracker level: at 100 ms, a cluster 6 px from a locked track. Dark since 40 ms (60 ms, longer
    than a copy gap) and never ok: the cluster is another source (a new track). Dark for 20 ms (a copy
    gap: its LED may have moved), proven (its LED's), or with the rule off: absorbed, as before.
    Within merge_px (3 px) a dark track still absorbs its cluster."""
    assert _after_cluster_at(_tracker(40_000), 6.0) == [(0, 400), (1, 406)]
    assert _after_cluster_at(_tracker(80_000), 6.0) == [(0, 400)]
    assert _after_cluster_at(_tracker(40_000, proven=True), 6.0) == [(0, 400)]
    assert _after_cluster_at(_tracker(40_000, window=None), 6.0) == [(0, 400)]
    assert _after_cluster_at(_tracker(40_000), 3.0) == [(0, 400)]


def test_the_window_is_a_copy_gap_at_dynamic_timing_only():
    """t_off + G + t_on + 4J at paper-90 (J = 450 µs, the receiver's): 33.8 ms; off elsewhere."""
    assert Receiver(CB, ReceiverConfig()).tracker.dark_absorb_us == 33_800
    assert Receiver(CB, ReceiverConfig(dark_absorb=False)).tracker.dark_absorb_us is None
    assert Receiver(CB, ReceiverConfig(scheme="fixed")).tracker.dark_absorb_us is None
