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
"""

from __future__ import annotations

from dataclasses import replace

from npulse.protocol.codebook import Codebook
from npulse.protocol.decoder import DecodedCopy, DecodedMessage, vote_copies


def message_gap_band(cb: Codebook) -> tuple[int, int]:
    """(lowest, highest) dark between two copies of one transmission: t_off + G ± 2J (µs)."""
    L = cb.link
    nominal = L.t_off + L.G
    return nominal - 2 * L.jitter_us, nominal + 2 * L.jitter_us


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
    (The last fall of a copy is ``end_us + t_on - t_p``, the decoder's ``end_us``.)"""
    lo, hi = message_gap_band(cb)
    L = cb.link
    R = L.redundancy
    j2 = 2 * L.jitter_us
    out, group, first, longest, n = [], 0, None, 0, 0
    for i, c in enumerate(copies):
        length = c.end_us - c.start_us
        if i:
            prev = copies[i - 1]
            dark = c.start_us - (prev.end_us + L.t_on - L.t_p)
            span = (R - 1) * (max(longest, length) + L.t_off + L.G + j2)
            fits = (len(c.counts) >= 2 and len(first.counts) >= 2 and dark < L.t_off + L.G_T - j2
                    and c.start_us - first.start_us <= span)
            if c.group != prev.group or n >= R or not (lo <= dark <= hi or fits):
                group, first, longest, n = group + 1, None, 0, 0
        if first is None:
            first = c
        longest, n = max(longest, length), n + 1
        out.append(replace(c, group=group))
    return out


def vote_within_transmissions(cb: Codebook, copies: list[DecodedCopy], min_agree: int = 2) -> list[DecodedMessage]:
    """The decoder's vote (``vote_copies``, with its ``min_agree``) over the groups of ``within_transmissions``."""
    msgs = vote_copies(cb, within_transmissions(cb, copies), min_agree)
    return sorted(msgs, key=lambda m: (m.start_us, m.leds))
