"""Copies of one transmission vote in one group (host/receiver/transmissions.py, stream_decode.py),
issue 14 at the fast link (UAV 20 m, t_p 100 µs, checked framing): pulses lost inside copy 1 cut it
in two pieces; the pieces must not count as two of the R copies, or copy 3 is voted alone."""

from __future__ import annotations

import numpy as np

from npulse.host.receiver.stream_decode import StreamDecoder
from npulse.host.receiver.transmissions import pieces, vote_within_transmissions
from npulse.protocol import messages
from npulse.protocol.codebook import load_codebook
from npulse.protocol.decoder import decode_edges
from npulse.protocol.timeline import build_timeline

from protocol_fixtures import ROOT

CB = load_codebook(ROOT / "codebooks" / "fast" / "paper-90-checked-tp100us.yaml")
L = CB.link


def _message(values, start_us):
    tr = messages.mode2_values(CB, "accelerometer", values, start_us=start_us)
    return tr.per_led[0], build_timeline(CB, [tr]).edges[0]


def _copy_starts(e):
    """Edge index of each copy's first rise (a dark of the message-gap class or longer before it)."""
    return [0] + [i for i in range(2, e.size, 2) if e[i] - e[i - 1] > L.t_off + (L.B + L.G) / 2]


def _cut_copy_1(e):
    """``e`` with pulses lost inside copy 1 (as seed 5000 at 160 ms: a 2.5 ms dark in copy 1): the
    pulses between a fall and the first rise 1.6-3.2 ms after it, near the copy's middle, removed."""
    end1 = _copy_starts(e)[1]
    mid = end1 // 2 | 1  # a fall
    for j in range(mid + 3, end1, 2):  # rises after that fall
        if 1_600 < e[j] - e[mid] < 3_200:
            return np.concatenate([e[: mid + 1], e[j:]])
    raise AssertionError("no cut found")


def _pieces_scene():
    want, e = _message((0.12, -9.81, 0.53), 100_000)
    cut = _cut_copy_1(e)
    res = decode_edges(CB, [cut], "dynamic", end_us=int(cut[-1]) + 100_000, min_agree=1)
    assert len(res.copies) == L.redundancy + 1  # copy 1 in two pieces, copies 2 and 3
    assert [c.status for c in res.copies][2:] == ["ok", "ok"]
    return want, e, cut, res


def test_pieces_of_copy_1_do_not_count_as_two_copies():
    want, _, _, res = _pieces_scene()
    msgs = vote_within_transmissions(CB, res.copies, min_agree=2)
    assert [(m.status, m.symbols, m.agree) for m in msgs] == [("ok", want, 2)]  # before: two groups, 1 agree each
    assert pieces(CB, res.copies) == [False, True, False, False]


def test_stream_decoder_waits_for_copy_3_after_copy_1_in_pieces():
    """The decoder polled once copy 2 is over (t_off + G - 2J of dark) and before copy 3 arrives:
    copy 1's two pieces and copy 2 are not R copies, so it waits and votes copy 3 with copy 2."""
    want, _, cut, _ = _pieces_scene()
    c3 = _copy_starts(cut)[-1]
    dec = StreamDecoder(CB, "dynamic", start_us=0)
    dec.add(cut[:c3])
    early = dec.poll(int(cut[c3 - 1]) + L.t_off + L.G - 2 * L.jitter_us + 5)
    dec.add(cut[c3:])
    out = early + dec.poll(int(cut[-1]) + L.t_off + L.G_T)
    ok = [(m.symbols, m.agree) for m, _ in out if m.status == "ok" and m.agree >= 2]
    assert ok == [(want, 2)]


def test_pieces_never_join_copies_of_the_next_transmission():
    """Copy 1 in pieces, then the next transmission (another value) after the transmission gap, and a
    clutter pulse pair whose darks fit the message-gap band right after copy 3: each transmission
    votes alone (its own symbols, 2 and 3 agreeing), the clutter in neither."""
    want1, _, cut, _ = _pieces_scene()
    t_clutter = int(cut[-1]) + L.t_off + L.G  # a dark in the band after copy 3
    clutter = np.array([t_clutter, t_clutter + L.t_on, t_clutter + L.t_p, t_clutter + L.t_p + L.t_on,
                        t_clutter + L.t_p + L.B + L.t_off, t_clutter + L.t_p + L.B + L.t_off + L.t_on])
    want2, e2 = _message((1.5, -0.25, 3.0), int(clutter[-1]) + L.t_off + L.G_T)
    edges = np.concatenate([cut, clutter, e2])
    res = decode_edges(CB, [edges], "dynamic", end_us=int(edges[-1]) + 100_000, min_agree=1)
    msgs = vote_within_transmissions(CB, res.copies, min_agree=2)
    ok = [(m.symbols, m.agree, m.copies) for m in msgs if m.status == "ok"]
    assert ok == [(want1, 2, 4), (want2, 3, 3)]
    dec = StreamDecoder(CB, "dynamic", start_us=0)
    dec.add(edges)
    out = dec.poll(int(edges[-1]) + 100_000, final=True)
    assert [(m.symbols, m.agree) for m, _ in out if m.status == "ok" and m.agree >= 2] == [(want1, 2), (want2, 3)]
