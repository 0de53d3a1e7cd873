"""SAR and MAR exactly as the paper defines them (Sect. III-C).

SAR = correctly received symbols / transmitted symbols, over every transmitted copy on every LED
(a copy's symbols are compared position by position with what the receiver decoded for that copy).
MAR = correctly received messages / transmitted messages, where a message is what one transmission
sends on one LED (modes 2, 3) or on all LEDs (mode 1: received if decoded correctly from at least
one LED, or by the vote across LEDs), after voting over its R copies.
A decoded copy is matched to a transmitted one by LED (the nearest truth LED image position to the
track, within ``gate_px`` and within 0.45 x the smallest LED spacing, so the match is unambiguous)
and start time (within ``t_tol_us``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np


@dataclass(frozen=True)
class TruthCopy:
    led: int
    transmission: int
    copy: int
    start_us: int
    end_us: int
    symbols: tuple[str, ...]


@dataclass
class Score:
    symbols_sent: int = 0
    symbols_ok: int = 0
    messages_sent: int = 0
    messages_ok: int = 0
    spurious_ok: int = 0  # ok messages that match nothing that was sent
    details: list = field(default_factory=list)

    @property
    def sar(self) -> float:
        return 100.0 * self.symbols_ok / self.symbols_sent if self.symbols_sent else float("nan")

    @property
    def mar(self) -> float:
        return 100.0 * self.messages_ok / self.messages_sent if self.messages_sent else float("nan")

    def to_dict(self) -> dict:
        return {"SAR": self.sar, "MAR": self.mar, "symbols_sent": self.symbols_sent, "symbols_ok": self.symbols_ok,
                "messages_sent": self.messages_sent, "messages_ok": self.messages_ok,
                "spurious_ok": self.spurious_ok}


def _symbols_correct(sent: Sequence[str], got: Sequence[str | None]) -> int:
    return sum(1 for a, b in zip(sent, got) if a == b)


def score(truth: Sequence[TruthCopy], modes: dict[int, int], messages, led_positions: Callable[[int], np.ndarray],
          gate_px: float = 20.0, t_tol_us: int = 3000) -> Score:
    """Score receiver ``messages`` (host.receiver.Message) against the transmitted copies."""
    s = Score()
    led_msgs: dict[int, list] = {}
    for m in messages:
        if m.kind != "led" or m.position is None:
            continue
        # Message.position is the track's position at position_us (the start of its last supporting copy)
        pos = led_positions(m.position_us if m.position_us is not None else m.t_us)
        d = np.hypot(pos[:, 0] - m.position[0], pos[:, 1] - m.position[1])
        led = int(np.argmin(d))
        pair = np.hypot(pos[:, None, 0] - pos[None, :, 0], pos[:, None, 1] - pos[None, :, 1])
        spacing = float(np.min(pair[np.triu_indices(len(pos), 1)])) if len(pos) > 1 else np.inf
        if d[led] <= min(gate_px, 0.45 * spacing):
            led_msgs.setdefault(led, []).append(m)
    voted = [m for m in messages if m.kind == "voted"]
    # SAR over copies
    for c in truth:
        s.symbols_sent += len(c.symbols)
        best = 0
        for m in led_msgs.get(c.led, []):
            for start, syms in zip(m.copy_starts, m.copy_symbols):
                if abs(start - c.start_us) <= t_tol_us:
                    best = max(best, _symbols_correct(c.symbols, syms))
        s.symbols_ok += best
    # MAR over messages
    units: dict[tuple, list[TruthCopy]] = {}
    for c in truth:
        key = (c.transmission,) if modes.get(c.transmission) == 1 else (c.transmission, c.led)
        units.setdefault(key, []).append(c)
    matched_ok = set()
    for key, copies in units.items():
        s.messages_sent += 1
        want = copies[0].symbols
        t0, t1 = min(c.start_us for c in copies), max(c.end_us for c in copies)
        leds = {c.led for c in copies}
        ok = False
        for led in leds:
            for m in led_msgs.get(led, []):
                if m.status == "ok" and m.symbols == want and m.start_us <= t1 + t_tol_us and m.end_us >= t0 - t_tol_us:
                    ok = True
                    matched_ok.add(id(m))
        for m in voted:
            if m.status == "ok" and m.symbols == want and m.start_us <= t1 + t_tol_us and m.end_us >= t0 - t_tol_us:
                ok = True
                matched_ok.add(id(m))
        s.messages_ok += ok
        s.details.append({"unit": list(key), "symbols": list(want), "ok": ok})
    for m in messages:
        if m.status == "ok" and id(m) not in matched_ok:
            sent = any(m.symbols == cs[0].symbols for cs in units.values())
            if not sent:
                s.spurious_ok += 1
    return s
