"""Copies are voted only within one transmission (issue 12), by the SPEC's gap classes (Sect. 5).

The reference decoder groups a LED's copies at every transmission-class dark (>= t_off + G_T - 2J).
On a track where clutter made pulses between two transmissions the dark never reaches that class,
and ok copies a second apart were voted into one message. Inside one transmission consecutive
copies are separated by the message gap, t_off + G ± 2J, and nothing else; a boundary dark outside
that band (clutter pulses, a lost pulse at a copy's end) already makes both copies beside it
invalid (bounded gaps, SPEC.md Sect. 5). So the receiver starts a new vote group at a copy
boundary whose dark is not in the message-gap band, unless the copy still lies within the span of
the transmission its group began (``within_transmissions``: a pulse lost at a copy's edge stretches
one dark but leaves the other copies where they were; uav-mode2 seed 1 lost a value at 6.2 s when
copy 1 was cut off from copy 3). Copies more than one transmission's span apart are never voted
together. Dynamic
timing only (the scheme whose copies end on a fall; fixed and ASCII frames keep the decoder's groups).

Before the decoder sees a track's edges, a stray pulse in a copy gap is dropped (``gap_pulses``,
SPEC.md Sect. 5 "A stray pulse in a copy gap"): a blade pass or a moving frame edge beside the LED
lands one pulse inside the 31 ms dark between two copies, which splits that dark into two out of
its band, and both copies beside it were lost (uav-mode3-near-props: 15 of 26 lost LED IDs).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from npulse.protocol.codebook import Codebook
from npulse.protocol.decoder import DecodedCopy, DecodedMessage, vote_copies


def message_gap_band(cb: Codebook) -> tuple[int, int]:
    """(lowest, highest) dark between two copies of one transmission: t_off + G ± 2J (µs)."""
    L = cb.link
    nominal = L.t_off + L.G
    return nominal - 2 * L.jitter_us, nominal + 2 * L.jitter_us


def gap_rule_applies(cb: Codebook) -> bool:
    """Whether no pulse of a transmission, in its timing (every edge within J), can pass for a stray
    pulse in a copy gap (``gap_pulses``): a lone pulse of a transmission is a one-pulse symbol, its
    darks t_off + X and t_off + Y (X, Y in {B, G}; a transmission gap is longer than any message
    gap), so with it taken away the dark is t_p + t_off + X + Y ± 2J. Only X = Y = B can come near
    t_off + G ± 2J: the rule holds when |t_p + 2B - G| > 4J (paper-90: 8 ms against 1.2 ms)."""
    L = cb.link
    return abs(L.t_p + 2 * L.B - L.G) > 4 * L.jitter_us


def gap_pulses(cb: Codebook, edges: np.ndarray) -> np.ndarray:
    """Indices of the pulses (pulse i: ``edges[2i]`` rise, ``edges[2i + 1]`` fall; one track's
    edges, in time order) that are stray pulses in a copy gap, to be dropped before decoding.

    The rule (issue 12, SPEC.md Sect. 5 "A stray pulse in a copy gap"): pulse i, with a pulse kept
    before it and a pulse after it, is dropped when it is **lone** (the dark before it and the dark
    after it are both longer than any dark inside a symbol, > t_off + 2J) and the dark from the fall
    before it to the rise after it lies in the message-gap band t_off + G ± 2J (``message_gap_band``).
    That dark is exactly what one copy gap is, and no pulse of a transmission makes it: a lone pulse
    of a transmission is a one-pulse symbol between darks of at least t_off + B, and the codebook
    check ``gap_rule_applies`` keeps t_p + 2B + t_off away from the band (else nothing is dropped).
    A pulse of a transmission is dropped only where pulses were lost or gained beside it (darks
    that are no copy's own), and what is left faces every check a copy faces (bands, bounded gaps,
    vouching, the vote, the LED-ID rule): dropping takes evidence away, it never makes a copy ok
    that was not one in its own timing. Pulses are taken left to right; after a drop the next
    pulse's dark before it is measured from the kept pulse (it is then a copy gap or longer, so two
    pulses side by side are never both dropped). Dynamic timing (the caller's scheme)."""
    edges = np.asarray(edges)
    n = edges.size // 2
    if n < 3 or not gap_rule_applies(cb):
        return np.zeros(0, dtype=np.int64)
    L = cb.link
    lo, hi = message_gap_band(cb)
    inner = L.t_off + 2 * L.jitter_us  # the longest dark inside a symbol
    r, f = edges[0:2 * n:2].astype(np.int64), edges[1:2 * n:2].astype(np.int64)
    before = r[1:-1] - f[:-2]  # dark before pulse i (i = 1..n-2), from the pulse before it
    after = r[2:] - f[1:-1]
    span = r[2:] - f[:-2]
    cand = np.flatnonzero((before > inner) & (after > inner) & (span >= lo) & (span <= hi)) + 1
    out, last_dropped = [], -2
    for i in cand.tolist():
        if i == last_dropped + 1:  # the pulse before it was dropped: its dark before is a copy gap or longer
            continue
        out.append(i)
        last_dropped = i
    return np.asarray(out, dtype=np.int64)


def drop_gap_pulses(cb: Codebook, edges: np.ndarray) -> tuple[np.ndarray, int]:
    """``edges`` without the pulses ``gap_pulses`` finds, and how many pulses were dropped."""
    idx = gap_pulses(cb, edges)
    if not idx.size:
        return edges, 0
    keep = np.ones(edges.size, dtype=bool)
    keep[2 * idx] = False
    keep[2 * idx + 1] = False
    return edges[keep], int(idx.size)


def gap_pulse_pending(cb: Codebook, edges: np.ndarray, now_us: int) -> bool:
    """Whether the last pulse of ``edges`` (ending on a fall) may still turn out to be a stray
    pulse in a copy gap (``gap_pulses``) once the next rise comes: it is lone on its left (the dark
    before it > t_off + 2J), its fall leaves room for a lone dark before the band's upper edge
    (f + t_off + 2J < f_prev + t_off + G + 2J), and that edge is not yet past at ``now_us``. A
    streaming decoder waits then: counted as a copy, it would close the transmission one copy early
    (R copies in: the third copy decoded alone, apart from the first two)."""
    edges = np.asarray(edges)
    n = edges.size // 2
    if n < 2 or edges.size % 2 or not gap_rule_applies(cb):
        return False
    L = cb.link
    _, hi = message_gap_band(cb)
    inner = L.t_off + 2 * L.jitter_us
    f_prev, r, f = int(edges[-3]), int(edges[-2]), int(edges[-1])
    return r - f_prev > inner and f + inner < f_prev + hi and now_us < f_prev + hi


def _grouping(cb: Codebook, copies: list[DecodedCopy]) -> list[tuple[int, bool]]:
    """Per copy (one LED's, in time order): (vote group, whether it is a piece). The rule: see
    ``within_transmissions``."""
    lo, hi = message_gap_band(cb)
    L = cb.link
    R = L.redundancy
    j2 = 2 * L.jitter_us
    out, group, first, longest, n, n_pieces = [], 0, None, 0, 0, 0
    for i, c in enumerate(copies):
        length = c.end_us - c.start_us
        piece = False
        if i:
            prev = copies[i - 1]
            dark = c.start_us - (prev.end_us + L.t_on - L.t_p)
            span = (R - 1) * (max(longest, length) + L.t_off + L.G + j2)
            in_band = lo <= dark <= hi
            fits = (len(c.counts) >= 2 and len(first.counts) >= 2 and dark < L.t_off + L.G_T - j2
                    and c.start_us - first.start_us <= span)
            beyond = n_pieces and c.start_us - first.start_us > span  # a group with pieces: by position only
            if c.group != prev.group or n >= R or beyond or not (in_band or fits):
                group, first, longest, n, n_pieces = group + 1, None, 0, 0, 0
            else:
                piece = not in_band
        if first is None:
            first = c
        longest, n, n_pieces = max(longest, length), n + (0 if piece else 1), n_pieces + piece
        out.append((group, piece))
    return out


def pieces(cb: Codebook, copies: list[DecodedCopy]) -> list[bool]:
    """Per copy: whether it joined its group over a boundary dark outside the message-gap band (a
    piece: it does not count toward the R copies of its transmission; ``within_transmissions``)."""
    return [p for _, p in _grouping(cb, copies)]


def within_transmissions(cb: Codebook, copies: list[DecodedCopy]) -> list[DecodedCopy]:
    """``copies`` (one LED's, in time order) with ``group`` renumbered. A new group starts at a
    transmission-class boundary (the decoder's group), after R copies, and at a boundary dark
    outside the message-gap band unless the copy still fits the transmission its group began:
    dark < t_off + G_T - 2J (not a transmission gap) and its start at most (R - 1)(l + t_off + G +
    2J) after the group's first copy, l the longest copy length seen in the group. A pulse lost at
    a copy's edge stretches one dark by a few t_p without moving the copies after it, so copy 1 and
    copy 3 of that transmission still vote together; copies a transmission or more apart never do.
    Only for copies of two or more symbols: single pulses of clutter make one-symbol copies (LED_1)
    that agree whenever their spacing fits, while two clutter-made copies of several symbols agree
    only by chance.
    Pieces (issue 14, UAV 20 m at t_p 100 µs, seeds 5000/5001 at 160 ms): pulses lost inside a copy
    (a dark of 2.5 ms in copy 1) cut it in two, each piece a "copy" (both invalid, bounded gaps).
    A copy that joined over a dark outside the band is such a piece and does not count toward the
    R copies, else copy 1's two pieces and copy 2 made R and copy 3 was voted alone (two messages of
    the same symbols, each 1 of 3). A group that holds a piece admits a copy only by position: at
    most (R - 1)(l + t_off + G + 2J) after its first copy (the fits rule's span), so a copy after
    copy R with a dark in the band by chance (clutter) stays out, as the count kept it out before.
    (The last fall of a copy is ``end_us + t_on - t_p``, the decoder's ``end_us``.)"""
    return [replace(c, group=g) for c, (g, _) in zip(copies, _grouping(cb, copies))]


def vote_within_transmissions(cb: Codebook, copies: list[DecodedCopy], min_agree: int = 2) -> list[DecodedMessage]:
    """The decoder's vote (``vote_copies``, with its ``min_agree``) over the groups of ``within_transmissions``."""
    msgs = vote_copies(cb, within_transmissions(cb, copies), min_agree)
    return sorted(msgs, key=lambda m: (m.start_us, m.leds))
