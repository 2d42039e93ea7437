"""Differential tests: the C Q16.16 arithmetic (ns_fixed.c) against netsim_protocol.fixed.

Every operation, driven by hypothesis over the whole int32 range (with the edges, the
rounding ties and the trig folds weighted in), must give identical ints; the failing
operations (divide by zero, square root of a negative) must fail on both sides.
"""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st
from netsim_protocol import fixed as fx
from netsim_protocol.errors import LocalProtocolError

from netsim.cstack import node as fw

pytestmark = pytest.mark.skipif(not fw.available(), reason="firmware binding not built")

if fw.available():
    from netsim._firmware import ffi, lib

EDGES = [fx.INT32_MIN, fx.INT32_MIN + 1, -fx.ONE, -fx.HALF, -fx.HALF - 1, -1, 0, 1, fx.HALF,
         fx.HALF + 1, fx.ONE, fx.INT32_MAX - 1, fx.INT32_MAX, fx.PI, -fx.PI, fx.HALF_PI,
         -fx.HALF_PI, fx.TWO_PI, -fx.TWO_PI, fx.HALF_PI + 1, -fx.HALF_PI - 1, fx.PI - 1]
i32 = st.one_of(st.integers(fx.INT32_MIN, fx.INT32_MAX), st.sampled_from(EDGES),
                st.integers(-4 * fx.TWO_PI, 4 * fx.TWO_PI), st.integers(-3 * fx.ONE, 3 * fx.ONE))


@given(i32, i32)
def test_add_sub_mul_identical(a, b):
    assert lib.ns_fx_add(a, b) == fx.add(a, b)
    assert lib.ns_fx_sub(a, b) == fx.sub(a, b)
    assert lib.ns_fx_mul(a, b) == fx.mul(a, b)


@given(i32, i32)
def test_div_identical(a, b):
    out = ffi.new("int32_t *")
    err = lib.ns_fx_div(a, b, out)
    if b == 0:
        assert err == lib.NS_ERR_ARG
        with pytest.raises(LocalProtocolError):
            fx.div(a, b)
    else:
        assert err == lib.NS_OK
        assert out[0] == fx.div(a, b)


@given(i32, st.one_of(st.integers(1, 32767), st.sampled_from([1, 2, 3, 10, 100, 32767])))
def test_div_by_int_identical(a, k):
    """ns_fx_div_int(a, k) is div(a, from_int(k)) (the estimator's and sensing's shortcut)."""
    assert lib.ns_fx_div_int(a, k) == fx.div(a, fx.from_int(k))


@given(i32)
def test_unary_identical(a):
    assert lib.ns_fx_neg(a) == fx.neg(a)
    assert lib.ns_fx_abs(a) == fx.sat(abs(a))
    assert lib.ns_fx_to_int_round(a) == fx.to_int_round(a)
    assert lib.ns_fx_floor_int(a) == a >> fx.FRAC_BITS
    assert lib.ns_fx_wrap_angle(a) == fx.wrap_angle(a)
    assert lib.ns_fx_sin(a) == fx.sin(a)
    assert lib.ns_fx_cos(a) == fx.cos(a)


@given(st.integers(-(1 << 40), 1 << 40))
def test_sat_and_from_int_identical(v):
    assert lib.ns_fx_sat(v) == fx.sat(v)
    assert lib.ns_fx_from_int(v) == fx.from_int(v)


@given(i32)
def test_isqrt_identical(a):
    out = ffi.new("int32_t *")
    err = lib.ns_fx_isqrt(a, out)
    if a < 0:
        assert err == lib.NS_ERR_ARG
        with pytest.raises(LocalProtocolError):
            fx.isqrt_q(a)
    else:
        assert err == lib.NS_OK and out[0] == fx.isqrt_q(a)


def test_trig_every_angle_of_one_turn():
    # Every 7th raw angle of [-2 pi, 2 pi]: all folds and both wraps, ~118k values.
    for a in range(-fx.TWO_PI, fx.TWO_PI + 1, 7):
        assert lib.ns_fx_sin(a) == fx.sin(a), a
        assert lib.ns_fx_cos(a) == fx.cos(a), a


def test_wrap_angle_fast_paths_and_the_general_one():
    # The edges of the three one-turn windows and values far outside them.
    for base in (-3 * fx.TWO_PI, -2 * fx.TWO_PI, -fx.TWO_PI, 0, fx.TWO_PI, 2 * fx.TWO_PI):
        for d in (-fx.PI - 1, -fx.PI, -fx.PI + 1, -1, 0, 1, fx.PI - 1, fx.PI, fx.PI + 1):
            a = base + d
            assert lib.ns_fx_wrap_angle(a) == fx.wrap_angle(a), a
    for a in (fx.INT32_MIN, fx.INT32_MAX, fx.INT32_MIN + 1, fx.INT32_MAX - 1):
        assert lib.ns_fx_wrap_angle(a) == fx.wrap_angle(a)


def test_null_outputs_are_errors():
    assert lib.ns_fx_div(1, 1, ffi.NULL) == lib.NS_ERR_ARG
    assert lib.ns_fx_isqrt(1, ffi.NULL) == lib.NS_ERR_ARG
