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
from npulse.protocol.decoder import DecodedCopy, DecodedMessage, decode_edges, vote_copies


def message_gap_band(cb: Codebook) -> tuple[int, int]:
    """(lowest, highest) dark between two copies of one transmission: t_off + G ± 2J (µs)."""
    L = cb.link
    nominal = L.t_off + L.G
    return nominal - 2 * L.jitter_us, nominal + 2 * L.jitter_us


def gap_rule_applies(cb: Codebook) -> bool:
    """Whether no run of pulses of a transmission, in its timing (every edge within J), can pass for
    stray pulses in a copy gap (``gap_pulses``). A lone pulse of a transmission is a one-pulse
    symbol: a run of k of them lies between k + 1 darks t_off + X (X in {B, G}; a transmission gap
    is longer than any message gap), so with the run taken away the dark is k t_p + t_off + sum X
    ± 2J. With any X = G that exceeds the band (k t_p > 4J); with every X = B it is
    k (t_p + B) + B + t_off: the rule holds when that is never within 4J of t_off + G
    (paper-90: k = 1, 2 give 22 and 34 ms against 30 ms, 4J = 1.2 ms)."""
    L = cb.link
    k = 1
    while k * (L.t_p + L.B) + L.B <= L.G + 4 * L.jitter_us:
        if abs(k * (L.t_p + L.B) + L.B - L.G) <= 4 * L.jitter_us:
            return False
        k += 1
    return True


def _lone(cb: Codebook, edges: np.ndarray):
    """(rises, falls, left, right) of the whole pulses of ``edges``: ``left[i]`` / ``right[i]``
    whether the dark before / after pulse i is longer than any dark inside a symbol (t_off + 2J)."""
    L = cb.link
    n = edges.size // 2
    r, f = edges[0:2 * n:2].astype(np.int64), edges[1:2 * n:2].astype(np.int64)
    inner = L.t_off + 2 * L.jitter_us
    left = np.zeros(n, dtype=bool)
    right = np.zeros(n, dtype=bool)
    if n > 1:
        gap = r[1:] - f[:-1] > inner
        left[1:], right[:-1] = gap, gap
    return r, f, left, right


def gap_pulses(cb: Codebook, edges: np.ndarray) -> np.ndarray:
    """Indices of the pulses (pulse i: ``edges[2i]`` rise, ``edges[2i + 1]`` fall; one track's
    edges, in time order) that are stray pulses in a copy gap, to be dropped before decoding.

    The rule (issue 12, SPEC.md Sect. 5 "Stray pulses in a copy gap"): a run of consecutive pulses,
    with a pulse kept before it and a pulse after it, is dropped when every pulse of it is **lone**
    (the dark before it and the dark after it both longer than any dark inside a symbol,
    > t_off + 2J) and the dark from the fall before the run to the rise after it lies in the
    message-gap band t_off + G ± 2J (``message_gap_band``). That dark is exactly one copy gap, and
    no pulses of a transmission leave it: lone pulses of a transmission are one-pulse symbols
    between darks of at least t_off + B, and the codebook check ``gap_rule_applies`` keeps every
    such run's dark away from the band (else nothing is dropped). A pulse of a transmission is
    dropped only where pulses were lost or gained beside it (darks that are no copy's own), and
    what is left faces every check a copy faces (bands, bounded gaps, vouching, the vote, the
    LED-ID rule): dropping takes evidence away, it never makes a copy ok that its own timing does
    not. Runs are taken left to right, each from the last kept pulse, the shortest first. Dynamic
    timing (the caller's scheme)."""
    edges = np.asarray(edges)
    n = edges.size // 2
    if n < 3 or not gap_rule_applies(cb):
        return np.zeros(0, dtype=np.int64)
    lo, hi = message_gap_band(cb)
    r, f, left, right = _lone(cb, edges)
    lone = left & right
    out: list[int] = []
    a, i = 0, 1  # a: the last kept pulse; i: the first pulse of a run from it
    while i < n - 1:
        found = None
        if lone[i]:
            for j in range(i + 1, n):  # the run i..j-1, the pulse after it j
                span = int(r[j] - f[a])
                if span > hi:
                    break
                if span >= lo:
                    found = j
                    break
                if not lone[j]:
                    break
        if found is None:
            a, i = i, i + 1
        else:
            out.extend(range(i, found))
            a, i = found, found + 1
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


