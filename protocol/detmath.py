"""The project's elementary functions: the same bits on every CPU, interpreter and in C.

libm and numpy pick their transcendental kernels per CPU (FMA or not, AVX2 or AVX-512), so
``math.sin`` may differ in the last bit between two machines; these functions use only IEEE
754 double addition, subtraction, multiplication, division and square root (each correctly
rounded, so identical everywhere) plus exact steps (sign tests, ``frexp``, scaling by a power
of two), in the fixed order written below. The C twin (firmware/src/ns_detmath.c,
``ns_det_*``) and any vectorised twin must run exactly these operations in this order; it is
the contract, so it is spelled out here. Decision docs/decisions/0801-determinism-rule.md.

Notation: every ``a op b`` is one IEEE double operation rounded to nearest-even; parentheses
are evaluated innermost first and nothing is reassociated or fused (C builds with
``-ffp-contract=off``). ``horner(z; c1..cn)`` means ``c1 + z * (c2 + z * (... + z * cn))``
evaluated from the innermost parenthesis out. The constants are the module's ``_UPPER_CASE`` names
(the C file repeats them digit for digit; tests/protocol/test_detmath.py recomputes them).
``SHIFT = 1.5 * 2**52``: ``(v + SHIFT) - SHIFT`` rounds ``v`` (``|v| < 2**51``) to the
nearest integer, ties to even.

``sin(x)``, ``cos(x)``, ``sincos(x)``: NaN unless ``|x| <= TRIG_MAX_ABS`` (2**20: NaN and
infinities included); ``(x, 1.0)`` for ``x == 0`` (keeps -0.0). Otherwise
``k = (x * TWO_OVER_PI + SHIFT) - SHIFT``;
``r = ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3`` (Cody-Waite: PIO2_1 and PIO2_2 have 33
significant bits, so both products are exact for ``|k| <= 2**20``);
``q = int(k) & 3`` (two's complement: -1 & 3 == 3); ``z = r * r``;
``s = r + r * (z * horner(z; S1..S8))``, ``c = 1.0 + z * horner(z; C1..C8)`` (Taylor
coefficients ``(-1)**i / (2i+1)!`` and ``(-1)**i / (2i)!`` rounded to double);
quadrant ``q``: 0 -> (s, c), 1 -> (c, -s), 2 -> (-s, -c), 3 -> (-c, s) as (sin, cos).

``atan2(y, x)``: NaN when either argument is NaN or infinite (C99 would give a value for
infinities; the simulator never passes one). With ``ax = |x|``, ``ay = |y|``:
``ay == 0``: ``y`` itself (+-0) when ``x > 0`` or ``x`` is +0, else ``PI`` with ``y``'s sign;
``ax == 0``: ``PIO2`` with ``y``'s sign; otherwise ``a = atan01(ay / ax)`` when
``ay <= ax``, else ``a = PIO2 - (atan01(ax / ay) - PIO2_LO)``; then ``a = PI - (a - PI_LO)``
when ``x < 0``; then ``-a`` when ``y < 0``. These are C99's signs, zeros and quadrants.
``atan01(t)`` for ``0 <= t <= 1``: ``k = int(t * 8.0 + 0.5)``, ``c = k * 0.125``,
``u = (t - c) / (1.0 + t * c)``, ``z = u * u``,
``ATAN_K[k] + (u + u * (z * horner(z; A1..A6)))`` (``ATAN_K[k]`` = atan(k/8) rounded,
``A_i = (-1)**i / (2i+1)``; ``|u| <= 1/16``).

``hypot(x, y)`` = ``sqrt(x * x + y * y)`` (no scaling: for ``|x|, |y| < 1e150``).

``log(x)``: C's special values: NaN for NaN and ``x < 0``, ``-inf`` for +-0, ``inf`` for inf.
Otherwise ``m, e = frexp(x)`` (exact, ``0.5 <= m < 1``); if ``m < SQRT_HALF``: ``m = m + m``,
``e = e - 1``; ``s = (m - 1.0) / (m + 1.0)``, ``z = s * s``, ``t = s + s``,
``lm = t + t * (z * horner(z; L1..L10))`` (``L_i = 1 / (2i+1)``: log m = 2 atanh s);
``log = e * LN2_HI + (lm + e * LN2_LO)`` (``e`` as a double; LN2_HI and LOG10_2_HI have at
most 32 significant bits, so the products with ``e`` are exact). ``log10(x)``: the same
special values and ``lm``, then ``e * LOG10_2_HI + (e * LOG10_2_LO + lm * INV_LN10)``.

``exp(x)``: NaN for NaN, ``inf`` for ``x > 710``, ``0.0`` for ``x < -746``. Otherwise
``k = (x * INV_LN2 + SHIFT) - SHIFT``, ``r = (x - k * LN2_HI) - k * LN2_LO``,
``p = 1.0 + r * (1.0 + r * horner(r; E2..E14))`` (``E_n = 1 / n!``), ``n = int(k)``; then
``(p * 2**1000) * 2**(n - 1000)`` when ``n > 1000``, ``(p * 2**-1000) * 2**(n + 1000)`` when
``n < -1000``, else ``p * 2**n`` (powers of two are exact; the only rounding is the last
product's, so subnormal results are rounded once).

Accuracy, measured against CPython's ``math`` (glibc) on this project's test ranges
(tests/protocol/test_detmath.py states the bounds it enforces): sin/cos within 2 ulp for
``|x| <= 1e4`` away from their zeros, and within 2**-100 absolute near them (the
reduction's residual); atan2, log and log10 within 2 ulp; hypot and exp within 1 ulp. These
are not correctly rounded: they are the same everywhere.
"""

