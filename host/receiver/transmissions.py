"""Copies are voted only within one transmission (issue 12), by the SPEC's gap classes (Sect. 5).

The reference decoder groups a LED's copies at every transmission-class dark (>= t_off + G_T - 2J).
On a track where clutter made pulses between two transmissions the dark never reaches that class,
and ok copies a second apart were voted into one message. Inside one transmission consecutive
copies are separated by the message gap, t_off + G ± 2J, and nothing else; a boundary dark outside
that band (clutter pulses, a lost pulse at a copy's end) already makes both copies beside it
invalid (bounded gaps, SPEC.md Sect. 5). So the receiver starts a new vote group at every copy
boundary whose dark is not in the message-gap band: a transmission's copies stay together (their
gaps are in band), and copies separated by anything else are never voted together. Dynamic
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
    """``copies`` (one LED's, in time order) with ``group`` renumbered: a new group at every
    boundary dark outside the message-gap band (the last fall of a copy is ``end_us + t_on - t_p``,
    the decoder's ``end_us``)."""
    lo, hi = message_gap_band(cb)
    L = cb.link
    out, group = [], 0
    for i, c in enumerate(copies):
        if i:
            prev = copies[i - 1]
            dark = c.start_us - (prev.end_us + L.t_on - L.t_p)
            if not lo <= dark <= hi or c.group != prev.group:
                group += 1
        out.append(replace(c, group=group))
    return out


def vote_within_transmissions(cb: Codebook, copies: list[DecodedCopy]) -> list[DecodedMessage]:
    """The decoder's vote (``vote_copies``) over the groups of ``within_transmissions``."""
    msgs = vote_copies(cb, within_transmissions(cb, copies))
    return sorted(msgs, key=lambda m: (m.start_us, m.leds))