def glued_pulses(cb: Codebook, edges: np.ndarray, inserted: np.ndarray | None = None) -> np.ndarray:
    """Indices of the pulses (pulse i: ``edges[2i]`` rise, ``edges[2i + 1]`` fall; one track's edges,
    in time order, after ``drop_gap_pulses``) that are stray pulses glued to a copy's pulse on a code
    dark, to be dropped before decoding.

    The rule (issue 12, "a stray pulse glued to a copy's pulse on a code dark"): pulse i, with a kept
    pulse before it and a pulse after it, is dropped when its fall was inserted (``inserted``, per edge:
    the pulse stage found no OFF burst, the next rise came while the LED was believed ON), the dark
    before it is a dark inside a symbol (t_off ± 2J), the dark after it is no dark of a copy (neither
    t_off ± 2J nor t_off + B ± 2J), and the dark from the fall before it to the rise after it is a symbol
    gap (t_off + B ± 2J). The inserted fall is what tells the stray pulse from its neighbours: by timing
    alone, the next symbol's first pulse taken away leaves darks in band too (a pulse moved from one
    symbol to the other: a wrong reading that looks right), so without it nothing is dropped. Inside a copy
    every dark is t_off or t_off + B (± 2J), so no pulse of a transmission in its timing is ever dropped:
    the rule needs a dark out of every band beside the pulse, which only lost or gained pulses make.
    What it mends: a few leak or blade ON events on a dark LED's pixels t_off after its fall (in the
    band the dark rule, ``pulses.py``, lets through) made a rise, the LED's next symbol's rise then read
    as a missed fall: one pulse more in the symbol and a dark of B - t_on after it
    (uav-mode2-near-props tuning seed 1035, LED 1: copies 1 and 3 read ``2 2 2 2 2 2`` for
    ``2 1 2 2 2 2``). What is left faces every check a copy faces (bands, vouching, the vote): the
    rule takes a pulse away, it never makes a copy ok that its own timing does not. Pulses are taken
    left to right, each against the last kept pulse. Dynamic timing (the caller's scheme)."""
    edges = np.asarray(edges)
    n = edges.size // 2
    if n < 3 or inserted is None:
        return np.zeros(0, dtype=np.int64)
    ins_fall = np.asarray(inserted, dtype=bool)[1:2 * n:2]
    L = cb.link
    J2 = 2 * L.jitter_us
    r, f = edges[0:2 * n:2].astype(np.int64), edges[1:2 * n:2].astype(np.int64)

    def inner(d):
        return abs(d - L.t_off) <= J2

    def sym_gap(d):
        return abs(d - L.t_off - L.B) <= J2

    out: list[int] = []
    a = 0  # the last kept pulse
    for i in range(1, n - 1):
        dl, dr, span = int(r[i] - f[a]), int(r[i + 1] - f[i]), int(r[i + 1] - f[a])
        if ins_fall[i] and sym_gap(span) and inner(dl) and not inner(dr) and not sym_gap(dr):
            out.append(i)
        else:
            a = i
    return np.asarray(out, dtype=np.int64)


def gap_pulse_pending(cb: Codebook, edges: np.ndarray, now_us: int) -> bool:
    """Whether the last pulses of ``edges`` (ending on a fall) may still turn out to be stray pulses
    in a copy gap (``gap_pulses``) once the next rise comes: for a pulse a before them, the pulses
    after a are lone so far (the dark after the last one is still open), the last one's fall leaves
    room for a lone dark before the band's upper edge (f_last + t_off + 2J < f_a + t_off + G + 2J),
    and that edge is not yet past at ``now_us``. A streaming decoder waits then: counted as a copy,
    a stray pulse would close the transmission one copy early (R copies in: the third copy decoded
    alone, apart from the first two). Real pulses never hold it: a lone pulse of a transmission
    comes at least t_off + B after the fall before it, so the decoder, which polls only after
    t_off + (B + G) / 2 of dark, is already past that edge."""
    edges = np.asarray(edges)
    n = edges.size // 2
    if n < 2 or edges.size % 2 or not gap_rule_applies(cb):
        return False
    _, hi = message_gap_band(cb)
    inner = cb.link.t_off + 2 * cb.link.jitter_us
    r, f, left, right = _lone(cb, edges)
    for a in range(n - 2, -1, -1):
        if not left[a + 1] or (a + 1 < n - 1 and not right[a + 1]):
            return False
        edge = int(f[a]) + hi
        if f[n - 1] + inner < edge and now_us < edge:
            return True
        if f[n - 1] + inner >= edge:
            return False
    return False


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


