"""Vectorised twins of the project's elementary functions (``netsim_protocol.detmath``).

Each function takes float64 arrays (or scalars, broadcast) and returns, element by element,
exactly the bits the scalar function returns: the same IEEE operations in the same order as
the scalar module's docstring spells out (its constants are imported, not copied). numpy's
elementwise + - * / and sqrt are correctly rounded and each ufunc call rounds its result to
float64, so nothing is fused or reassociated; the exact steps (``frexp``, ``ldexp`` by a power
of two, truncation to an integer, sign tests) are exact in numpy as in Python. Where the
scalar function branches, every branch is computed on a harmless stand-in value for the
lanes it does not serve and the right one is selected, so no lane ever sees another's
operations. tests/netsim/engine/test_detmath_np.py checks bit equality.

Why not ``np.sin`` and friends: numpy picks its float64 transcendental kernels per CPU (SVML
on AVX-512), so their last bits differ between machines (docs/decisions/0801 and 0802).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from netsim_protocol import detmath as dm

# The scalar module's constants (the contract), bound once.
_SHIFT = dm._SHIFT
_TRIG_MAX_ABS = dm.TRIG_MAX_ABS
_S = (dm._S1, dm._S2, dm._S3, dm._S4, dm._S5, dm._S6, dm._S7, dm._S8)
_C = (dm._C1, dm._C2, dm._C3, dm._C4, dm._C5, dm._C6, dm._C7, dm._C8)
_A = (dm._A1, dm._A2, dm._A3, dm._A4, dm._A5, dm._A6)
_L = (dm._L1, dm._L2, dm._L3, dm._L4, dm._L5, dm._L6, dm._L7, dm._L8, dm._L9, dm._L10)
_E = (dm._E2, dm._E3, dm._E4, dm._E5, dm._E6, dm._E7, dm._E8, dm._E9, dm._E10, dm._E11,
      dm._E12, dm._E13, dm._E14)
_ATAN_K = np.array(dm._ATAN_K, dtype=np.float64)

Array = np.ndarray


def _f64(x: Any) -> Array:
    return np.asarray(x, dtype=np.float64)


def _horner(z: Array, coeffs: Sequence[float]) -> Array:
    """c1 + z * (c2 + z * (... + z * cn)), innermost first (the scalar module's order)."""
    acc = coeffs[-2] + z * coeffs[-1]
    for c in reversed(coeffs[:-2]):
        acc = c + z * acc
    return acc


def sincos(x: Any) -> tuple[Array, Array]:
    """Return (sin x, cos x) elementwise, bit for bit ``detmath.sincos``."""
    x = _f64(x)
    ok = np.abs(x) <= _TRIG_MAX_ABS  # False for NaN and infinities
    xs = np.where(ok, x, 0.0)
    k = (xs * dm._TWO_OVER_PI + _SHIFT) - _SHIFT
    r = ((xs - k * dm._PIO2_1) - k * dm._PIO2_2) - k * dm._PIO2_3
    z = r * r
    s = r + r * (z * _horner(z, _S))
    c = 1.0 + z * _horner(z, _C)
    q = k.astype(np.int64)
    odd = (q & 1).astype(bool)
    # Quadrants 0..3 give (s, c), (c, -s), (-s, -c), (-c, s); a product by -1.0 is an exact
    # negation (zeros included), so this is the scalar function's selection.
    sin = np.where(odd, c, s) * np.where(q & 2, -1.0, 1.0)
    cos = np.where(odd, s, c) * np.where((q + 1) & 2, -1.0, 1.0)
    zero = x == 0.0
    if zero.any():
        sin = np.where(zero, x, sin)  # keeps -0.0, as the scalar function does
        cos = np.where(zero, 1.0, cos)
    if not ok.all():
        sin, cos = np.where(ok, sin, np.nan), np.where(ok, cos, np.nan)
    return sin, cos


def sin(x: Any) -> Array:
    """Return sin x elementwise, bit for bit ``detmath.sin``."""
    return sincos(x)[0]


def cos(x: Any) -> Array:
    """Return cos x elementwise, bit for bit ``detmath.cos``."""
    return sincos(x)[1]


def _atan01(t: Array) -> Array:
    """Return atan t for 0 <= t <= 1 (every lane must be in range)."""
    k = (t * 8.0 + 0.5).astype(np.int64)
    c = k * 0.125
    u = (t - c) / (1.0 + t * c)
    z = u * u
    return _ATAN_K[k] + (u + u * (z * _horner(z, _A)))


def atan2(y: Any, x: Any) -> Array:
    """Return the angle of (x, y) elementwise, bit for bit ``detmath.atan2`` (C99 signs)."""
    y, x = np.broadcast_arrays(_f64(y), _f64(x))
    ax = np.abs(x)
    ay = np.abs(y)
    finite = np.isfinite(x) & np.isfinite(y)
    general = finite & (ay != 0.0) & (ax != 0.0)
    low = ay <= ax
    # Stand-ins keep the lanes a branch does not serve inside atan01's domain.
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t_low = np.where(general & low, ay / ax, 0.0)
        t_high = np.where(general & ~low, ax / ay, 0.0)
    a = np.where(low, _atan01(t_low), dm._PIO2 - (_atan01(t_high) - dm._PIO2_LO))
    a = np.where(x < 0.0, dm._PI - (a - dm._PI_LO), a)
    a = np.where(y < 0.0, -a, a)
    pos_x = (x > 0.0) | ((x == 0.0) & ~np.signbit(x))
    on_axis = np.where(pos_x, y, np.copysign(dm._PI, y))
    out = np.where(ay == 0.0, on_axis, np.where(ax == 0.0, np.copysign(dm._PIO2, y), a))
    return np.where(finite, out, np.nan)


def hypot(x: Any, y: Any) -> Array:
    """Return sqrt(x * x + y * y) elementwise, bit for bit ``detmath.hypot``."""
    x, y = _f64(x), _f64(y)
    with np.errstate(over="ignore"):  # inf, as Python's float arithmetic gives
        return np.sqrt(x * x + y * y)


def _log_parts(x: Array) -> tuple[Array, Array]:
    """(e, log m) for lanes with finite x > 0 (others get a stand-in of 1.0)."""
    good = (x > 0.0) & (x < np.inf)
    m, e = np.frexp(np.where(good, x, 1.0))
    small = m < dm._SQRT_HALF
    m = np.where(small, m + m, m)
    e = np.where(small, e - 1, e)
    s = (m - 1.0) / (m + 1.0)
    z = s * s
    t = s + s
    lm = t + t * (z * _horner(z, _L))
    return e.astype(np.float64), lm


def _log_special(x: Array) -> tuple[Array, Array]:
    """(is special, C's value) for NaN, x <= 0 and inf."""
    special = ~((x > 0.0) & (x < np.inf))
    value = np.where(x == np.inf, np.inf, np.where(x == 0.0, -np.inf, np.nan))
    return special, value


def log(x: Any) -> Array:
    """Return the natural logarithm elementwise, bit for bit ``detmath.log``."""
    x = _f64(x)
    special, value = _log_special(x)
    e, lm = _log_parts(x)
    return np.where(special, value, e * dm._LN2_HI + (lm + e * dm._LN2_LO))


def log10(x: Any) -> Array:
    """Return the decimal logarithm elementwise, bit for bit ``detmath.log10``."""
    x = _f64(x)
    special, value = _log_special(x)
    e, lm = _log_parts(x)
    return np.where(special, value,
                    e * dm._LOG10_2_HI + (e * dm._LOG10_2_LO + lm * dm._INV_LN10))


def exp(x: Any) -> Array:
    """Return e**x elementwise, bit for bit ``detmath.exp``."""
    x = _f64(x)
    nan = np.isnan(x)
    big = x > 710.0
    tiny = x < -746.0
    xs = np.where(nan | big | tiny, 0.0, x)
    k = (xs * dm._INV_LN2 + _SHIFT) - _SHIFT
    r = (xs - k * dm._LN2_HI) - k * dm._LN2_LO
    p = 1.0 + r * (1.0 + r * _horner(r, _E))
    n = k.astype(np.int64)
    hi = n > 1000
    lo = n < -1000
    # Powers of two are exact; the only rounding is the last product's, as in the scalar.
    pre = np.where(hi, p * dm._TWO_P1000, np.where(lo, p * dm._TWO_M1000, p))
    shift = np.where(hi, n - 1000, np.where(lo, n + 1000, n))
    with np.errstate(over="ignore"):  # inf near x = 710, as the scalar's product gives
        out = pre * np.ldexp(1.0, shift)
    return np.where(nan, x, np.where(big, np.inf, np.where(tiny, 0.0, out)))
