"""Scoring with several drones (host/receiver/score.py; issue 13): a message that names the wrong
drone, or a vote that mixes the LEDs of two bodies, is a ``wrong_ok``; every body is scored on its own."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from npulse.host.receiver.receiver import Message
from npulse.host.receiver.score import TruthCopy, score
from npulse.protocol.messages import Content

# drone 0 (ID 3) LEDs 0..3 on the left, drone 1 (ID 1) LEDs 4..7 on the right
POS = np.array([[100.0, 100.0], [150.0, 100.0], [100.0, 150.0], [150.0, 150.0],
                [600.0, 100.0], [650.0, 100.0], [600.0, 150.0], [650.0, 150.0]])
IDS = (3, 1)
A, B = ("A", "B"), ("C", "D")


def truth(content=(A, B)):
    out = []
    for body in (0, 1):
        for led in range(4):
            out += [TruthCopy(4 * body + led, body, c, 1000 + 100_000 * c, 90_000 + 100_000 * c, content[body],
                              IDS[body], body) for c in range(3)]
    return out


def msg(track, led, symbols, drone, kind="led", tracks=None):
    pos = tuple(POS[led]) if kind == "led" else None
    return Message(400_000, 1000, 290_000, track if kind == "led" else None, tracks or (track,), None, symbols,
                   Content("text", text="".join(symbols)), "ok", 3, 3, (symbols,) * 3,
                   (1000, 101_000, 201_000), pos, kind, None, 201_000, None, drone=drone)


MODES = {0: 1, 1: 1}


def test_every_drone_scored_on_its_own():
    msgs = [msg(led, led, A if led < 4 else B, IDS[led // 4]) for led in range(8)]
    s = score(truth(), MODES, msgs, lambda t: POS)
    assert (s.messages_sent, s.messages_ok, s.wrong_ok, s.phantom_ok) == (2, 2, 0, 0)
    assert s.per_drone == {0: {"drone": 3, "messages_sent": 1, "messages_ok": 1, "decoded": 1, "attributed": 1},
                           1: {"drone": 1, "messages_sent": 1, "messages_ok": 1, "decoded": 1, "attributed": 1}}
    assert s.to_dict()["per_drone"]["1"]["drone"] == 1


def test_the_wrong_drone_is_a_wrong_ok():
    msgs = [msg(0, 0, A, 1)]  # drone 0's content and LED, but it names drone 1's ID
    s = score(truth(), MODES, msgs, lambda t: POS)
    assert (s.wrong_ok, s.messages_ok) == (1, 0)
    assert s.per_drone[0]["decoded"] == 1 and s.per_drone[0]["attributed"] == 0
    assert s.lies[0]["drone"] == 1 and s.lies[0]["sent_drones"] == [3]
    # the other drone's content on this drone's LED is wrong too, even with the other drone's ID
    s = score(truth(), MODES, [msg(0, 0, B, 1)], lambda t: POS)
    assert s.wrong_ok == 1


def test_a_vote_mixing_two_bodies_is_a_wrong_ok():
    per_led = [msg(0, 0, A, 3), msg(4, 4, B, 1)]
    mixed = msg(None, 0, B, 1, kind="voted", tracks=(0, 4))
    s = score(truth(), MODES, per_led + [mixed], lambda t: POS)
    assert s.wrong_ok == 1 and s.lies[0]["lie"] == "mixed" and s.lies[0]["bodies"] == [0, 1]
    assert s.messages_ok == 0  # both bodies' transmissions came with the lie
    one_body = replace(mixed, tracks=(4,), drone=1)
    s = score(truth(), MODES, per_led + [one_body], lambda t: POS)
    assert (s.wrong_ok, s.messages_ok) == (0, 2)
    # a vote on drone 1's tracks carrying drone 0's content: wrong (compared with its body only)
    s = score(truth(), MODES, per_led + [replace(one_body, symbols=A, drone=3)], lambda t: POS)
    assert s.wrong_ok == 1


def test_eval_sums_per_drone_over_runs():
    from types import SimpleNamespace

    from npulse.host.cmd_eval import per_drone

    s1 = score(truth(), MODES, [msg(led, led, A if led < 4 else B, IDS[led // 4]) for led in range(8)], lambda t: POS)
    s2 = score(truth(), MODES, [msg(0, 0, A, 1), msg(4, 4, B, 1)], lambda t: POS)
    out = per_drone([SimpleNamespace(score=s1), SimpleNamespace(score=s2)])
    assert out["0"] == {"messages_sent": 2, "messages_ok": 1, "decoded": 2, "attributed": 1, "attribution": 50.0}
    assert out["1"]["attribution"] == 100.0 and out["1"]["messages_ok"] == 2
    assert per_drone([]) == {}


def test_a_track_that_hops_between_drones_does_not_mix_an_earlier_vote():
    """Seed 1020 of uav-two-drones (30 s, paper-90-drones): the two kites' images passed each other and
    tracks hopped from one drone's LED to the other's between transmissions; the scorer then mapped each
    track to both bodies over the whole run and called 7 correct one-body votes 'mixed'. A vote's bodies
    are those of its tracks' per-LED messages at the vote's time."""
    later = 1_000_000  # a second transmission of each drone, 1 s later
    tr = truth() + [replace(c, transmission=c.transmission + 2, start_us=c.start_us + later,
                            end_us=c.end_us + later) for c in truth()]
    modes = {0: 1, 1: 1, 2: 1, 3: 1}

    def at(m, dt):
        return replace(m, t_us=m.t_us + dt, start_us=m.start_us + dt, end_us=m.end_us + dt,
                       copy_starts=tuple(s + dt for s in m.copy_starts), position_us=m.position_us + dt)

    first = [msg(0, 0, A, 3), msg(1, 1, A, 3), msg(4, 4, B, 1)]  # tracks 0, 1 on drone 0; track 4 on drone 1
    vote0 = msg(None, 0, A, 3, kind="voted", tracks=(0, 1))  # drone 0's LEDs only, at that time
    hopped = [at(msg(0, 4, B, 1), later), at(msg(5, 5, B, 1), later),  # track 0 is now on drone 1's LED 4
              at(msg(1, 1, A, 3), later), at(msg(2, 2, A, 3), later)]
    vote1 = at(msg(None, 4, B, 1, kind="voted", tracks=(0, 5)), later)
    s = score(tr, modes, first + [vote0] + hopped + [vote1], lambda t: POS)
    assert (s.wrong_ok, s.phantom_ok) == (0, 0), s.lies
    assert s.messages_ok == 4
    # a vote whose tracks are on two bodies at its own time is still mixed
    mixed = at(msg(None, 4, B, 1, kind="voted", tracks=(0, 2)), later)
    s = score(tr, modes, first + hopped + [mixed], lambda t: POS)
    assert s.wrong_ok == 1 and s.lies[0]["lie"] == "mixed" and s.lies[0]["bodies"] == [0, 1]
