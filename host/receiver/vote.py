"""Stage 6: the vote across LEDs (mode 1). Messages of different tracks that overlap in time are
voted into one record (the protocol's ``vote_across_leds``), once no track can still add to the
group: ``hold_us`` after its last member was emitted. The vote is per body, never across bodies:
a time group is first split into bodies (``bodies.group_bodies``: drone ID, layout, synchrony, motion)."""

from __future__ import annotations

from dataclasses import replace

from npulse.protocol.codebook import Codebook
from npulse.protocol.decoder import vote_across_leds

from .bodies import BodyConfig, Motion, body_drone, group_bodies
from .message import Message

VOTED_KINDS = ("value1", "predefined", "text")  # contents a mode-1 broadcast can carry


class VoteStage:
    def __init__(self, cb: Codebook, hold_us: int, bodies: BodyConfig | None = None, motion: Motion | None = None,
                 min_agree: int = 2):
        """``min_agree``: a vote is ok only when this many copies (summed over its LEDs) agree."""
        self.cb, self.hold_us, self.min_agree = cb, hold_us, min_agree
        self.bodies, self.motion = bodies or BodyConfig(), motion
        self.pending: list[Message] = []

    def offer(self, msg: Message) -> None:
        """Take part in the vote: a per-LED message whose copies decoded ``ok`` (even when it was
        marked incomplete for too few agreeing copies: the other LEDs may confirm it)."""
        d = msg.decoded
        if d is not None and d.content.kind in VOTED_KINDS and d.status == "ok":
            self.pending.append(replace(msg, status="ok"))

    def deadlines(self) -> list[int]:
        """Stream times at which a group may close (for the idle jump)."""
        return [m.t_us + self.hold_us for m in self.pending]

    def run(self, now: int, final: bool) -> list[Message]:
        if not self.pending:
            return []
        ready_before = now - self.hold_us if not final else None
        self.pending.sort(key=lambda m: m.start_us)
        groups: list[list[Message]] = []
        for m in self.pending:
            if groups and m.start_us <= max(g.end_us for g in groups[-1]):
                groups[-1].append(m)
            else:
                groups.append([m])
        out, keep = [], []
        for g in groups:
            done = final or max(m.t_us for m in g) <= ready_before
            if not done:
                keep += g
                continue
            for body in group_bodies(g, self.bodies, self.motion):
                out += self._vote_body(body, now)
        self.pending = keep
        return out

    def _vote_body(self, g: list[Message], now: int) -> list[Message]:
        """The mode-1 vote over the messages of one body (at least two tracks)."""
        tracks = tuple(sorted({m.track for m in g}))
        if len(tracks) < 2:
            return []
        kinds = {m.content.kind for m in g}
        if kinds != {"value1"} and len({m.symbols for m in g}) != 1:
            return []  # different offline messages per LED: mode 2, not a mode-1 broadcast
        v = vote_across_leds(self.cb, [m.decoded for m in g], self.min_agree)[0]
        drone = v.drone if v.drone is not None else body_drone(g)
        return [Message(now, v.start_us, v.end_us, None, tracks, None, v.symbols, v.content, v.status,
                        v.copies, v.agree, (), (), None, "voted", v.reason, None, v, drone=drone)]
