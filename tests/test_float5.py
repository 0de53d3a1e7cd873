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


def _rule(x: float) -> str:
    """SPEC's one rule on the exact binary value, in Fraction arithmetic: N = round(|x| / 10^(e-2)),
    to nearest, ties to even (Fraction.__round__), carry 1000 -> 100 with e + 1."""
    a = abs(Fraction(x))
    e = len(str(a.numerator // a.denominator)) - 1 if a >= 1 else -len(str(a.denominator // a.numerator))
    while a >= Fraction(10) ** (e + 1):
        e += 1
    while a < Fraction(10) ** e:
        e -= 1
    n = round(a / Fraction(10) ** (e - 2))
    if n == 1000:
        n, e = 100, e + 1
    s = (1 if e >= 0 else 4) if x > 0 else (2 if e >= 0 else 3)
    return f"{s}{n:03d}{abs(e)}"


ties = st.builds(lambda n, e, s: s * (n + 0.5) * 10.0 ** e, st.integers(100, 998), st.integers(-2, 6),
                 st.sampled_from([1, -1]))


@given(st.one_of(representable.filter(lambda x: x != 0 and 1e-8 < abs(x) < 9e9), ties))
def test_encode_is_the_spec_rule_on_the_exact_value(x):
    assert str(float5.encode(x)) == _rule(x)


def test_exact_ties_go_to_even():
    assert str(float5.encode(1.125)) == "11120" and str(float5.encode(1.375)) == "11380"
    assert str(float5.encode(9995.0)) == "11004" and str(float5.encode(-2.625)) == "22620"
