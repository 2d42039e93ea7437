"""Differential tests: firmware ns_detmath.c against netsim_protocol.detmath, bit for bit.

The IEEE bytes are compared (so -0.0 != 0.0 and every NaN is checked to be a NaN in both) on
hypothesis-drawn doubles over each function's whole domain and on the edge cases: zeros,
subnormals, the extremes, infinities, NaN, the trigonometric domain's limit, multiples of
pi/2 and one ulp either side, the atan table's breakpoints k/8 and exp's overflow and
underflow thresholds.
"""

from __future__ import annotations

import math
import struct

import pytest
from hypothesis import given
from hypothesis import strategies as st
from netsim_protocol import detmath as dm

from netsim.cstack import node as fw

pytestmark = pytest.mark.skipif(
    not fw.available(),
    reason="firmware binding netsim._firmware not built (pip install -e . or "
    "python firmware/binding/build_ffi.py)")

if fw.available():
    from netsim._firmware import ffi, lib


def bits(v: float) -> bytes:
    """The IEEE bytes, with every NaN as one pattern (its payload is not part of the rule)."""
    return b"nan" if math.isnan(v) else struct.pack("<d", v)


def c_sincos(x: float) -> tuple[float, float]:
    s, c = ffi.new("double *"), ffi.new("double *")
    lib.ns_det_sincos(x, s, c)
    return s[0], c[0]


def same1(name: str, x: float) -> None:
    got, want = getattr(lib, f"ns_det_{name}")(x), getattr(dm, name)(x)
    assert bits(got) == bits(want), (name, x.hex(), got, want)


def same_trig(x: float) -> None:
    same1("sin", x)
    same1("cos", x)
    assert tuple(map(bits, c_sincos(x))) == tuple(map(bits, dm.sincos(x))), x.hex()


def near(v: float) -> list[float]:
    return [v, math.nextafter(v, math.inf), math.nextafter(v, -math.inf)]


SPECIAL = [0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, -2.2250738585072014e-308,
           1e-300, 1.0, -1.0, 0.5, 2.0, 1.7976931348623157e308, -1.7976931348623157e308,
           math.inf, -math.inf, math.nan]
TRIG_EDGES = (SPECIAL + near(dm.TRIG_MAX_ABS) + near(-dm.TRIG_MAX_ABS)
              + [v for m in range(-40, 41) for v in near(m * math.pi / 4)]
              + [v for m in (1000, 6366, 12345, 600000) for v in near(m * math.pi / 2)])


@pytest.mark.parametrize("x", TRIG_EDGES)
def test_trig_edges(x):
    same_trig(x)


@pytest.mark.parametrize("x", SPECIAL + near(710.0) + near(-746.0) + near(709.782712893384)
                         + near(-745.1332191019411) + near(-708.3964185322641)
                         + [-1000.5, 1000.5, 693.0, -709.0, -744.0])
def test_exp_edges(x):
    same1("exp", x)


@pytest.mark.parametrize("x", SPECIAL + near(1.0) + near(math.sqrt(0.5)) + near(math.sqrt(2.0))
                         + [10.0, 1000.0, 1e-5, 3.0e-310])
def test_log_edges(x):
    same1("log", x)
    same1("log10", x)


ATAN2_VALUES = [0.0, -0.0, 5e-324, -5e-324, 1.0, -1.0, 1.7976931348623157e308, math.inf,
                -math.inf, math.nan] + [k / 8 for k in range(1, 9)] + near(1 / 16) + near(3 / 16)


@pytest.mark.parametrize("y", ATAN2_VALUES)
def test_atan2_edges(y):
    for x in ATAN2_VALUES:
        got, want = lib.ns_det_atan2(y, x), dm.atan2(y, x)
        assert bits(got) == bits(want), (y, x)
    for t in [k / 8 for k in range(9)] + [v for k in range(9) for v in near(k / 8 + 1 / 16)]:
        for sy in (1.0, -1.0):
            for sx in (1.0, -1.0):
                for yy, xx in ((sy * t, sx * 1.0), (sy * 1.0, sx * t)):
                    assert bits(lib.ns_det_atan2(yy, xx)) == bits(dm.atan2(yy, xx)), (yy, xx)


any_double = st.floats(allow_nan=True, allow_infinity=True)


@given(st.floats(-dm.TRIG_MAX_ABS, dm.TRIG_MAX_ABS))
def test_trig_drawn_in_domain(x):
    same_trig(x)


@given(st.floats(-1e4, 1e4))
def test_trig_drawn_simulator_range(x):
    same_trig(x)


@given(any_double)
def test_everything_drawn_anywhere(x):
    same_trig(x)
    for name in ("log", "log10", "exp"):
        same1(name, x)


@given(st.floats(-746.0, 710.0))
def test_exp_drawn(x):
    same1("exp", x)


@given(st.floats(0.0, 1.7976931348623157e308))
def test_log_drawn(x):
    same1("log", x)
    same1("log10", x)


@given(any_double, any_double)
def test_atan2_and_hypot_drawn(y, x):
    assert bits(lib.ns_det_atan2(y, x)) == bits(dm.atan2(y, x))
    assert bits(lib.ns_det_hypot(x, y)) == bits(dm.hypot(x, y))


@given(st.floats(-10.0, 10.0), st.floats(-10.0, 10.0))
def test_atan2_drawn_small(y, x):
    assert bits(lib.ns_det_atan2(y, x)) == bits(dm.atan2(y, x))


def test_random_full_mantissas():
    # Hypothesis favours short floats; these have random low bits (where a fused multiply-add
    # or a reordered sum would show).
    import random
    rng = random.Random(801)
    for _ in range(20000):
        x = rng.uniform(-1e4, 1e4)
        same_trig(x)
        same1("exp", rng.uniform(-740.0, 705.0))
        v = 10 ** rng.uniform(-300, 300)
        same1("log", v)
        same1("log10", v)
        y, x2 = rng.uniform(-5, 5), rng.uniform(-5, 5)
        assert bits(lib.ns_det_atan2(y, x2)) == bits(dm.atan2(y, x2))
        assert bits(lib.ns_det_hypot(y, x2)) == bits(dm.hypot(y, x2))