def vote_within_transmissions(cb: Codebook, copies: list[DecodedCopy], min_agree: int = 2,
                              alternatives: dict[int, DecodedCopy] | None = None) -> list[DecodedMessage]:
    """The decoder's vote (``vote_copies``, with its ``min_agree``) over the groups of ``within_transmissions``;
    ``alternatives``: ``lead_pieces`` of the copies (``with_pieces`` picks where they are read)."""
    return vote_grouped(cb, with_pieces(within_transmissions(cb, copies), alternatives or {}), min_agree)


def vote_grouped(cb: Codebook, grouped: list[DecodedCopy], min_agree: int = 2) -> list[DecodedMessage]:
    """``vote_copies`` over copies already grouped (``within_transmissions``, ``with_pieces``), in time order."""
    return sorted(vote_copies(cb, grouped, min_agree), key=lambda m: (m.start_us, m.leds))


def lead_pieces(cb: Codebook, edges: np.ndarray, copies: list[DecodedCopy]) -> dict[int, DecodedCopy]:
    """Per copy index: the copy's reading without the pulses before a dark that no copy holds inside,
    when it has one (issue 12, "stray pulses glued in front of a copy").

    Inside a copy every dark is t_off or t_off + B (± 2J); between copies t_off + G or more. A dark
    longer than t_off + B + 2J that the decoder still read as a symbol gap (below the midpoint to the
    message gap) is no dark of one copy: either pulses were lost at a symbol's end, or the pulses
    before it are not the copy's own — clutter on the track before the LED's first copy (a dark LED's
    pixels, a frame edge, a blade: uav-mode2-near-props tuning seed 1030, 15 clutter pulses glued in
    front of copy 1, read ``0 LED_4 8 1 1 1 9 6 1`` for ``1 1 1 9 6 1``). The piece after the last
    such dark is decoded on its own, its leading dark known exactly (``start_is_edge``): that dark fits
    no copy boundary, so the piece is invalid and its first symbol is not vouched for; the others are
    vouched by their own timing. ``vote_within_transmissions`` reads the piece instead of the copy only
    where the piece has the length of an ok copy of its group (the pulses before it were stray) and
    the copy has not (so a copy that lost a pulse keeps its own reading). The paper's framing only
    (positional vouching; checked framings vouch nothing of an invalid copy)."""
    out: dict[int, DecodedCopy] = {}
    L = cb.link
    if L.check_modulus is not None or L.drone_ids is not None or L.auth is not None:
        return out
    edges = np.asarray(edges, dtype=np.int64)
    longest_inside = L.t_off + L.B + 2 * L.jitter_us
    for i, c in enumerate(copies):
        if c.status == "ok":
            continue
        a = int(np.searchsorted(edges, c.start_us))
        b = int(np.searchsorted(edges, c.end_us - L.t_p + L.t_on))  # the copy's last fall
        if a % 2 or b >= edges.size or b % 2 == 0 or b <= a:
            continue
        seg = edges[a:b + 1]
        dark = seg[2::2] - seg[1:-1:2]  # fall k -> rise k + 1
        far = np.flatnonzero(dark > longest_inside)
        if not far.size:
            continue
        k = int(far[-1])  # the piece starts at pulse k + 1
        sub = seg[2 * k + 2:]
        res = decode_edges(cb, [sub], "dynamic", start_us=int(seg[2 * k + 1]), start_is_edge=True, min_agree=1)
        if len(res.copies) != 1:
            continue
        piece = res.copies[0]
        why = (f"read from {piece.start_us} µs: the pulses before a dark of {int(dark[k])} µs (no copy holds "
               f"such a dark inside) are not its own")
        out[i] = replace(piece, group=c.group, status="invalid", reason="; ".join(r for r in (piece.reason, why) if r))
    return out


def with_pieces(copies: list[DecodedCopy], alternatives: dict[int, DecodedCopy]) -> list[DecodedCopy]:
    """``copies`` (grouped: ``within_transmissions``) with a copy replaced by its ``lead_pieces``
    reading where that reading has the length of an ok copy of its group and the copy has not."""
    if not alternatives:
        return copies
    ok_lengths: dict[int, set[int]] = {}
    for c in copies:
        if c.status == "ok":
            ok_lengths.setdefault(c.group, set()).add(len(c.symbols))
    out = []
    for i, c in enumerate(copies):
        alt = alternatives.get(i)
        lengths = ok_lengths.get(c.group, set())
        if alt is not None and len(alt.symbols) in lengths and len(c.symbols) not in lengths:
            c = replace(alt, group=c.group)
        out.append(c)
    return out
