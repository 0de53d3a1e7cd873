"""Closed forms of Sect. II-C: total time to send each of N distinct symbols once (µs).

Fixed N-pulse: T_Total,Fixed = N * (N t_p) = N^2 t_p.
Dynamic N-pulse (Eq. 1): T_Total,Dyn = N (E[p] t_p + B) with E[p] = (N + 1) / 2.
Optimized dynamic N-pulse (Eq. 1 with E[p] = q p_min + (1 - q) p_max): the top fraction f of the
symbols carries the share q of the occurrences and gets counts 1..fN (mean p_min = (fN + 1) / 2), the
rest gets fN + 1..N (mean p_max = (fN + 1 + N) / 2). Defaults f = 0.2, q = 0.8 (SPEC.md decision).
"""

from __future__ import annotations

import numpy as np


def total_fixed_us(N, t_p: int) -> np.ndarray:
    N = np.asarray(N, dtype=float)
    return N * N * t_p


def total_dynamic_us(N, t_p: int, B: int) -> np.ndarray:
    N = np.asarray(N, dtype=float)
    return N * ((N + 1) / 2 * t_p + B)


def expected_pulses_optimized(N, f: float = 0.2, q: float = 0.8) -> np.ndarray:
    N = np.asarray(N, dtype=float)
    top = np.floor(f * N)
    p_min = (top + 1) / 2
    p_max = (top + 1 + N) / 2
    return np.where(top >= 1, q * p_min + (1 - q) * p_max, (N + 1) / 2)


def total_optimized_us(N, t_p: int, B: int, f: float = 0.2, q: float = 0.8) -> np.ndarray:
    N = np.asarray(N, dtype=float)
    return N * (expected_pulses_optimized(N, f, q) * t_p + B)
