"""Float5: a number as five decimal digits ``S d1 d2 d3 e`` (SPEC.md, Float5).

value = sign_m * d1.d2d3 * 10**(sign_e * e), with the sign code S:
1 = (+m, +e), 2 = (-m, +e), 3 = (-m, -e), 4 = (+m, -e). ``42581`` is +2.58e-1 = 0.258.
Zero is ``10000``. Representable: 0 and 1.00e-9 <= |x| <= 9.99e9.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from .errors import Float5DecodeError, Float5RangeError

MAX_EXP = 9
MAX_ABS = 9.99e9
MIN_ABS = 1.00e-9
ZERO = (1, 0, 0, 0, 0)
_SIGN_CODE = {(1, 1): 1, (-1, 1): 2, (-1, -1): 3, (1, -1): 4}
_SIGNS = {v: k for k, v in _SIGN_CODE.items()}


@dataclass(frozen=True)
class Float5:
    digits: tuple[int, int, int, int, int]
    saturated: bool = False

    def __str__(self) -> str:
        return "".join(map(str, self.digits))


def encode(x: float, saturate: bool = False) -> Float5:
    """Round ``x`` to 3 significant digits: to nearest, ties to even, on the exact binary value
    (SPEC.md, Float5: the one rule the firmware's float5.cpp implements too).

    Raises Float5RangeError for NaN/inf and, unless ``saturate``, for values outside the range;
    with ``saturate`` they clamp to +/-9.99e9 or to zero and the result has ``saturated=True``.
    """
    x = float(x)
    if math.isnan(x) or math.isinf(x):
        raise Float5RangeError(f"cannot encode {x!r} as float5")
    if x == 0.0:
        return Float5(ZERO)
    # '%.2e' rounds the exact binary value to 3 significant digits, to nearest.
    mant_str, exp_str = f"{abs(x):.2e}".split("e")
    exp = int(exp_str)
    mant = int(mant_str.replace(".", ""))  # 100..999
    sign_m = -1 if x < 0 else 1
    if exp > MAX_EXP:
        if not saturate:
            raise Float5RangeError(f"{x!r} is beyond float5's range (|x| <= {MAX_ABS:g})")
        return Float5((_SIGN_CODE[(sign_m, 1)], 9, 9, 9, 9), saturated=True)
    if exp < -MAX_EXP:
        if not saturate:
            raise Float5RangeError(f"{x!r} is below float5's smallest magnitude {MIN_ABS:g}")
        return Float5(ZERO, saturated=True)
    sign_e = -1 if exp < 0 else 1
    return Float5((_SIGN_CODE[(sign_m, sign_e)], mant // 100, mant // 10 % 10, mant % 10, abs(exp)))


def decode(digits: Sequence[int] | str) -> float:
    """Value of five float5 digits. Raises Float5DecodeError on a bad sign code or shape."""
    if isinstance(digits, str):
        if len(digits) != 5 or not digits.isdigit():
            raise Float5DecodeError(f"float5 needs 5 digits, got {digits!r}")
        digits = [int(c) for c in digits]
    ds = list(digits)
    if len(ds) != 5 or any(not isinstance(d, int) or not 0 <= d <= 9 for d in ds):
        raise Float5DecodeError(f"float5 needs 5 digits 0..9, got {ds!r}")
    s, d1, d2, d3, e = ds
    if s not in _SIGNS:
        raise Float5DecodeError(f"float5 sign code must be 1..4, got {s} in {''.join(map(str, ds))}")
    sign_m, sign_e = _SIGNS[s]
    mant = d1 * 100 + d2 * 10 + d3
    # float('258e-3') is the correctly rounded value of 2.58e-1.
    value = float(f"{mant}e{sign_e * e - 2}")
    return -value if sign_m < 0 else value


def half_unit(x: float) -> float:
    """Half a unit of the last mantissa digit of encode(x): 0.005 * 10**e."""
    if x == 0:
        return 0.0
    exp = int(f"{abs(x):.2e}".split("e")[1])
    return 0.005 * 10.0**exp
