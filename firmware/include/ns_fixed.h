/*
 * Q16.16 fixed-point arithmetic, the C twin of protocol/fixed.py, bit for bit.
 *
 * A value is an int32 raw = round(real * 65536). Every result saturates to the int32 range
 * (nothing wraps); multiply and divide round to nearest, ties away from zero, on exact int64
 * intermediates (the magnitudes are rounded and the sign applied last, so C's truncating
 * '/' and Python's floor '//' agree). Trigonometry is the degree-9 Taylor polynomial of
 * netsim_protocol.fixed evaluated in Q2.30 with the same int64 operations. No floats, no tables.
 *
 * The operations that cannot fail return the value directly (static inline, they sit in
 * the estimator's inner loops); the two that can (divide by zero, square root of a negative
 * value) return ns_err_t as every fallible public function of the core does.
 */
#ifndef NS_FIXED_H
#define NS_FIXED_H

#include "ns_common.h"

#define NS_FX_FRAC_BITS 16
#define NS_FX_ONE ((int32_t)0x10000)
#define NS_FX_HALF ((int32_t)0x8000)
/* Constants rounded once from their real values, as netsim_protocol.fixed holds them. */
#define NS_FX_PI ((int32_t)205887)
#define NS_FX_TWO_PI ((int32_t)411775)
#define NS_FX_HALF_PI ((int32_t)102944)

/* Saturate an int64 to the int32 range. */
static inline int32_t ns_fx_sat(int64_t v)
{
    if (v > (int64_t)INT32_MAX) {
        return INT32_MAX;
    }
    if (v < (int64_t)INT32_MIN) {
        return INT32_MIN;
    }
    return (int32_t)v;
}

/* Saturating add, subtract, negate (-INT32_MIN gives INT32_MAX) and absolute value. */
static inline int32_t ns_fx_add(int32_t a, int32_t b) { return ns_fx_sat((int64_t)a + b); }
static inline int32_t ns_fx_sub(int32_t a, int32_t b) { return ns_fx_sat((int64_t)a - b); }
static inline int32_t ns_fx_neg(int32_t a) { return ns_fx_sat(-(int64_t)a); }
static inline int32_t ns_fx_abs(int32_t a) { return ns_fx_sat(a < 0 ? -(int64_t)a : (int64_t)a); }

/* An integer as Q16.16, saturating (netsim_protocol.fixed.from_int). */
static inline int32_t ns_fx_from_int(int64_t v)
{
    if (v > ((int64_t)INT32_MAX >> NS_FX_FRAC_BITS)) {
        return INT32_MAX;
    }
    if (v < ((int64_t)INT32_MIN >> NS_FX_FRAC_BITS)) {
        return INT32_MIN;
    }
    return (int32_t)(v * NS_FX_ONE);
}

/* Nearest integer of a Q16.16 value, ties away from zero (netsim_protocol.fixed.to_int_round). */
static inline int32_t ns_fx_to_int_round(int32_t raw)
{
    int64_t mag = ((raw < 0 ? -(int64_t)raw : (int64_t)raw) + NS_FX_HALF) >> NS_FX_FRAC_BITS;
    return (int32_t)(raw >= 0 ? mag : -mag);
}

/* floor(raw / 65536): the integer part towards minus infinity (an arithmetic shift, spelt
 * as a division of the biased value so it does not rely on implementation-defined >>). */
static inline int32_t ns_fx_floor_int(int32_t raw)
{
    int64_t v = (int64_t)raw + ((int64_t)1 << 31);
    return (int32_t)((int64_t)((uint64_t)v >> NS_FX_FRAC_BITS) - ((int64_t)1 << 15));
}

/* Q16.16 multiply, rounded to nearest (ties away from zero), saturating. */
static inline int32_t ns_fx_mul(int32_t a, int32_t b)
{
    int64_t p = (int64_t)a * (int64_t)b;
    if (p >= 0) {
        return ns_fx_sat((int64_t)((uint64_t)(p + NS_FX_HALF) >> NS_FX_FRAC_BITS));
    }
    return ns_fx_sat(-(int64_t)((uint64_t)(NS_FX_HALF - p) >> NS_FX_FRAC_BITS));
}

/*
 * a / from_int(k) for an integer 1 <= k <= 32767, exactly ns_fx_div(a, k << 16): with
 * |a| = q k + r, ((|a| << 16) + (k << 15)) // (k << 16) = (2|a| + k) // (2k) = q + (2r >= k).
 * Only 32-bit operations (a constant k compiles to a multiply); the sign and the saturation
 * are ns_fx_div's. The caller guarantees the range of k.
 */
static inline int32_t ns_fx_div_int(int32_t a, uint32_t k)
{
    uint32_t aa = a < 0 ? (uint32_t)0 - (uint32_t)a : (uint32_t)a;
    uint32_t q = aa / k;
    uint32_t mag = q + ((aa - q * k) * 2u >= k ? 1u : 0u);
    if (a < 0) {
        return mag >= (uint32_t)1 << 31 ? INT32_MIN : -(int32_t)mag;
    }
    return mag > (uint32_t)INT32_MAX ? INT32_MAX : (int32_t)mag;
}

/*
 * Q16.16 divide a / b into *out, rounded to nearest (ties away from zero), saturating.
 * NS_ERR_ARG for b == 0 or a NULL out (then *out is untouched).
 */
NS_CHECK_RESULT ns_err_t ns_fx_div(int32_t a, int32_t b, int32_t *out);

/* Wrap a Q16.16 angle in radians into [-PI, PI] (a floor modulo, as Python's %; TWO_PI is
 * 2 PI + 1 after rounding, so both ends occur). */
int32_t ns_fx_wrap_angle(int32_t theta);

/* Sine and cosine of a Q16.16 angle in radians, as Q16.16 (cos(t) = sin(wrap(t) + PI/2)). */
int32_t ns_fx_sin(int32_t theta);
int32_t ns_fx_cos(int32_t theta);

/*
 * Square root of a Q16.16 value into *out, rounded down, saturating.
 * NS_ERR_ARG for a < 0 or a NULL out.
 */
NS_CHECK_RESULT ns_err_t ns_fx_isqrt(int32_t a, int32_t *out);

#endif /* NS_FIXED_H */
