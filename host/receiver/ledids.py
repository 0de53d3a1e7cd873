"""Mode 3: an LED ID is confirmed only by the other LEDs of its transmission (SPEC.md, Sect. 3, "LED IDs").

A mode-3 transmission is all P LEDs sending their own IDs at once, from one common start (Sect. 4,
rules 3-4): LED k sends ``LED_k`` R times, copy c starting at T0 + (c - 1)(l + G), l its copy length
(k t_p for the dynamic scheme). An LED ID is one symbol of 1..P pulses, so stray pulses a message gap
apart (sparks, blade flashes) make copies that agree on ``LED_1`` (the real sparklers recording gave
such ok messages on tracks with no LED). The rule: an ``ok`` LED ID message of one track is reported
``ok`` only beside at least one other ok LED ID message

- of a **different ID** (two tracks reading the same ID confirm nothing: one noise process makes both),
- on **another track**, at most ``body_px`` away in the image (one body's layout, ``bodies.BodyConfig``),
- of the **same transmission**: their transmission starts, T0 = s - j (l + G) for j = 0..R-1 from
  the start s and length l of a copy that carries the ID (which copy it was is unknown), agree
  within 4 J (both starts and lengths are within J, 2J of nominal).

Until then it is held (not emitted); a message not confirmed by the time every LED of its
transmission must have been decoded (its start + R (l_max + G) + t_off + G_T, l_max the longest LED
ID copy; past that the decoder has emitted every copy group of that transmission) is emitted
``incomplete`` with the reason. Confirmation can come from a message already emitted ok. A codebook
of one LED (P = 1) has no partner: the rule does not apply there. Units: µs, px.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from npulse.protocol.codebook import Codebook
from npulse.protocol.errors import EncodeError
from npulse.protocol.schemes import effective

from .bodies import BodyConfig
from .message import Message


@dataclass
class _Held:
    msg: Message
    starts: tuple[int, ...]  # the candidate transmission starts T0 (µs)
    deadline: int  # stream time after which no partner can come


class LedIdStage:
    def __init__(self, cb: Codebook, scheme: str = "dynamic", bodies: BodyConfig | None = None, margin_us: int = 0):
        """``margin_us``: added to every deadline (the caller's decode granularity: its step, hold)."""
        L = cb.link
        self.cb, self.R, self.G = cb, L.redundancy, L.G
        self.on = L.leds > 1
        self.tol = 4 * L.jitter_us
        self.body_px = (bodies or BodyConfig()).body_px
        self.span = self._span(cb, scheme) + margin_us
        self.held: list[_Held] = []
        self.done: list[_Held] = []  # confirmed, already emitted: they confirm later ones

    @staticmethod
    def _span(cb: Codebook, scheme: str) -> int:
        """From a transmission's start to when every LED's LED ID message of it has been decoded:
        R (l_max + G) + t_off + G_T, l_max the longest LED ID copy (its ID and any check, drone-ID
        and authentication symbols, those at the largest count)."""
        try:
            ecb, timing = effective(cb, scheme)
        except EncodeError:  # a scheme this codebook cannot use (the receiver decodes nothing ok with it)
            ecb, timing = cb, "dynamic"
        L = ecb.link
        extra = (L.check_modulus is not None) + (L.drone_ids is not None)
        if L.auth is not None:
            extra += (L.auth.counter_bits + L.auth.tag_bits) // L.auth.bits_per_symbol
        id_max = max((s.pulses for s in ecb.symbols if s.kind == "led_id"), default=1)
        if timing == "fixed":
            longest = (1 + extra) * ecb.frame_periods * L.t_p
        elif timing == "ascii":
            longest = 2 * 9 * L.t_p  # "#k": two characters
        else:
            longest = id_max * L.t_p + extra * (max(s.pulses for s in ecb.symbols) * L.t_p + L.B)
        return L.redundancy * (longest + L.G) + L.t_off + L.G_T

    def wants(self, msg: Message) -> bool:
        """Whether ``msg`` must wait for confirmation: an ok LED ID message (P > 1)."""
        return self.on and msg.status == "ok" and msg.content.kind == "led_id"

    def offer(self, msg: Message, copy: tuple[int, int]) -> None:
        """Hold ``msg``; ``copy``: (start, end) µs of one copy that carries its ID."""
        s, e = copy
        starts = tuple(s - j * (e - s + self.G) for j in range(self.R))
        self.held.append(_Held(msg, starts, msg.start_us + self.span))

    def deadlines(self) -> list[int]:
        """Stream times at which a held message is released unconfirmed (for the idle jump)."""
        return [h.deadline for h in self.held]

    def _match(self, a: _Held, b: _Held) -> bool:
        ma, mb = a.msg, b.msg
        if ma.track == mb.track or ma.content.led_id == mb.content.led_id:
            return False
        if ma.position is not None and mb.position is not None:
            dx, dy = ma.position[0] - mb.position[0], ma.position[1] - mb.position[1]
            if (dx * dx + dy * dy) ** 0.5 > self.body_px:
                return False
        return any(abs(x - y) <= self.tol for x in a.starts for y in b.starts)

    def run(self, now: int, final: bool = False) -> list[Message]:
        """The held messages that are confirmed (``ok``) or can no longer be (``incomplete``)."""
        if not self.held:
            return []
        out, keep = [], []
        confirmed = set()
        for i, h in enumerate(self.held):
            if any(self._match(h, o) for o in self.done) or any(
                    self._match(h, o) for j, o in enumerate(self.held) if j != i):
                confirmed.add(i)
        for i, h in enumerate(self.held):
            if i in confirmed:
                out.append(replace(h.msg, t_us=now))
                self.done.append(h)
            elif final or now >= h.deadline:
                why = "no other LED ID of the same transmission confirms it (mode 3: all LEDs send their IDs at once)"
                out.append(replace(h.msg, t_us=now, status="incomplete",
                                   reason="; ".join(r for r in (h.msg.reason, why) if r)))
            else:
                keep.append(h)
        self.held = keep
        self.done = [h for h in self.done if now < h.deadline + self.span]  # bounded memory
        return out
