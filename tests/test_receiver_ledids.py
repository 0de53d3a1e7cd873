"""Mode 3: an LED ID is ok only beside another LED's different ID of the same transmission
(host/receiver/ledids.py; SPEC.md Sect. 3). Small rendered scenes, no simulator."""

from __future__ import annotations

import numpy as np

from npulse.host.receiver import Receiver, ReceiverConfig
from npulse.protocol import messages
from npulse.protocol.generated import Paper90Codec
from npulse.protocol.timeline import build_timeline

from receiver_synth import render

CB = Paper90Codec.codebook()
POS = [(400, 300), (480, 300), (400, 380), (470, 390)]


def _ids(edges, positions, seed=5):
    rx = Receiver(CB, ReceiverConfig())
    msgs = rx.feed(render(edges, positions, seed=seed, noise_hz=500.0)) + rx.flush()
    return [m for m in msgs if m.content.kind == "led_id"]


def _mode3_edges():
    return build_timeline(CB, [messages.mode3_ids(CB)]).edges


def test_a_lone_led_id_is_not_ok():
    """Three agreeing copies of LED_1 on one track and nothing else: what stray pulses a message gap
    apart make (the real sparklers recording, issue 12/13). Before the rule: ok."""
    (m,) = _ids([_mode3_edges()[0]], [POS[0]])
    assert m.symbols == ("LED_1",) and m.agree == 3
    assert m.status == "incomplete" and "no other LED ID of the same transmission" in m.reason
    assert m.led_id is None  # the track is not named by an unconfirmed ID


def test_two_tracks_with_the_same_id_confirm_nothing():
    e = _mode3_edges()[0]
    msgs = _ids([e, e.copy()], POS[:2])
    assert len(msgs) == 2 and all(m.status == "incomplete" for m in msgs)


def test_ids_of_different_transmissions_do_not_confirm_each_other():
    """LED_2 sent 50 ms after LED_1: no common transmission start within 4 J."""
    e = _mode3_edges()
    msgs = _ids([e[0], e[1] + 50_000], POS[:2])
    assert sorted(m.symbols for m in msgs) == [("LED_1",), ("LED_2",)]
    assert all(m.status == "incomplete" for m in msgs)


def test_a_mode3_transmission_confirms_its_ids():
    msgs = _ids(list(_mode3_edges()), POS)
    assert sorted(m.content.led_id for m in msgs if m.status == "ok") == [1, 2, 3, 4]
    assert all(m.led_id == m.content.led_id for m in msgs)  # each track is named by its confirmed ID


def test_two_leds_of_four_still_confirm_each_other():
    """LEDs 3 and 4 occluded: LEDs 1 and 2 confirm each other (the rule needs one partner)."""
    e = _mode3_edges()
    msgs = _ids([e[0], e[1]], POS[:2])
    assert sorted((m.content.led_id, m.status) for m in msgs) == [(1, "ok"), (2, "ok")]


def test_copy_one_lost_still_matches_the_transmission_start():
    """LED 2's first copy lost: its copy 2 starts l + G after the common start (T0 = s - (l + G))."""
    e = _mode3_edges()
    tl = build_timeline(CB, [messages.mode3_ids(CB)])
    c1 = [c for c in tl.copies if c.led == 1][0]
    e1 = e[1][e[1] > c1.end_us]
    msgs = _ids([e[0], e1], POS[:2])
    assert sorted((m.content.led_id, m.status) for m in msgs) == [(1, "ok"), (2, "ok")]
    assert np.all(np.diff(e1) > 0)
