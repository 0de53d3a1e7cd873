"""The timeline: exact ON/OFF edge times (integer µs) of every LED (SPEC.md, Sect. 4).

This is the model the firmware must reproduce within ±10 µs and the one the receiver is tested
against. Per LED the edges alternate rising, falling, ... and every LED starts OFF.

Copy rules: a copy's end ``e`` is the end of its last pulse period (dynamic: slot end - B; fixed: end
of its last frame; ascii: end of its last stop bit). The next copy on the same LED starts at e + G.
The next transmission starts at max(requested start, max over LEDs of the last e + G_T).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from . import check, droneid
from .codebook import Codebook
from .errors import EncodeError, TimelineError
from .messages import Transmission
from .schemes import ascii_bits, effective, symbols_to_text


@dataclass(frozen=True)
class CopyRecord:
    """Where one copy of one LED's message lies on the timeline."""

    led: int  # 0-based
    transmission: int
    copy: int
    start_us: int
    end_us: int  # e: end of the last pulse period (frame, stop bit)
    slot_us: int  # the paper's duration T of this copy
    symbols: tuple[str, ...]
    drone: int | None = None  # the transmitter ID in the copy's header (None: the codebook has none)


@dataclass
class Timeline:
    scheme: str
    leds: int
    edges: list[np.ndarray]
    copies: list[CopyRecord] = field(default_factory=list)
    transmissions: list[Transmission] = field(default_factory=list)
    transmission_starts: list[int] = field(default_factory=list)
    end_us: int = 0  # end of the last copy plus G_T: where a following transmission could start
    fingerprint: str = ""
    drone: int | None = None  # the transmitter ID every copy carries (link.drone_ids; None: none)

    def to_csv(self, path: str | Path) -> None:
        """Write ``led,t_us,level`` rows (led 0-based, level 1 = rising edge), ordered by time."""
        write_edges_csv(path, self.edges)

    def level_at(self, led: int, t_us) -> np.ndarray:
        """LED state (0/1) at the given times: odd number of edges at or before t means ON."""
        return (np.searchsorted(self.edges[led], np.asarray(t_us), side="right") % 2).astype(np.int8)


def symbol_pulse_edges(start: int, pulses: int, t_p: int, t_on: int) -> np.ndarray:
    """Edges of ``pulses`` pulses from ``start``: rising at start + k t_p, falling t_on later."""
    rise = start + t_p * np.arange(pulses, dtype=np.int64)
    return np.column_stack((rise, rise + t_on)).ravel()


def copy_edges(cb: Codebook, names: Sequence[str], start: int, timing: str,
               drone: int | None = None) -> tuple[np.ndarray, int, int]:
    """(edges, end e, slot duration T) of one copy of a message starting at ``start`` (µs);
    ``drone``: the transmitter ID of the header symbol (codebooks with ``link.drone_ids``)."""
    link = cb.link
    parts: list[np.ndarray] = []
    if timing in ("dynamic", "fixed"):
        # the transmitter-ID header first (protocol/droneid.py), covered by the check like the data
        counts = droneid.header_counts(link, drone) + [cb.symbol(n).pulses for n in names]
        if link.check_modulus is not None:  # the checked framing: one check symbol ends every copy
            counts.append(check.rule_of(cb).check_count(counts))
    if timing == "dynamic":
        s = start
        for p in counts:
            parts.append(symbol_pulse_edges(s, p, link.t_p, link.t_on))
            s += p * link.t_p + link.B
        return _cat(parts), s - link.B, s - start
    if timing == "fixed":
        frame = cb.frame_periods * link.t_p
        for i, p in enumerate(counts):
            parts.append(symbol_pulse_edges(start + i * frame, p, link.t_p, link.t_on))
        end = start + len(counts) * frame
        return _cat(parts), end, end - start
    if timing == "ascii":
        if link.check_modulus is not None or link.drone_ids is not None:
            raise EncodeError("the ASCII baseline carries no check symbol and no drone ID: a checked codebook "
                              "cannot use it")
        text = symbols_to_text(cb, names)
        bits = np.array([b for ch in text for b in ascii_bits(ch)], dtype=np.int8)
        change = np.flatnonzero(np.diff(np.concatenate(([0], bits, [0]))))
        edges = start + change.astype(np.int64) * link.t_p
        end = start + len(bits) * link.t_p
        return edges, end, end - start
    raise EncodeError(f"unknown timing {timing!r}")


