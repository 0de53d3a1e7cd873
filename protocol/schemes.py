"""Schemes (SPEC.md, Sect. 2): how symbols map to pulse counts and frame timing.

``fixed`` and ``dynamic`` use the codebook's counts; ``optimized`` re-assigns counts 1..N in order
of descending symbol weight (ties: ascending original count) and then times like ``dynamic``;
``ascii`` is the 7-bit on-off-keying baseline of the paper's ablation.
"""

from __future__ import annotations

from .codebook import Codebook
from .errors import EncodeError

SCHEMES = ("fixed", "dynamic", "optimized", "ascii")


def optimized_counts(cb: Codebook) -> dict[str, int]:
    """Pulse counts 1..N by descending weight, ties broken by the original count (stable)."""
    if all(s.weight is None for s in cb.symbols):
        raise EncodeError(
            f"codebook {cb.name!r} has no symbol weights; the optimized scheme needs them "
            "(npulse codebook optimize writes a codebook with weights)"
        )
    order = sorted(cb.symbols, key=lambda s: (-(s.weight or 0.0), s.pulses))
    return {s.name: i for i, s in enumerate(order, start=1)}


def effective(cb: Codebook, scheme: str) -> tuple[Codebook, str]:
    """(codebook with the counts actually sent, timing kind in {'fixed', 'dynamic', 'ascii'})."""
    if scheme not in SCHEMES:
        raise EncodeError(f"unknown scheme {scheme!r} (schemes: {', '.join(SCHEMES)})")
    if scheme == "ascii" and cb.link.auth is not None:
        raise EncodeError("the ASCII baseline carries no counter and tag symbols: a codebook with link.auth cannot use it")
    if scheme == "optimized":
        if cb.link.auth is not None:  # SPEC.md 1, Authentication
            raise EncodeError("the optimized scheme re-assigns pulse counts; the authenticated framing's counter "
                              "and tag symbols need the codebook's own counts (use dynamic or fixed)")
        return cb.with_counts(optimized_counts(cb)), "dynamic"
    return cb, scheme


def ascii_bits(ch: str) -> tuple[int, ...]:
    """The 9 bits of one ASCII frame: start 1, 7 data bits LSB first, stop 0."""
    code = ord(ch)
    if not 0 < code < 128:
        raise EncodeError(f"character {ch!r} is not 7-bit ASCII (NUL excluded)")
    return (1,) + tuple((code >> i) & 1 for i in range(7)) + (0,)


def symbols_to_text(cb: Codebook, names) -> str:
    """The characters the ASCII baseline sends for a symbol sequence."""
    return "".join(cb.symbol(n).chars for n in names)
