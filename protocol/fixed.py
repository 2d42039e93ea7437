"""Q16.16 fixed-point arithmetic with pinned rounding and saturation.

The on-robot estimator (netsim_protocol.ekf) runs in this arithmetic so that the C firmware can
reproduce it bit for bit. The rules, pinned here and mirrored by C:

- A value is a Python int holding an int32: ``raw = round(real * 65536)``; ``ONE = 0x10000``.
- Every result saturates to int32 ``[-2**31, 2**31 - 1]`` (``INT32_MIN``/``INT32_MAX``);
  nothing ever wraps.
- Multiply and divide round to nearest, ties away from zero. The intermediate is exact
  (int64 in C): ``mul(a, b) = sat(sign(a*b) * ((|a*b| + 2**15) >> 16))`` and
  ``div(a, b) = sat(sign * ((|a| << 16) + |b| // 2) // |b|)``. Working on magnitudes makes the
  result independent of Python's floor ``//`` versus C's truncating ``/``: both agree on
  non-negative operands, and the sign is applied last.
- Division by zero is a local error (the caller's bug), never silently saturated.
- Trigonometry: a degree-9 Taylor polynomial on [-pi/2, pi/2] after folding, evaluated in
  Q2.30 integers with the same rounding (no tables, no floats), so C gets identical bits by
  running the same sequence of int64 operations.
"""

from __future__ import annotations

from array import array
from collections.abc import Callable
from typing import Any

import numpy as np
from netsim_protocol.errors import LocalProtocolError

FRAC_BITS = 16
ONE = 1 << FRAC_BITS
HALF = 1 << (FRAC_BITS - 1)
INT32_MIN = -(1 << 31)
INT32_MAX = (1 << 31) - 1

# Constants rounded once from their real values (ties away from zero, as everything else).
PI = 205887  # round(pi * 65536)
TWO_PI = 411775  # round(2 * pi * 65536)
HALF_PI = 102944  # round(pi / 2 * 65536)

# Taylor coefficients of sin on [-pi/2, pi/2] up to x^9 (truncation error < 4e-6), held in
# Q2.30 so that the polynomial is evaluated with 14 more fraction bits than the result:
# sin(pi/2) then rounds to exactly ONE and the error is one output LSB (1.5e-5).
_TRIG_BITS = 30
_SIN_C3 = -178956971  # -1/6
_SIN_C5 = 8947849  # 1/120
_SIN_C7 = -213044  # -1/5040
_SIN_C9 = 2959  # 1/362880
_ONE30 = 1 << _TRIG_BITS


def sat(value: int) -> int:
    """Saturate an integer to the int32 range."""
    if value > INT32_MAX:
        return INT32_MAX
    if value < INT32_MIN:
        return INT32_MIN
    return value


def from_float(real: float) -> int:
    """Convert a real number to Q16.16, rounding ties away from zero and saturating.

    Used only at the boundary (configuration constants, test inputs); the estimator itself
    never touches a float.
    """
    if real != real:  # NaN has no fixed-point value
        raise LocalProtocolError("from_float: NaN has no Q16.16 value")
    scaled = abs(real) * ONE
    if scaled > INT32_MAX + 1:
        return INT32_MAX if real > 0 else INT32_MIN
    magnitude = int(scaled + 0.5)
    return sat(magnitude if real >= 0 else -magnitude)


def from_int(value: int) -> int:
    """Convert an integer to Q16.16, saturating."""
    return sat(value << FRAC_BITS)


def to_float(raw: int) -> float:
    """Convert Q16.16 to a float (for observers and tests only)."""
    return raw / ONE


def to_int_round(raw: int) -> int:
    """Round a Q16.16 value to the nearest integer, ties away from zero."""
    magnitude = (abs(raw) + HALF) >> FRAC_BITS
    return magnitude if raw >= 0 else -magnitude


def add(a: int, b: int) -> int:
    """Saturating addition."""
    v = a + b
    return v if INT32_MIN <= v <= INT32_MAX else (INT32_MAX if v > 0 else INT32_MIN)


def sub(a: int, b: int) -> int:
    """Saturating subtraction."""
    v = a - b
    return v if INT32_MIN <= v <= INT32_MAX else (INT32_MAX if v > 0 else INT32_MIN)


def neg(a: int) -> int:
    """Saturating negation (-INT32_MIN saturates to INT32_MAX)."""
    return sat(-a)


def mul(a: int, b: int) -> int:
    """Multiply two Q16.16 values, rounding to nearest (ties away from zero), saturating."""
    product = a * b
    if product >= 0:
        v = (product + HALF) >> FRAC_BITS
        return v if v <= INT32_MAX else INT32_MAX
    v = -((HALF - product) >> FRAC_BITS)
    return v if v >= INT32_MIN else INT32_MIN


def div(a: int, b: int) -> int:
    """Divide two Q16.16 values, rounding to nearest (ties away from zero), saturating.

    Raises:
        LocalProtocolError: if ``b`` is zero.
    """
    if b == 0:
        raise LocalProtocolError("div: divisor is zero (allowed: any nonzero Q16.16 value)")
    aa = a if a >= 0 else -a
    ab = b if b >= 0 else -b
    magnitude = ((aa << FRAC_BITS) + (ab >> 1)) // ab
    if (a < 0) != (b < 0):
        return -magnitude if magnitude <= -INT32_MIN else INT32_MIN
    return magnitude if magnitude <= INT32_MAX else INT32_MAX


