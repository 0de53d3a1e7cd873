"""Float5: the paper's example, the half-unit guarantee, range and NaN handling."""

from __future__ import annotations

import math
from fractions import Fraction

import pytest
from hypothesis import given, strategies as st

from npulse.protocol import float5
from npulse.protocol.errors import Float5DecodeError, Float5RangeError


def test_paper_example():
    assert float5.decode("42581") == 0.258
    assert str(float5.encode(0.258)) == "42581"
    assert str(float5.encode(0)) == "10000"


@pytest.mark.parametrize("x,code", [(2.58, "12580"), (-2.58, "22580"), (-0.0258, "32582"), (258.0, "12582"),
                                    (9.99e9, "19999"), (1e-9, "41009"), (-1.0, "21000")])
def test_sign_codes(x, code):
    assert str(float5.encode(x)) == code
    assert float5.decode(code) == pytest.approx(x)


representable = st.one_of(
    st.floats(min_value=1e-9, max_value=9.99e9),
    st.floats(min_value=-9.99e9, max_value=-1e-9),
    st.just(0.0),
)


@given(representable)
def test_round_trip_within_half_unit(x):
    enc = float5.encode(x)
    y = float5.decode(enc.digits)
    s, d1, d2, d3, e = enc.digits
    exp = e if s in (1, 2) else -e
    bound = Fraction(5, 1000) * Fraction(10) ** exp
    assert abs(Fraction(y) - Fraction(x)) <= bound + Fraction(abs(y)) * Fraction(1, 2**52)
    assert not enc.saturated
    if x != 0:
        assert 1 <= d1 <= 9


@pytest.mark.parametrize("x", [math.nan, math.inf, -math.inf])
def test_nan_and_inf_raise_even_saturating(x):
    with pytest.raises(Float5RangeError):
        float5.encode(x, saturate=True)


def test_out_of_range():
    with pytest.raises(Float5RangeError):
        float5.encode(1e10)
    with pytest.raises(Float5RangeError):
        float5.encode(9.996e9)
    with pytest.raises(Float5RangeError):
        float5.encode(1e-10)
    big = float5.encode(-1e12, saturate=True)
    assert big.saturated and float5.decode(big.digits) == -9.99e9
    tiny = float5.encode(1e-12, saturate=True)
    assert tiny.saturated and float5.decode(tiny.digits) == 0.0


@pytest.mark.parametrize("bad", ["02581", "52581", "92581", "4258", "425810", "4a581"])
def test_decode_rejects_bad_digits(bad):
    with pytest.raises(Float5DecodeError):
        float5.decode(bad)


def test_rounding_carries_into_exponent():
    assert str(float5.encode(9.996)) == "11001"  # 9.996 -> 1.00e1