def _cat(parts: list[np.ndarray]) -> np.ndarray:
    return np.concatenate(parts) if parts else np.zeros(0, dtype=np.int64)


def message_duration_us(cb: Codebook, names: Sequence[str], scheme: str = "dynamic",
                        drone: int | None = None) -> int:
    """The paper's duration T of one copy (dynamic: sum(p t_p + B); fixed: n N t_p; ascii: 9 n t_p)."""
    ecb, timing = effective(cb, scheme)
    return copy_edges(ecb, names, 0, timing, drone)[2]


def build_timeline(cb: Codebook, transmissions: Iterable[Transmission], scheme: str = "dynamic",
                   redundancy: int | None = None, drone: int | None = None) -> Timeline:
    """Edges of every LED for the transmissions, each sent R times (SPEC.md, Sect. 4); ``drone``:
    the transmitter ID every copy's header carries (required with ``link.drone_ids``, else None)."""
    ecb, timing = effective(cb, scheme)
    link = ecb.link
    R = link.redundancy if redundancy is None else redundancy
    if R < 1:
        raise EncodeError(f"redundancy must be >= 1, got {R}")
    per_led: list[list[np.ndarray]] = [[] for _ in range(link.leds)]
    droneid.header_counts(link, drone)  # a missing or bad drone ID fails before any work
    tl = Timeline(scheme, link.leds, [], fingerprint=cb.fingerprint, drone=drone)
    next_free = 0
    for ti, tr in enumerate(transmissions):
        if len(tr.per_led) != link.leds:
            raise EncodeError(f"transmission {ti} has {len(tr.per_led)} LED messages, the codebook has {link.leds} LEDs")
        start = next_free if tr.start_us is None else max(int(tr.start_us), next_free)
        last_end = start
        for led, names in enumerate(tr.per_led):
            s = start
            for c in range(R if names else 0):
                edges, end, slot = copy_edges(ecb, names, s, timing, drone)
                per_led[led].append(edges)
                tl.copies.append(CopyRecord(led, ti, c, s, end, slot, tuple(names), drone))
                last_end = max(last_end, end)
                s = end + link.G
        tl.transmissions.append(tr)
        tl.transmission_starts.append(start)
        next_free = last_end + link.G_T
    tl.edges = [_cat(p) for p in per_led]
    tl.end_us = next_free
    return tl


def write_edges_csv(path: str | Path, edges: Sequence[np.ndarray]) -> None:
    rows = []
    for led, e in enumerate(edges):
        for i, t in enumerate(e.tolist()):
            rows.append((t, led, 1 - i % 2))
    rows.sort()
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(("led", "t_us", "level"))
        for t, led, level in rows:
            w.writerow((led, t, level))


def read_edges_csv(path: str | Path, leds: int | None = None) -> list[np.ndarray]:
    """Read ``led,t_us,level`` rows back into per-LED edge arrays; checks they alternate from OFF."""
    per: dict[int, list[tuple[int, int]]] = {}
    with open(path, newline="") as fh:
        r = csv.reader(fh)
        header = next(r, None)
        if header is None or [h.strip() for h in header] != ["led", "t_us", "level"]:
            raise TimelineError(f"{path}:1: expected header led,t_us,level")
        for lineno, row in enumerate(r, start=2):
            try:
                led, t, level = (int(v) for v in row)
            except ValueError:
                raise TimelineError(f"{path}:{lineno}: expected three integers, got {row!r}") from None
            if level not in (0, 1) or led < 0:
                raise TimelineError(f"{path}:{lineno}: bad led or level in {row!r}")
            per.setdefault(led, []).append((t, level))
    n = max(per, default=-1) + 1 if leds is None else leds
    out = []
    for led in range(n):
        rows = per.get(led, [])
        for i, (t, level) in enumerate(rows):
            if level != 1 - i % 2:
                raise TimelineError(f"{path}: LED {led} edge {i} at {t} µs does not alternate (expected level {1 - i % 2})")
        times = np.array([t for t, _ in rows], dtype=np.int64)
        if np.any(np.diff(times) <= 0):
            raise TimelineError(f"{path}: LED {led} edge times are not strictly increasing")
        out.append(times)
    return out