def wrap_angle(theta: int) -> int:
    """Wrap a Q16.16 angle in radians into [-PI, PI] (both ends included).

    The rounded constants give TWO_PI = 2 * PI + 1, so [-PI, PI] holds exactly one angle
    per residue modulo TWO_PI: theta = PI maps to PI, not to -PI.
    """
    # Python's % is a floor modulo; C mirrors it with an explicit correction of negative rests.
    return (theta + PI) % TWO_PI - PI


def _mul30(a: int, b: int) -> int:
    """Q2.30 multiply with the same rounding as ``mul`` (operands stay below 2^31 here)."""
    product = a * b
    magnitude = (abs(product) + (1 << (_TRIG_BITS - 1))) >> _TRIG_BITS
    return magnitude if product >= 0 else -magnitude


def _sin_odd_poly30(x30: Any, x2: Any, m: Callable[[Any, Any], Any]) -> Any:
    """Return x * (1 + C3 x^2 + ... + C9 x^8) in Q2.30 by Horner; `m` is the Q2.30 multiply.

    Written once for both forms: `_sin_reduced` (Python ints, the definition) and
    `_sin_table` (numpy int64 over every angle); the operations and their order are the same.
    """
    poly = _SIN_C7 + m(x2, _SIN_C9)
    poly = _SIN_C5 + m(x2, poly)
    poly = _SIN_C3 + m(x2, poly)
    poly = _ONE30 + m(x2, poly)
    return m(x30, poly)


def _sin_reduced(x: int) -> int:
    x30 = x << (_TRIG_BITS - FRAC_BITS)
    r = 1 << (_TRIG_BITS - 1)
    tb = _TRIG_BITS

    def m(a: int, b: int) -> int:
        p = a * b
        return (p + r) >> tb if p >= 0 else -((r - p) >> tb)

    x2 = (x30 * x30 + r) >> tb  # a square is never negative
    y30 = _sin_odd_poly30(x30, x2, m)
    shift = _TRIG_BITS - FRAC_BITS
    magnitude = (abs(y30) + (1 << (shift - 1))) >> shift
    return magnitude if y30 >= 0 else -magnitude


def sin_polynomial(theta: int) -> int:
    """Sine of a Q16.16 angle by the polynomial itself: the definition ``sin`` tabulates."""
    x = wrap_angle(theta)
    # Fold into [-pi/2, pi/2] with sin(pi - x) = sin(x).
    if x > HALF_PI:
        x = PI - x
    elif x < -HALF_PI:
        x = -PI - x
    return _sin_reduced(x)


def _sin_table() -> array:
    """``sin_polynomial`` at every wrapped angle: entry k is sin(k - PI), k in 0..TWO_PI-1.

    The same operations as ``_sin_reduced``, run on numpy int64 over all 411,775 angles at
    once (the products stay below 2**62, so int64 is exact, and numpy's ``>>`` floors like
    Python's). tests/protocol/test_fixed.py checks every entry against ``sin_polynomial``.
    """
    x = np.arange(TWO_PI, dtype=np.int64) - PI
    x = np.where(x > HALF_PI, PI - x, np.where(x < -HALF_PI, -PI - x, x))
    tb = _TRIG_BITS
    r = np.int64(1 << (tb - 1))

    def m(a: np.ndarray, b: np.ndarray | int) -> np.ndarray:
        p = a * b
        return np.where(p >= 0, (p + r) >> tb, -((r - p) >> tb))

    x30 = x << (tb - FRAC_BITS)
    x2 = (x30 * x30 + r) >> tb
    y30 = _sin_odd_poly30(x30, x2, m)
    shift = tb - FRAC_BITS
    half = np.int64(1 << (shift - 1))
    magnitude = (np.abs(y30) + half) >> shift
    return array("i", np.where(y30 >= 0, magnitude, -magnitude).astype(np.int32).tobytes())


# Every sine the estimator and the sensing can ask for, computed once (1.6 MB): a lookup is
# ~40x cheaper than the polynomial in Python, and the values are the polynomial's bits.
SIN_TABLE = _sin_table()


def sin(theta: int) -> int:
    """Sine of a Q16.16 angle in radians, as Q16.16 (error within about 2 LSB).

    Exactly ``sin_polynomial(theta)``, read from ``SIN_TABLE``: the wrap into [-PI, PI] is
    the table index, ``(theta + PI) % TWO_PI``.
    """
    return SIN_TABLE[(theta + PI) % TWO_PI]


def cos(theta: int) -> int:
    """Cosine of a Q16.16 angle in radians, as Q16.16: ``sin(theta + pi/2)``.

    ``sin(add(wrap_angle(theta), HALF_PI))``: the add never saturates (the wrapped angle is
    within +-PI) and sin wraps again, so the index is ``(theta + PI + HALF_PI) % TWO_PI``.
    """
    return SIN_TABLE[(theta + _COS_OFFSET) % TWO_PI]


def cos_polynomial(theta: int) -> int:
    """Cosine by the polynomial itself (the definition ``cos`` tabulates)."""
    return sin_polynomial(add(wrap_angle(theta), HALF_PI))


_COS_OFFSET = PI + HALF_PI


def isqrt_q(a: int) -> int:
    """Square root of a non-negative Q16.16 value, rounded down to Q16.16.

    Raises:
        LocalProtocolError: if ``a`` is negative.
    """
    if a < 0:
        raise LocalProtocolError(f"isqrt_q: argument {a} is negative (allowed: >= 0)")
    # sqrt(a / 2^16) * 2^16 = sqrt(a * 2^16): an exact integer square root, floored.
    n = a << FRAC_BITS
    if n == 0:
        return 0
    x = 1 << ((n.bit_length() + 1) // 2)
    while True:
        y = (x + n // x) >> 1
        if y >= x:
            return sat(x)
        x = y
