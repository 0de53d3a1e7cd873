"""Optimized dynamic N-pulse (Sect. II-C.2): pulse counts re-assigned by symbol frequency.

The symbol that occurs most often in the corpus gets 1 pulse, the next 2, and so on (ties keep
the original order); weights are the observed frequencies. Distinct counts keep the code
uniquely decodable. ``dump_codebook`` writes the result as YAML, one symbol per line.
"""

from __future__ import annotations

from collections import Counter
from typing import Iterable, Sequence

import json

from .codebook import Codebook, Symbol
from .schemes import optimized_counts
from .timeline import message_duration_us


def symbol_frequencies(cb: Codebook, messages: Iterable[Sequence[str]]) -> Counter:
    tally: Counter = Counter()
    for m in messages:
        tally.update(m)
    unknown = set(tally) - set(cb.by_name)
    if unknown:
        raise ValueError(f"corpus uses symbols the codebook lacks: {sorted(unknown)}")
    return tally


def optimize(cb: Codebook, messages: Sequence[Sequence[str]], name: str | None = None) -> Codebook:
    """A codebook whose counts follow the corpus frequencies (weights = relative frequency)."""
    tally = symbol_frequencies(cb, messages)
    total = sum(tally.values()) or 1
    weighted = Codebook(
        cb.name, cb.link,
        tuple(Symbol(s.name, s.kind, s.pulses, s.text, round(tally.get(s.name, 0) / total, 6)) for s in cb.symbols),
        cb.sensors, cb.axes, cb.modes, cb.description,
    )
    counts = optimized_counts(weighted)
    out = weighted.with_counts(counts, name=name or f"{cb.name}-optimized")
    ordered = tuple(sorted(out.symbols, key=lambda s: s.pulses))
    return Codebook(out.name, out.link, ordered, out.sensors, out.axes, out.modes,
                    f"{cb.description} (pulse counts optimized for a corpus)".strip())


def mean_message_us(cb: Codebook, messages: Sequence[Sequence[str]], scheme: str = "dynamic") -> float:
    """Expected duration T of one copy over the corpus messages (µs)."""
    if not messages:
        return 0.0
    return sum(message_duration_us(cb, m, scheme) for m in messages) / len(messages)


def dump_codebook(cb: Codebook, header: str = "") -> str:
    """YAML text of a codebook, in the layout of codebooks/paper-90.yaml."""
    def scalar(v) -> str:
        return json.dumps(v, ensure_ascii=False)  # a JSON string is a valid YAML double-quoted scalar

    L = cb.link
    lines = [f"# {h}" for h in header.splitlines()] + ["npulse_codebook: 1", f"name: {scalar(cb.name)}"]
    if cb.description:
        lines.append(f"description: {scalar(cb.description)}")
    lines.append(f"modes: {list(cb.modes)}")
    lines.append("link:")
    for k, v in cb.canonical()["link"].items():
        lines.append(f"  {k}: {v}")
    if cb.sensors:
        lines.append("sensors:")
        for s in cb.sensors:
            lines.append(f"  - {{code: {s.code}, name: {scalar(s.name)}, unit: {scalar(s.unit)}, "
                         f"channels: [{', '.join(scalar(c) for c in s.channels)}]}}")
    if cb.axes:
        lines.append("axes: {" + ", ".join(f"{c}: {n}" for c, n in cb.axes) + "}")
    lines.append("symbols:")
    for s in cb.symbols:
        parts = [f"name: {scalar(s.name)}", f"kind: {s.kind}", f"pulses: {s.pulses}"]
        if s.text is not None:
            parts.append(f"text: {scalar(s.text)}")
        if s.weight is not None:
            parts.append(f"weight: {s.weight}")
        lines.append("  - {" + ", ".join(parts) + "}")
    return "\n".join(lines) + "\n"
