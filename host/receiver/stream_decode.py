"""Incremental decoding of one track's edges with the protocol's reference decoder.

A copy is known to be over once the LED has been dark for the message-gap threshold
(t_off + (B + G) / 2, 21 ms for paper-90); the transmission is over once R copies are in (a piece of
a copy cut by lost pulses not counted: ``transmissions.pieces``), or the
dark reaches the transmission-gap threshold (t_off + (G + G_T) / 2). Then the group's edges are
decoded and voted, and the edges dropped, so memory stays bounded.

Bounded gaps (SPEC.md, Sect. 5), with a checked codebook (``link.check_modulus``: the strict
framing): the decoder gets where this track's observation began (``start_us``: a first copy with
too little dark before it is ``incomplete``) and, after a decode, the last edge decoded (the next
copy's leading dark is then known exactly and must fit a copy-boundary class, else ``invalid``); a
copy is decoded only once t_off + G - 2J of dark follows it (the message-gap band's lower edge), so
a pulse closer than that after it lands in the same decode and makes both copies ``invalid``. With
the paper's framing the receiver decodes at the class threshold (latency G + 2 ms) as before.

The decoder is asked for single-copy acceptance (``min_agree=1``): its messages of one agreeing copy
stay ``ok`` here, because the receiver applies its own agreement rule (``ReceiverConfig.min_agree``,
``Receiver._emit``) and the mode-1 vote across LEDs may confirm a single copy with another LED's.

Dynamic timing: stray pulses in a copy gap (a run of lone pulses whose removal leaves one dark in the
message-gap band) are dropped before the decode (``transmissions.gap_pulses``, counted in
``gap_pulses_dropped``), and while the last pulses held may still turn out to be such a run
(``transmissions.gap_pulse_pending``) the decode waits, at most until the message-gap band's upper
edge after the pulse before them. A stray pulse glued to a copy's pulse on a code dark (one dark beside it
t_off, the other out of band, a symbol gap without it) is dropped too (``transmissions.glued_pulses``,
counted in ``glued_pulses_dropped``). A copy holding a dark no copy holds inside is also read from after
it (``transmissions.lead_pieces``: clutter pulses glued in front of copy 1), and the vote reads that piece
where it has an ok copy's length (``with_pieces``).
"""

from __future__ import annotations

import numpy as np

from npulse.protocol.codebook import Codebook
from npulse.protocol.decoder import DecodedCopy, DecodedMessage, decode_edges

from .transmissions import (gap_pulse_pending, gap_pulses, glued_pulses, lead_pieces, pieces, vote_grouped, with_pieces,
                            within_transmissions)


