"""netsim_protocol.detmath: accuracy against math.*, special values, exact identities.

The bound enforced is 3 ulp of math.*'s value: the functions measured within 2 ulp of glibc
(docs/decisions/0801-determinism-rule.md), plus one for the reference libm's own error on
another machine. The constants are recomputed here from integer series, so a mistyped digit
in protocol/detmath.py (or its C twin, which the differential test compares bit for bit)
fails.
"""

import math
import random
from fractions import Fraction

import pytest
from hypothesis import given
from hypothesis import strategies as st
from netsim_protocol import detmath as dm

ULP_BOUND = 3


def ulps(got: float, want: float) -> float:
    """|got - want| in units of the last place of want."""
    if got == want:
        return 0.0
    return abs(got - want) / math.ulp(want)


# ---- the constants, from first principles ---------------------------------------------------

_BITS = 400
_ONE = 1 << _BITS


def _atan_frac(p: int, q: int) -> int:
    """atan(p/q) * 2**_BITS for 0 < p/q <= 1, by its alternating series."""
    total, term, k, sign = 0, _ONE * p // q, 1, 1
    while term:
        total += sign * (term // k)
        term = term * p * p // (q * q)
        k += 2
        sign = -sign
    return total


def _atanh_inv(n: int) -> int:
    """atanh(1/n) * 2**_BITS."""
    total, term, k = 0, _ONE // n, 1
    while term:
        total += term // k
        term //= n * n
        k += 2
    return total


def _f(v: int) -> float:
    return float(Fraction(v, _ONE))  # correctly rounded


def _round_bits(v: int, bits: int) -> int:
    e = abs(v).bit_length() - bits
    mag = ((abs(v) + (1 << (e - 1))) >> e) << e
    return mag if v > 0 else -mag


PI = 16 * _atan_frac(1, 5) - 4 * _atan_frac(1, 239)
LN2 = 2 * _atanh_inv(3)
LN10 = 3 * LN2 + 2 * _atanh_inv(9)  # ln 10 = 3 ln 2 + ln(10/8)


def test_reduction_constants_split_pi_over_2():
    pio2 = PI // 2
    c1 = _round_bits(pio2, 33)
    c2 = _round_bits(pio2 - c1, 33)
    assert (dm._PIO2_1, dm._PIO2_2, dm._PIO2_3) == (_f(c1), _f(c2), _f(pio2 - c1 - c2))
    assert dm._TWO_OVER_PI == float(Fraction(2 * _ONE, 1) / Fraction(PI, 1))
    assert dm._PI == _f(PI) == math.pi
    assert dm._PI_LO == float(Fraction(PI, _ONE) - Fraction(dm._PI))
    assert dm._PIO2 == _f(pio2) and dm._PIO2_LO == float(Fraction(pio2, _ONE) - Fraction(dm._PIO2))
    # 33 significant bits each: k * PIO2_1 and k * PIO2_2 are exact for |k| <= 2**20.
    for c in (dm._PIO2_1, dm._PIO2_2):
        m, _ = math.frexp(c)
        assert (m * 2**33).is_integer()


def test_log_exp_atan_constants():
    ln2_hi = _round_bits(LN2, 32)
    assert (dm._LN2_HI, dm._LN2_LO) == (_f(ln2_hi), _f(LN2 - ln2_hi))
    log10_2 = LN2 * _ONE // LN10
    hi = _round_bits(log10_2, 32)
    assert (dm._LOG10_2_HI, dm._LOG10_2_LO) == (_f(hi), _f(log10_2 - hi))
    assert dm._INV_LN2 == float(Fraction(_ONE, LN2) * 1)
    assert dm._INV_LN10 == float(Fraction(_ONE, LN10) * 1)
    assert dm._SQRT_HALF == math.sqrt(0.5)
    assert dm._ATAN_K == tuple([0.0] + [_f(_atan_frac(k, 8)) for k in range(1, 8)]
                               + [_f(PI // 4)])


def test_series_coefficients():
    def fr(n: int, d: int) -> float:
        return float(Fraction(n, d))

    assert [getattr(dm, f"_S{i}") for i in range(1, 9)] == [
        fr((-1) ** i, math.factorial(2 * i + 1)) for i in range(1, 9)]
    assert [getattr(dm, f"_C{i}") for i in range(1, 9)] == [
        fr((-1) ** i, math.factorial(2 * i)) for i in range(1, 9)]
    assert [getattr(dm, f"_A{i}") for i in range(1, 7)] == [
        fr((-1) ** i, 2 * i + 1) for i in range(1, 7)]
    assert [getattr(dm, f"_L{i}") for i in range(1, 11)] == [
        fr(1, 2 * i + 1) for i in range(1, 11)]
    assert [getattr(dm, f"_E{n}") for n in range(2, 15)] == [
        fr(1, math.factorial(n)) for n in range(2, 15)]


# ---- accuracy ---------------------------------------------------------------------------------

def _worst(f, g, args_list):
    worst = 0.0
    for args in args_list:
        worst = max(worst, ulps(f(*args), g(*args)))
    return worst


_RNG = random.Random(801)
_TRIG = [(_RNG.uniform(-1e4, 1e4),) for _ in range(20000)] + [
    (_RNG.uniform(-7.0, 7.0),) for _ in range(20000)]


@pytest.mark.parametrize("name", ["sin", "cos"])
def test_trig_within_bound_up_to_1e4(name):
    assert _worst(getattr(dm, name), getattr(math, name), _TRIG) <= ULP_BOUND


def test_sincos_is_sin_and_cos():
    for (x,) in _TRIG[:2000]:
        assert dm.sincos(x) == (dm.sin(x), dm.cos(x))


def test_trig_near_multiples_of_pi_over_2():
    # Where sin or cos is near zero the reduction's error is absolute (about 2**-100).
    worst_abs = 0.0
    for m in range(-6400, 6401):
        x = m * (math.pi / 2)
        for xx in (x, math.nextafter(x, math.inf), math.nextafter(x, -math.inf)):
            for f, g in ((dm.sin, math.sin), (dm.cos, math.cos)):
                got, want = f(xx), g(xx)
                assert ulps(got, want) <= ULP_BOUND or abs(got - want) <= 2.0**-100
                worst_abs = max(worst_abs, abs(got - want))
    assert worst_abs <= 2.0**-100


def test_trig_tiny_arguments_are_exact():
    for x in (5e-324, 1e-300, 1e-20, 2.0**-30, -1e-200):
        assert dm.sin(x) == x
        assert dm.cos(x) == 1.0


def test_atan2_within_bound():
    pts = [(_RNG.uniform(-10, 10), _RNG.uniform(-10, 10)) for _ in range(20000)]
    pts += [(_RNG.uniform(-1, 1) * 10 ** _RNG.uniform(-200, 200),
             _RNG.uniform(-1, 1) * 10 ** _RNG.uniform(-200, 200)) for _ in range(10000)]
    assert _worst(dm.atan2, math.atan2, pts) <= ULP_BOUND


def test_hypot_within_one_ulp():
    pts = [(_RNG.uniform(-1e3, 1e3), _RNG.uniform(-1e3, 1e3)) for _ in range(20000)]
    assert _worst(dm.hypot, math.hypot, pts) <= 1


@pytest.mark.parametrize("name", ["log", "log10"])
def test_log_within_bound(name):
    xs = [(10 ** _RNG.uniform(-300, 300),) for _ in range(10000)]
    xs += [(_RNG.uniform(0.25, 4.0),) for _ in range(10000)]
    xs += [(5e-324,), (2.2250738585072014e-308,), (1.7976931348623157e308,)]
    assert _worst(getattr(dm, name), getattr(math, name), xs) <= ULP_BOUND


def test_exp_within_bound():
    xs = [(_RNG.uniform(-708.0, 709.0),) for _ in range(10000)]
    xs += [(_RNG.uniform(-2.0, 2.0),) for _ in range(10000)]
    assert _worst(dm.exp, math.exp, xs) <= ULP_BOUND


def test_exp_subnormal_and_overflow_edges():
    # Subnormal results: one rounding, so within an ulp of the subnormal grid.
    for x in (-708.5, -720.0, -740.0, -745.0, -745.1):
        assert abs(dm.exp(x) - math.exp(x)) <= 5e-324
    assert dm.exp(709.78) == pytest.approx(math.exp(709.78), rel=4e-16)
    assert dm.exp(709.8) == math.inf and dm.exp(710.0) == math.inf and dm.exp(1e300) == math.inf
    assert dm.exp(-745.2) == 0.0 and dm.exp(-1e300) == 0.0


@given(st.floats(min_value=-1e4, max_value=1e4))
def test_trig_drawn_within_bound(x):
    assert ulps(dm.sin(x), math.sin(x)) <= ULP_BOUND or abs(dm.sin(x) - math.sin(x)) <= 2.0**-100
    assert ulps(dm.cos(x), math.cos(x)) <= ULP_BOUND or abs(dm.cos(x) - math.cos(x)) <= 2.0**-100


# ---- special values and exact identities ----------------------------------------------------

NAN = math.nan
INF = math.inf


def _same(a: float, b: float) -> bool:
    """Equal including the sign of zero, or both NaN."""
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return a == b and math.copysign(1.0, a) == math.copysign(1.0, b)


def test_exact_values():
    assert _same(dm.sin(0.0), 0.0) and _same(dm.sin(-0.0), -0.0)
    assert dm.cos(0.0) == 1.0 and dm.cos(-0.0) == 1.0
    assert dm.log(1.0) == 0.0 and dm.log10(1.0) == 0.0 and dm.exp(0.0) == 1.0
    assert dm.exp(-0.0) == 1.0
    assert dm.atan2(1.0, 1.0) == math.pi / 4 and dm.atan2(1.0, 0.0) == math.pi / 2
    assert dm.atan2(0.0, -1.0) == math.pi and dm.atan2(-1.0, -1.0) == -3 * math.pi / 4
    assert dm.hypot(3.0, 4.0) == 5.0


def test_trig_out_of_domain_is_nan():
    for x in (NAN, INF, -INF, 2.0**20 + 1.0, -1e300):
        s, c = dm.sincos(x)
        assert math.isnan(s) and math.isnan(c)
    assert not math.isnan(dm.sin(2.0**20)) and not math.isnan(dm.cos(-(2.0**20)))


def test_log_special_values_follow_c():
    assert dm.log(0.0) == -INF and dm.log(-0.0) == -INF
    assert dm.log10(0.0) == -INF
    for x in (-1.0, -5e-324, -INF, NAN):
        assert math.isnan(dm.log(x)) and math.isnan(dm.log10(x))
    assert dm.log(INF) == INF and dm.log10(INF) == INF


def test_exp_special_values():
    assert math.isnan(dm.exp(NAN)) and dm.exp(INF) == INF and _same(dm.exp(-INF), 0.0)


ZERO_SIGNS = [0.0, -0.0]
C99_ZERO_CASES = [(y, x) for y in ZERO_SIGNS for x in ZERO_SIGNS + [1.0, -1.0, 5e-324, -5e-324]] + [
    (y, x) for y in (1.0, -1.0, 5e-324) for x in ZERO_SIGNS]


@pytest.mark.parametrize(("y", "x"), C99_ZERO_CASES)
def test_atan2_zeros_and_axes_like_c99(y, x):
    assert _same(dm.atan2(y, x), math.atan2(y, x))


def test_atan2_non_finite_is_nan():
    for y, x in ((NAN, 1.0), (1.0, NAN), (INF, 1.0), (1.0, -INF), (INF, INF)):
        assert math.isnan(dm.atan2(y, x))


@given(st.floats(min_value=-dm.TRIG_MAX_ABS, max_value=dm.TRIG_MAX_ABS))
def test_sin_odd_cos_even_exactly(x):
    assert _same(dm.sin(-x), -dm.sin(x))
    assert dm.cos(-x) == dm.cos(x)


finite = st.floats(allow_nan=False, allow_infinity=False)


@given(finite, finite)
def test_atan2_symmetries_exactly(y, x):
    a = dm.atan2(y, x)
    assert _same(dm.atan2(-y, x), -a)
    assert -math.pi <= a <= math.pi
    # The quadrant follows the signs (a ratio below the subnormals gives +-0).
    assert math.copysign(1.0, a) == math.copysign(1.0, y)
    if x > 0 and y != 0:
        assert abs(a) <= math.pi / 2
    if x < 0 and y != 0:
        assert abs(a) >= math.pi / 2


small = st.floats(min_value=-1e150, max_value=1e150)


@given(small, small)
def test_hypot_is_the_plain_formula_and_symmetric(x, y):
    h = dm.hypot(x, y)
    assert h == math.sqrt(x * x + y * y)
    assert h == dm.hypot(y, x) == dm.hypot(-x, y) == dm.hypot(x, -y)


@given(st.floats(min_value=5e-324, max_value=1.7976931348623157e308))
def test_log_drawn_within_bound(x):
    assert ulps(dm.log(x), math.log(x)) <= ULP_BOUND
    assert ulps(dm.log10(x), math.log10(x)) <= ULP_BOUND


@given(st.floats(min_value=-708.0, max_value=709.0))
def test_exp_drawn_within_bound(x):
    assert ulps(dm.exp(x), math.exp(x)) <= ULP_BOUND


def test_outputs_pinned_on_every_interpreter():
    """The exact bits, pinned: the same on CPython 3.11.7, 3.12.1 and 3.13.0 (checked), and
    the contract the C and numpy twins mirror. A change of any operation or constant changes
    the digest. The inputs are built by basic arithmetic and ldexp only (no libm)."""
    import hashlib
    import struct

    rng = random.Random(8010)
    digest = hashlib.sha256()
    for _ in range(5000):
        x = rng.uniform(-1e4, 1e4)
        v = math.ldexp(rng.random() + 0.5, rng.randrange(-1070, 1020))
        e = rng.uniform(-745.0, 709.0)
        y, z = rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0)
        digest.update(struct.pack("<7d", *dm.sincos(x), dm.log(v), dm.log10(v), dm.exp(e),
                                  dm.atan2(y, z), dm.hypot(y, z)))
    assert digest.hexdigest() == (
        "a460542f7796b11fa40bbe0537ffb06dbe95293a77aae9e2ac198f8ddd8fcc84")
