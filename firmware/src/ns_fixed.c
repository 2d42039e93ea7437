/*
 * Q16.16 arithmetic: the out-of-line half of ns_fixed.h (divide, angle wrap, trigonometry,
 * square root). Every step mirrors protocol/fixed.py operation for operation; the
 * differential tests (tests/firmware/test_fixed_differential.py) compare them over the whole
 * int32 range.
 */
#include "ns_fixed.h"

/* Q2.30 Taylor coefficients of sin on [-pi/2, pi/2] (netsim_protocol.fixed._SIN_C*). */
#define TRIG_BITS 30
#define SIN_C3 ((int64_t)-178956971)
#define SIN_C5 ((int64_t)8947849)
#define SIN_C7 ((int64_t)-213044)
#define SIN_C9 ((int64_t)2959)
#define ONE30 ((int64_t)1 << TRIG_BITS)
#define HALF30 ((int64_t)1 << (TRIG_BITS - 1))

ns_err_t ns_fx_div(int32_t a, int32_t b, int32_t *out)
{
    uint64_t aa;
    uint64_t ab;
    uint64_t mag;
    if (b == 0 || out == NULL) {
        return NS_ERR_ARG;
    }
    aa = a < 0 ? (uint64_t)(-(int64_t)a) : (uint64_t)a;
    ab = b < 0 ? (uint64_t)(-(int64_t)b) : (uint64_t)b;
    mag = ((aa << NS_FX_FRAC_BITS) + (ab >> 1)) / ab;
    if ((a < 0) != (b < 0)) {
        *out = mag >= (uint64_t)1 << 31 ? INT32_MIN : (int32_t)(-(int64_t)mag);
    } else {
        *out = mag > (uint64_t)INT32_MAX ? INT32_MAX : (int32_t)mag;
    }
    return NS_OK;
}

int32_t ns_fx_wrap_angle(int32_t theta)
{
    int64_t r = (int64_t)theta + NS_FX_PI;
    /* Angles within a turn of the range (every call of the estimator and the sensing) need
     * no 64-bit modulo, a libgcc call on the ESP32; the result is the same floor modulo. */
    if (r >= 0 && r < NS_FX_TWO_PI) {
        return theta;
    }
    if (r >= NS_FX_TWO_PI && r < 2 * (int64_t)NS_FX_TWO_PI) {
        return (int32_t)(r - NS_FX_TWO_PI - NS_FX_PI);
    }
    if (r < 0 && r >= -(int64_t)NS_FX_TWO_PI) {
        return (int32_t)(r + NS_FX_TWO_PI - NS_FX_PI);
    }
    r %= NS_FX_TWO_PI;
    if (r < 0) {
        r += NS_FX_TWO_PI; /* C's % truncates; Python's floors */
    }
    return (int32_t)(r - NS_FX_PI);
}

/* Q2.30 multiply rounded half away from zero; the magnitude is shifted as unsigned so no
 * negative value is ever right-shifted. */
static int64_t mul30(int64_t a, int64_t b)
{
    int64_t p = a * b;
    if (p >= 0) {
        return (int64_t)((uint64_t)(p + HALF30) >> TRIG_BITS);
    }
    return -(int64_t)((uint64_t)(HALF30 - p) >> TRIG_BITS);
}

/* sin of x in [-HALF_PI, HALF_PI] (Q16.16), evaluated in Q2.30. */
static int32_t sin_reduced(int32_t x)
{
    int64_t x30 = (int64_t)x * ((int64_t)1 << (TRIG_BITS - NS_FX_FRAC_BITS));
    int64_t x2 = (int64_t)((uint64_t)(x30 * x30 + HALF30) >> TRIG_BITS);
    int64_t poly = SIN_C7 + mul30(x2, SIN_C9);
    int64_t y30;
    int64_t mag;
    const int shift = TRIG_BITS - NS_FX_FRAC_BITS;
    poly = SIN_C5 + mul30(x2, poly);
    poly = SIN_C3 + mul30(x2, poly);
    poly = ONE30 + mul30(x2, poly);
    y30 = mul30(x30, poly);
    mag = (int64_t)((uint64_t)((y30 < 0 ? -y30 : y30) + ((int64_t)1 << (shift - 1))) >> shift);
    return (int32_t)(y30 >= 0 ? mag : -mag);
}

int32_t ns_fx_sin(int32_t theta)
{
    int32_t x = ns_fx_wrap_angle(theta);
    /* Fold into [-pi/2, pi/2] with sin(pi - x) = sin(x). */
    if (x > NS_FX_HALF_PI) {
        x = NS_FX_PI - x;
    } else if (x < -NS_FX_HALF_PI) {
        x = -NS_FX_PI - x;
    }
    return sin_reduced(x);
}

int32_t ns_fx_cos(int32_t theta)
{
    return ns_fx_sin(ns_fx_add(ns_fx_wrap_angle(theta), NS_FX_HALF_PI));
}

ns_err_t ns_fx_isqrt(int32_t a, int32_t *out)
{
    uint64_t n;
    uint64_t x;
    unsigned bits = 0;
    if (a < 0 || out == NULL) {
        return NS_ERR_ARG;
    }
    n = (uint64_t)a << NS_FX_FRAC_BITS;
    if (n == 0u) {
        *out = 0;
        return NS_OK;
    }
    for (x = n; x != 0u; x >>= 1) {
        bits++; /* n.bit_length() */
    }
    /* Newton from a power of two above the root, as netsim_protocol.fixed.isqrt_q: it decreases
     * monotonically to floor(sqrt(n)) and stops the first time it would not. */
    x = (uint64_t)1 << ((bits + 1u) / 2u);
    for (;;) {
        uint64_t y = (x + n / x) >> 1;
        if (y >= x) {
            *out = x > (uint64_t)INT32_MAX ? INT32_MAX : (int32_t)x;
            return NS_OK;
        }
        x = y;
    }
}
