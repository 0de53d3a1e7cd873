"""The timeline model: closed forms of Sect. II-C, the HELLO example, copy and gap rules, CSV."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, strategies as st

from npulse.protocol import messages
from npulse.protocol.codebook import Codebook, Symbol
from npulse.protocol.timeline import (build_timeline, copy_edges, message_duration_us, read_edges_csv)


def _alphabet_once(cb: Codebook) -> list[str]:
    return [s.name for s in cb.symbols]


def test_closed_forms_exact(paper90):
    names = _alphabet_once(paper90)
    N, t_p, B = paper90.N, paper90.link.t_p, paper90.link.B
    assert message_duration_us(paper90, names, "fixed") == N * N * t_p
    assert message_duration_us(paper90, names, "dynamic") == N * ((N + 1) * t_p // 2 + B)
    # Eq. 1 holds exactly when the counts are 1..N (expected p = (N + 1) / 2).
    assert message_duration_us(paper90, names, "dynamic") == sum(s.pulses * t_p + B for s in paper90.symbols)


@given(st.lists(st.integers(0, 89), min_size=1, max_size=40))
def test_durations_follow_the_definitions(paper90, idx):
    names = [paper90.symbols[i].name for i in idx]
    L = paper90.link
    assert message_duration_us(paper90, names, "dynamic") == sum(paper90.symbol(n).pulses * L.t_p + L.B for n in names)
    assert message_duration_us(paper90, names, "fixed") == len(names) * paper90.N * L.t_p
    edges, end, slot = copy_edges(paper90, names, 0, "dynamic")
    assert len(edges) == 2 * sum(paper90.symbol(n).pulses for n in names)
    assert end == slot - L.B
    assert edges[-1] == end - L.t_off


def test_hello_example(hello):
    word = messages.spell(hello, "HELLO")
    t_p, B = hello.link.t_p, hello.link.B
    assert message_duration_us(hello, word) == 29 * t_p + 5 * B
    assert hello.symbol("A").pulses == 1 and hello.symbol("L").pulses == 5
    moved = hello.swapped("L", "A")
    assert moved.symbol("L").pulses == 1
    assert message_duration_us(moved, word) == 21 * t_p + 5 * B


def test_pulse_edges_exact(paper90):
    tl = build_timeline(paper90, [messages.mode3_ids(paper90)], redundancy=1)
    L = paper90.link
    for led in range(4):
        p = led + 1
        rises = np.arange(p) * L.t_p
        assert tl.edges[led].tolist() == np.column_stack((rises, rises + L.t_on)).ravel().tolist()


def test_copy_and_transmission_gaps(paper90):
    L = paper90.link
    t1 = messages.offline(paper90, ["Low battery"])
    t2 = messages.mode3_ids(paper90)
    tl = build_timeline(paper90, [t1, t2])
    led0 = [c for c in tl.copies if c.led == 0]
    assert [c.copy for c in led0] == [0, 1, 2, 0, 1, 2]
    first = [c for c in led0 if c.transmission == 0]
    assert len(first) == L.redundancy
    for a, b in zip(first, first[1:]):
        assert b.start_us - a.end_us == L.G
    # dark after the last falling edge of a copy is t_off + G
    e = tl.edges[0]
    falls = e[1::2]
    rises = e[0::2]
    gaps = rises[1:] - falls[:-1]
    assert L.t_off + L.G in gaps.tolist()
    last_end = max(c.end_us for c in tl.copies if c.transmission == 0)
    assert tl.transmission_starts[1] == last_end + L.G_T


def test_requested_start_is_honoured_but_never_overlaps(paper90):
    t1 = messages.mode1_value(paper90, "gyroscope", "x", 1.0, start_us=0)
    t2 = messages.mode1_value(paper90, "gyroscope", "y", 2.0, start_us=3_000_000)
    t3 = messages.mode1_value(paper90, "gyroscope", "z", 3.0, start_us=3_000_001)
    tl = build_timeline(paper90, [t1, t2, t3])
    assert tl.transmission_starts[:2] == [0, 3_000_000]
    assert tl.transmission_starts[2] > 3_000_001


def test_ascii_frames(paper90):
    names = messages.spell(paper90, "HI")
    edges, end, slot = copy_edges(paper90, names, 0, "ascii")
    assert slot == 2 * 9 * paper90.link.t_p
    # 'H' = 0x48 -> bits LSB first 0001001 after the start bit
    t_p = paper90.link.t_p
    assert edges[:2].tolist() == [0, t_p]
    assert edges[2:4].tolist() == [4 * t_p, 5 * t_p]


def test_csv_round_trip(tmp_path, paper90):
    tl = build_timeline(paper90, [messages.mode2_values(paper90, "gyroscope", (1.0, -2.0, 3.5))])
    path = tmp_path / "tl.csv"
    tl.to_csv(path)
    back = read_edges_csv(path, leds=4)
    for a, b in zip(tl.edges, back):
        assert a.tolist() == b.tolist()


def test_fixed_uses_frames_of_N(hello):
    word = messages.spell(hello, "HELLO")
    edges, end, slot = copy_edges(hello, word, 0, "fixed")
    assert slot == 5 * hello.N * hello.link.t_p
    assert edges[0] == 0 and int(edges[2 * 10]) == hello.N * hello.link.t_p  # E starts frame 2
