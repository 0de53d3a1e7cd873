"""Helpers for the event-file tests: EVT 3.0 / 2.0 word builders and event strategies."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from hypothesis import strategies as st

from npulse.host.events import EVENT_DTYPE

DATA = Path(__file__).resolve().parent.parent / "data" / "events"
SPARKLERS = DATA / "prophesee_sparklers_evt2.raw"
DVX = DATA / "dvxplorer_sample.aedat4"

EVT3_HEADER = b"% evt 3.0\n% format EVT3;height=720;width=1280\n% end\n"
EVT2_HEADER = b"% evt 2.0\n% end\n"


# EVT 3.0 words
def TH(h): return 0x8000 | h
def TL(lo): return 0x6000 | lo
def Y(y, sys=0): return (sys << 11) | y
def X(x, p): return 0x2000 | (p << 11) | x
def B(x, p): return 0x3000 | (p << 11) | x
def V12(m): return 0x4000 | m
def V8(m): return 0x5000 | m


# EVT 2.0 words
def CD(x, y, tlow, p): return (p << 28) | (tlow << 22) | (x << 11) | y
def TH2(h): return 0x80000000 | h


def write_words(path, words, header=EVT3_HEADER, dtype="<u2", tail=b""):
    with open(path, "wb") as f:
        f.write(header)
        f.write(np.asarray(words, dtype=dtype).tobytes())
        f.write(tail)
    return path


def ev(rows):
    a = np.zeros(len(rows), dtype=EVENT_DTYPE)
    for i, (x, y, t, p) in enumerate(rows):
        a[i] = (x, y, t, p)
    return a


@st.composite
def sorted_events(draw, max_xy=2048, max_groups=30, big_start=True, max_gap_exp=36):
    """Event arrays sorted by t: vectorisable runs, bursts at one timestamp, lone events,
    time jumps past 2^24 µs (and, with big_start, a start past 2^34 µs)."""
    starts = [st.integers(0, 5000), st.integers(0, 1 << 30)]
    if big_start:
        starts.append(st.integers(1 << 34, 1 << 51))
    t = draw(st.one_of(*starts))
    gaps = st.one_of(st.just(0), st.integers(0, 10), st.integers(0, 5000),
                     st.integers((1 << 23) - 5, (1 << 25) + 5),
                     st.integers(0, 1 << max_gap_exp))
    rows = []
    for _ in range(draw(st.integers(0, max_groups))):
        t += draw(gaps)
        kind = draw(st.sampled_from(["run", "burst", "lone"]))
        if kind == "run":
            y = draw(st.integers(0, max_xy - 1))
            p = draw(st.integers(0, 1))
            x = draw(st.integers(0, max_xy - 1))
            for _ in range(draw(st.integers(1, 40))):
                if x >= max_xy:
                    break
                rows.append((x, y, t, p))
                x += draw(st.sampled_from([1, 1, 1, 2, 3, 7, 11, 12, 13, 25]))
        elif kind == "burst":
            for _ in range(draw(st.integers(1, 20))):
                rows.append((draw(st.integers(0, max_xy - 1)), draw(st.integers(0, max_xy - 1)),
                             t, draw(st.integers(0, 1))))
        else:
            rows.append((draw(st.integers(0, max_xy - 1)), draw(st.integers(0, max_xy - 1)), t,
                         draw(st.integers(0, 1))))
    return ev(rows)