from __future__ import annotations

import math

#: Largest |x| the trigonometric functions reduce (beyond it k * PIO2_1 is no longer exact).
TRIG_MAX_ABS = 1048576.0  # 2**20

_NAN = float("nan")
_INF = float("inf")
_DBL_MAX = 1.7976931348623157e308
_SHIFT = 6755399441055744.0  # 1.5 * 2**52

# Cody-Waite split of pi/2: 33 + 33 + 53 bits (pi/2 to about 2**-120).
_TWO_OVER_PI = 0.6366197723675814
_PIO2_1 = 1.5707963267341256
_PIO2_2 = 6.077100506303966e-11
_PIO2_3 = 2.0222662487959506e-21

# pi and pi/2 rounded, and what the rounding left out.
_PI = 3.141592653589793
_PI_LO = 1.2246467991473532e-16
_PIO2 = 1.5707963267948966
_PIO2_LO = 6.123233995736766e-17

# sin: (-1)**i / (2i+1)!, i = 1..8; cos: (-1)**i / (2i)!, i = 1..8.
_S1, _S2, _S3, _S4 = -0.16666666666666666, 0.008333333333333333, -0.0001984126984126984, \
    2.7557319223985893e-06
_S5, _S6, _S7, _S8 = -2.505210838544172e-08, 1.6059043836821613e-10, -7.647163731819816e-13, \
    2.8114572543455206e-15
_C1, _C2, _C3, _C4 = -0.5, 0.041666666666666664, -0.001388888888888889, 2.48015873015873e-05
_C5, _C6, _C7, _C8 = -2.755731922398589e-07, 2.08767569878681e-09, -1.1470745597729725e-11, \
    4.779477332387385e-14

# atan(k / 8), k = 0..8, rounded; atan: (-1)**i / (2i+1), i = 1..6.
_ATAN_K = (0.0, 0.12435499454676144, 0.24497866312686414, 0.35877067027057225,
           0.4636476090008061, 0.5585993153435624, 0.6435011087932844, 0.7188299996216245,
           0.7853981633974483)
_A1, _A2, _A3 = -0.3333333333333333, 0.2, -0.14285714285714285
_A4, _A5, _A6 = 0.1111111111111111, -0.09090909090909091, 0.07692307692307693

# log: 1 / (2i+1), i = 1..10; ln 2 and log10 2 split (at most 32 significant bits high).
_L1, _L2, _L3, _L4, _L5 = 0.3333333333333333, 0.2, 0.14285714285714285, 0.1111111111111111, \
    0.09090909090909091
_L6, _L7, _L8, _L9, _L10 = 0.07692307692307693, 0.06666666666666667, 0.058823529411764705, \
    0.05263157894736842, 0.047619047619047616
_SQRT_HALF = 0.7071067811865476
_LN2_HI = 0.6931471806019545
_LN2_LO = -4.2009150726810846e-11
_LOG10_2_HI = 0.3010299956658855
_LOG10_2_LO = -1.9043128467164274e-12
_INV_LN10 = 0.4342944819032518

# exp: 1 / n!, n = 2..14.
_INV_LN2 = 1.4426950408889634
_E2, _E3, _E4, _E5, _E6 = 0.5, 0.16666666666666666, 0.041666666666666664, \
    0.008333333333333333, 0.001388888888888889
_E7, _E8, _E9, _E10 = 0.0001984126984126984, 2.48015873015873e-05, 2.7557319223985893e-06, \
    2.755731922398589e-07
_E11, _E12, _E13, _E14 = 2.505210838544172e-08, 2.08767569878681e-09, \
    1.6059043836821613e-10, 1.1470745597729725e-11
_TWO_P1000 = math.ldexp(1.0, 1000)  # exact powers of two
_TWO_M1000 = math.ldexp(1.0, -1000)


def _reduce(x: float) -> tuple[float, float, int]:
    """Return (sin r, cos r, quadrant) for x = r + k pi/2, |x| <= TRIG_MAX_ABS."""
    k = (x * _TWO_OVER_PI + _SHIFT) - _SHIFT
    r = ((x - k * _PIO2_1) - k * _PIO2_2) - k * _PIO2_3
    z = r * r
    s = r + r * (z * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * (
        _S6 + z * (_S7 + z * _S8))))))))
    c = 1.0 + z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * (
        _C6 + z * (_C7 + z * _C8)))))))
    return s, c, int(k) & 3