class StreamDecoder:
    def __init__(self, cb: Codebook, scheme: str, auth=None, start_us: int | None = None):
        self.cb, self.scheme = cb, scheme
        self.auth = auth  # protocol auth.Verifier (codebooks with link.auth); replays: the receiver's guard
        L = cb.link
        self.strict = L.check_modulus is not None  # bounded gaps enforced (module doc)
        self.start_us = start_us  # where this track's observation began (None: unknown, long dark)
        self.prev_edge: int | None = None  # the last edge of the previous decode
        self.thr_done = L.t_off + L.G - 2 * L.jitter_us  # strict: dark needed after a copy to decode it
        self.thr_msg = L.t_off + (L.B + L.G) / 2
        self.thr_tx = L.t_off + (L.G + L.G_T) / 2
        if scheme == "fixed":  # frames can hold long darks: a copy ends when a frame start is empty
            self.thr_msg = L.t_off + cb.frame_periods * L.t_p + L.G / 2
            self.thr_tx = self.thr_msg + (L.G_T - L.G)
        self.parts: list[np.ndarray] = []  # edge times (int64 arrays, in time order) since the last decode
        self.levels: list[np.ndarray] = []  # their levels (1 rise, 0 fall), as extracted
        self.inserted: list[np.ndarray] = []  # per edge held: the pulse stage inserted it (no burst showed it)
        self.n = 0  # edges held
        self.last = 0  # time of the last edge held
        self.gap_pulses_dropped = 0  # stray pulses in a copy gap dropped before decoding (transmissions.gap_pulses)
        self.glued_pulses_dropped = 0  # stray pulses glued on a code dark, dropped (transmissions.glued_pulses)

    @property
    def pending(self) -> bool:
        """Whether any edge is held (a decode is pending)."""
        return self.n > 0

    def add(self, times: np.ndarray, levels: np.ndarray | None = None, inserted: np.ndarray | None = None) -> None:
        """Hold ``times`` (and their ``levels``); ``inserted``: per edge, whether the pulse stage inserted it
        for a missed burst (``darkgate.INSERTED``; None: none was)."""
        if times.size:
            self.parts.append(times)
            if levels is not None:
                self.levels.append(levels)
            self.inserted.append(np.zeros(times.size, dtype=bool) if inserted is None
                                 else np.asarray(inserted, dtype=bool))
            self.n += int(times.size)
            self.last = int(times[-1])

    def take_back_rise(self) -> bool:
        """Drop the last edge held when it is a rise without its fall (an odd count: half a pulse);
        returns whether one was dropped. The dark gate calls it when it closes (host/receiver/darkgate.py):
        a gate that drops the fall would leave every later pulse out of phase, and the decoder, which
        waits while the held edges end ON, would wait for the stream's end."""
        if self.n % 2 == 0:
            return False
        if len(self.parts) > 1:
            self.parts = [np.concatenate(self.parts)]
        self.parts[0] = self.parts[0][:-1]
        ins = np.concatenate(self.inserted)
        self.inserted = [ins[:-1]]
        if self.levels:
            lv = np.concatenate(self.levels)
            self.levels = [lv[:-1]]
        self.n -= 1
        if self.n:
            self.last = int(self.parts[0][-1])
        else:
            self.parts, self.levels, self.inserted = [], [], []
        return True

    def poll(self, now_us: int, final: bool = False) -> list[tuple[DecodedMessage, list[DecodedCopy]]]:
        """Decode what is complete at stream time ``now_us`` (``final``: the stream has ended)."""
        if not self.n:
            return []
        ends_on = self.n % 2 == 1
        dark = now_us - self.last
        if not final and (ends_on or dark < self.thr_msg or (self.strict and dark < self.thr_done)):
            return []
        if len(self.parts) > 1:
            self.parts = [np.concatenate(self.parts)]
        edges = self.parts[0]
        dropped = glued = 0
        if self.scheme == "dynamic":  # stray pulses in a copy gap are no pulses of the copies (transmissions.py)
            if not final and gap_pulse_pending(self.cb, edges, now_us):
                return []
            ins = np.concatenate(self.inserted) if self.inserted else np.zeros(edges.size, dtype=bool)
            idx = gap_pulses(self.cb, edges)
            if idx.size:
                edges, ins = _without(edges, ins, idx)
            dropped = int(idx.size)
            gl = glued_pulses(self.cb, edges, ins)  # a stray pulse glued on a code dark
            if gl.size:
                edges, ins = _without(edges, ins, gl)
            glued = int(gl.size)
        if self.strict:
            start, exact = (self.prev_edge, True) if self.prev_edge is not None else (self.start_us, False)
            result = decode_edges(self.cb, [edges], self.scheme, end_us=now_us, start_us=start, start_is_edge=exact,
                                  auth=self.auth, min_agree=1)
        else:
            result = decode_edges(self.cb, [edges], self.scheme, end_us=now_us if final else None, auth=self.auth,
                                  min_agree=1)
        R = self.cb.link.redundancy
        groups = sorted({c.group for c in result.copies})
        last = groups[-1] if groups else 0
        in_last = [c for c in result.copies if c.group == last]
        n_last = len(in_last)
        if self.scheme == "dynamic":  # a piece of a copy cut by lost pulses is not one of the R (transmissions.py)
            n_last -= sum(p for c, p in zip(result.copies, pieces(self.cb, result.copies)) if c.group == last)
        if not (final or dark >= self.thr_tx or n_last >= R):
            return []
        self.parts, self.levels, self.inserted, self.n = [], [], [], 0
        self.prev_edge = int(edges[-1])
        self.gap_pulses_dropped += dropped
        self.glued_pulses_dropped += glued
        messages = result.messages
        copies_read = result.copies
        if self.scheme == "dynamic":  # copies voted only within one transmission (transmissions.py)
            alt = lead_pieces(self.cb, edges, result.copies)  # stray pulses glued in front of a copy
            grouped = with_pieces(within_transmissions(self.cb, result.copies), alt)
            messages = vote_grouped(self.cb, grouped, min_agree=1)
            if alt:
                copies_read = grouped
        out = []
        for m in messages:
            copies = [c for c in copies_read if m.start_us <= c.start_us <= m.end_us]
            out.append((m, copies))
        return out


def _without(edges: np.ndarray, ins: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``edges`` and their ``ins`` flags without the pulses ``idx`` (pulse i: edges 2i, 2i + 1)."""
    keep = np.ones(edges.size, dtype=bool)
    keep[2 * idx] = False
    keep[2 * idx + 1] = False
    return edges[keep], ins[keep]
