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