def sincos(x: float) -> tuple[float, float]:
    """Return (sin x, cos x) from one reduction; NaN for |x| > TRIG_MAX_ABS or non-finite x."""
    if not abs(x) <= TRIG_MAX_ABS:
        return _NAN, _NAN
    if x == 0.0:
        return x, 1.0  # the series would turn -0.0 into +0.0
    s, c, q = _reduce(x)
    if q == 0:
        return s, c
    if q == 1:
        return c, -s
    if q == 2:
        return -s, -c
    return -c, s


def sin(x: float) -> float:
    """Return sin x; NaN for |x| > TRIG_MAX_ABS or non-finite x."""
    return sincos(x)[0]


def cos(x: float) -> float:
    """Return cos x; NaN for |x| > TRIG_MAX_ABS or non-finite x."""
    return sincos(x)[1]


def _atan01(t: float) -> float:
    """Return atan t for 0 <= t <= 1: atan(k/8) plus the series at the offset u."""
    k = int(t * 8.0 + 0.5)
    c = k * 0.125
    u = (t - c) / (1.0 + t * c)
    z = u * u
    return _ATAN_K[k] + (u + u * (z * (_A1 + z * (_A2 + z * (_A3 + z * (_A4 + z * (
        _A5 + z * _A6)))))))


def atan2(y: float, x: float) -> float:
    """Return the angle of (x, y) in [-pi, pi] with C99's signs; NaN for non-finite input."""
    ax = abs(x)
    ay = abs(y)
    if not (ax <= _DBL_MAX and ay <= _DBL_MAX):
        return _NAN
    if ay == 0.0:
        if x > 0.0 or (x == 0.0 and math.copysign(1.0, x) > 0.0):
            return y
        return math.copysign(_PI, y)
    if ax == 0.0:
        return math.copysign(_PIO2, y)
    if ay <= ax:
        a = _atan01(ay / ax)
    else:
        a = _PIO2 - (_atan01(ax / ay) - _PIO2_LO)
    if x < 0.0:
        a = _PI - (a - _PI_LO)
    if y < 0.0:
        a = -a
    return a


def hypot(x: float, y: float) -> float:
    """Return sqrt(x * x + y * y), in that order (no scaling: for |x|, |y| < 1e150)."""
    return math.sqrt(x * x + y * y)


def _log_parts(x: float) -> tuple[float, float]:
    """Return (e, log m) with x = m * 2**e, m in [sqrt(1/2), sqrt(2)), for finite x > 0."""
    m, e = math.frexp(x)
    if m < _SQRT_HALF:
        m = m + m
        e -= 1
    s = (m - 1.0) / (m + 1.0)
    z = s * s
    t = s + s
    lm = t + t * (z * (_L1 + z * (_L2 + z * (_L3 + z * (_L4 + z * (_L5 + z * (
        _L6 + z * (_L7 + z * (_L8 + z * (_L9 + z * _L10))))))))))
    return float(e), lm


def _log_special(x: float) -> float | None:
    """C's log of NaN, x <= 0 and inf, or None for finite x > 0."""
    if x > 0.0:
        return _INF if x == _INF else None
    if x == 0.0:
        return -_INF
    return _NAN  # x < 0 or NaN


def log(x: float) -> float:
    """Return the natural logarithm (C's values for x <= 0, NaN and inf)."""
    special = _log_special(x)
    if special is not None:
        return special
    e, lm = _log_parts(x)
    return e * _LN2_HI + (lm + e * _LN2_LO)


def log10(x: float) -> float:
    """Return the decimal logarithm (C's values for x <= 0, NaN and inf)."""
    special = _log_special(x)
    if special is not None:
        return special
    e, lm = _log_parts(x)
    return e * _LOG10_2_HI + (e * _LOG10_2_LO + lm * _INV_LN10)


def exp(x: float) -> float:
    """Return e**x (inf above 710, 0.0 below -746, NaN for NaN)."""
    if x != x:
        return x
    if x > 710.0:
        return _INF
    if x < -746.0:
        return 0.0
    k = (x * _INV_LN2 + _SHIFT) - _SHIFT
    r = (x - k * _LN2_HI) - k * _LN2_LO
    p = 1.0 + r * (1.0 + r * (_E2 + r * (_E3 + r * (_E4 + r * (_E5 + r * (_E6 + r * (
        _E7 + r * (_E8 + r * (_E9 + r * (_E10 + r * (_E11 + r * (_E12 + r * (
            _E13 + r * _E14)))))))))))))
    n = int(k)
    if n > 1000:
        return (p * _TWO_P1000) * math.ldexp(1.0, n - 1000)
    if n < -1000:
        return (p * _TWO_M1000) * math.ldexp(1.0, n + 1000)
    return p * math.ldexp(1.0, n)
