import math

import pytest
from hypothesis import given
from hypothesis import strategies as st
from netsim_protocol import fixed as fx
from netsim_protocol.errors import LocalProtocolError

i32 = st.integers(min_value=fx.INT32_MIN, max_value=fx.INT32_MAX)


def c_round_mul(a: int, b: int) -> int:
    # Independent reference: exact rational product, round half away from zero, saturate.
    from fractions import Fraction

    exact = Fraction(a * b, 1 << 16)
    mag = math.floor(abs(exact) + Fraction(1, 2))
    return fx.sat(mag if exact >= 0 else -mag)


@given(i32, i32)
def test_mul_rounds_half_away_from_zero_and_saturates(a, b):
    assert fx.mul(a, b) == c_round_mul(a, b)


@given(i32, i32.filter(lambda v: v != 0))
def test_div_matches_exact_rational_rounding(a, b):
    from fractions import Fraction

    exact = Fraction(a << 16, b)
    mag = math.floor(abs(exact) + Fraction(1, 2))
    assert fx.div(a, b) == fx.sat(mag if exact >= 0 else -mag)


def test_pinned_rounding_examples():
    # 1.5 LSB results round away from zero in both signs (C truncation would give 1 and -1).
    assert fx.mul(3, fx.HALF) == 2
    assert fx.mul(-3, fx.HALF) == -2
    assert fx.div(-7, 2 * fx.ONE) == -4  # -3.5 LSB: away from zero (C truncation gives -3)
    assert fx.div(7, 2 * fx.ONE) == 4
    assert fx.div(-1, 3 * fx.ONE) == 0


def test_saturation_never_wraps():
    assert fx.add(fx.INT32_MAX, 1) == fx.INT32_MAX
    assert fx.sub(fx.INT32_MIN, 1) == fx.INT32_MIN
    assert fx.neg(fx.INT32_MIN) == fx.INT32_MAX
    assert fx.mul(fx.INT32_MAX, fx.INT32_MAX) == fx.INT32_MAX
    assert fx.mul(fx.INT32_MIN, fx.INT32_MAX) == fx.INT32_MIN
    assert fx.from_float(1e9) == fx.INT32_MAX
    assert fx.from_float(-1e9) == fx.INT32_MIN


def test_from_float_rounds_ties_away_from_zero():
    assert fx.from_float(0.5 / 65536) == 1
    assert fx.from_float(-0.5 / 65536) == -1
    assert fx.from_float(1.0) == fx.ONE
    assert fx.to_int_round(fx.from_float(-2.5)) == -3


def test_division_by_zero_is_a_local_error():
    with pytest.raises(LocalProtocolError, match="divisor"):
        fx.div(fx.ONE, 0)
    with pytest.raises(LocalProtocolError, match="negative"):
        fx.isqrt_q(-1)
    with pytest.raises(LocalProtocolError, match="NaN"):
        fx.from_float(float("nan"))


@given(st.floats(min_value=-20.0, max_value=20.0))
def test_sin_cos_accuracy(x):
    raw = fx.from_float(x)
    assert abs(fx.to_float(fx.sin(raw)) - math.sin(fx.to_float(raw))) < 4e-5
    assert abs(fx.to_float(fx.cos(raw)) - math.cos(fx.to_float(raw))) < 4e-5


@given(st.integers(min_value=-(10**9), max_value=10**9))
def test_wrap_angle_range(theta):
    w = fx.wrap_angle(theta)
    # TWO_PI = 2 * PI + 1 (both rounded): [-PI, PI] is one angle per residue, PI included.
    assert -fx.PI <= w <= fx.PI
    assert (w - theta) % fx.TWO_PI == 0


@given(st.integers(min_value=0, max_value=fx.INT32_MAX))
def test_isqrt_is_floor_sqrt(a):
    r = fx.isqrt_q(a)
    n = a << 16
    assert r * r <= n < (r + 1) * (r + 1)


def test_trig_exact_at_the_axes():
    assert fx.cos(0) == fx.ONE
    assert fx.sin(fx.HALF_PI) == fx.ONE
    assert fx.sin(0) == 0
    assert fx.sin(fx.neg(fx.HALF_PI)) == -fx.ONE


def test_sin_table_is_the_polynomial_at_every_wrapped_angle():
    # Exhaustive: all 411,775 Q16.16 angles in [-PI, PI] (sin_polynomial wraps any int here).
    table = fx.SIN_TABLE
    assert len(table) == fx.TWO_PI
    poly = fx.sin_polynomial
    bad = [k for k in range(fx.TWO_PI) if table[k] != poly(k - fx.PI)]
    assert bad == []


@given(i32)
def test_table_sin_and_cos_equal_the_polynomial_for_any_int32(theta):
    assert fx.sin(theta) == fx.sin_polynomial(theta)
    assert fx.cos(theta) == fx.cos_polynomial(theta)


@given(st.integers(min_value=-(10**12), max_value=10**12))
def test_table_trig_equals_the_polynomial_beyond_int32(theta):
    assert fx.sin(theta) == fx.sin_polynomial(theta)
    assert fx.cos(theta) == fx.cos_polynomial(theta)
