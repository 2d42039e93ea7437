/*
 * The project's elementary functions (ns_detmath.h): netsim_protocol.detmath in C, the same
 * operations in the same order (protocol/detmath.py's docstring is the specification; the
 * constants below are its digits). Each expression is written with the parentheses Python
 * evaluates, one IEEE operation at a time; nothing may be reassociated or contracted into a
 * fused multiply-add (the core is built with -ffp-contract=off; C99 allows contraction
 * otherwise). Only sqrt comes from the C library: IEEE 754 requires it correctly rounded.
 */
#include "ns_detmath.h"

#include <stdint.h>

/* The core is built without the C library's headers (the Xtensa toolchain has none). */
double sqrt(double x);

#define DET_NAN_BITS UINT64_C(0x7FF8000000000000)
#define DET_INF_BITS UINT64_C(0x7FF0000000000000)
#define DET_SIGN_BIT UINT64_C(0x8000000000000000)

static const double k_dbl_max = 1.7976931348623157e308;
static const double k_shift = 6755399441055744.0; /* 1.5 * 2^52 */

/* Cody-Waite split of pi/2 (33 + 33 + 53 bits); pi and pi/2 rounded, and their tails. */
static const double k_two_over_pi = 0.6366197723675814;
static const double k_pio2_1 = 1.5707963267341256;
static const double k_pio2_2 = 6.077100506303966e-11;
static const double k_pio2_3 = 2.0222662487959506e-21;
static const double k_pi = 3.141592653589793;
static const double k_pi_lo = 1.2246467991473532e-16;
static const double k_pio2 = 1.5707963267948966;
static const double k_pio2_lo = 6.123233995736766e-17;

/* sin: (-1)^i / (2i+1)!, cos: (-1)^i / (2i)!, i = 1..8. */
static const double S1 = -0.16666666666666666, S2 = 0.008333333333333333,
                    S3 = -0.0001984126984126984, S4 = 2.7557319223985893e-06,
                    S5 = -2.505210838544172e-08, S6 = 1.6059043836821613e-10,
                    S7 = -7.647163731819816e-13, S8 = 2.8114572543455206e-15;
static const double C1 = -0.5, C2 = 0.041666666666666664, C3 = -0.001388888888888889,
                    C4 = 2.48015873015873e-05, C5 = -2.755731922398589e-07,
                    C6 = 2.08767569878681e-09, C7 = -1.1470745597729725e-11,
                    C8 = 4.779477332387385e-14;

/* atan(k / 8), k = 0..8, rounded; atan: (-1)^i / (2i+1), i = 1..6. */
static const double k_atan_k[9] = {0.0,
                                   0.12435499454676144,
                                   0.24497866312686414,
                                   0.35877067027057225,
                                   0.4636476090008061,
                                   0.5585993153435624,
                                   0.6435011087932844,
                                   0.7188299996216245,
                                   0.7853981633974483};
static const double A1 = -0.3333333333333333, A2 = 0.2, A3 = -0.14285714285714285,
                    A4 = 0.1111111111111111, A5 = -0.09090909090909091, A6 = 0.07692307692307693;

/* log: 1 / (2i+1), i = 1..10; ln 2 and log10 2 split (high parts of at most 32 bits). */
static const double L1 = 0.3333333333333333, L2 = 0.2, L3 = 0.14285714285714285,
                    L4 = 0.1111111111111111, L5 = 0.09090909090909091, L6 = 0.07692307692307693,
                    L7 = 0.06666666666666667, L8 = 0.058823529411764705,
                    L9 = 0.05263157894736842, L10 = 0.047619047619047616;
static const double k_sqrt_half = 0.7071067811865476;
static const double k_ln2_hi = 0.6931471806019545;
static const double k_ln2_lo = -4.2009150726810846e-11;
static const double k_log10_2_hi = 0.3010299956658855;
static const double k_log10_2_lo = -1.9043128467164274e-12;
static const double k_inv_ln10 = 0.4342944819032518;

/* exp: 1 / n!, n = 2..14. */
static const double k_inv_ln2 = 1.4426950408889634;
static const double E2 = 0.5, E3 = 0.16666666666666666, E4 = 0.041666666666666664,
                    E5 = 0.008333333333333333, E6 = 0.001388888888888889,
                    E7 = 0.0001984126984126984, E8 = 2.48015873015873e-05,
                    E9 = 2.7557319223985893e-06, E10 = 2.755731922398589e-07,
                    E11 = 2.505210838544172e-08, E12 = 2.08767569878681e-09,
                    E13 = 1.6059043836821613e-10, E14 = 1.1470745597729725e-11;

typedef union {
    double d;
    uint64_t u;
} det_bits_t;

static double from_bits(uint64_t u)
{
    det_bits_t v;
    v.u = u;
    return v.d;
}

static uint64_t to_bits(double d)
{
    det_bits_t v;
    v.d = d;
    return v.u;
}

/* Python's abs(x): the sign bit cleared. */
static double det_fabs(double x)
{
    return from_bits(to_bits(x) & ~DET_SIGN_BIT);
}

/* Python's math.copysign(mag, sgn) for mag >= 0. */
static double det_copysign(double mag, double sgn)
{
    return from_bits((to_bits(mag) & ~DET_SIGN_BIT) | (to_bits(sgn) & DET_SIGN_BIT));
}

/* math.ldexp(1.0, n) for -1022 <= n <= 1023: exact. */
static double det_pow2(int n)
{
    return from_bits((uint64_t)(n + 1023) << 52);
}

/* math.frexp for finite x > 0: *e and the mantissa in [0.5, 1), exact. */
static double det_frexp(double x, int *e)
{
    uint64_t u = to_bits(x);
    int bias = 0;
    if ((u >> 52) == 0u) {
        /* Subnormal: scale by 2^54 (exact) to find the leading bit. */
        u = to_bits(x * 18014398509481984.0);
        bias = 54;
    }
    *e = (int)(u >> 52) - 1022 - bias;
    return from_bits((u & UINT64_C(0x000FFFFFFFFFFFFF)) | UINT64_C(0x3FE0000000000000));
}

void ns_det_sincos(double x, double *s_out, double *c_out)
{
    double k, r, z, s, c;
    unsigned q;
    if (!(det_fabs(x) <= NS_DET_TRIG_MAX_ABS)) {
        *s_out = from_bits(DET_NAN_BITS);
        *c_out = from_bits(DET_NAN_BITS);
        return;
    }
    if (x == 0.0) {
        *s_out = x; /* the series would turn -0.0 into +0.0 */
        *c_out = 1.0;
        return;
    }
    k = (x * k_two_over_pi + k_shift) - k_shift;
    r = ((x - k * k_pio2_1) - k * k_pio2_2) - k * k_pio2_3;
    z = r * r;
    s = r + r * (z * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * (S6 + z * (S7 + z * S8))))))));
    c = 1.0 + z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * (C6 + z * (C7 + z * C8)))))));
    /* Python's int(k) & 3: the low bits of the two's complement integer. */
    q = (unsigned)((uint64_t)(int64_t)k & 3u);
    switch (q) {
    case 0u:
        *s_out = s;
        *c_out = c;
        break;
    case 1u:
        *s_out = c;
        *c_out = -s;
        break;
    case 2u:
        *s_out = -s;
        *c_out = -c;
        break;
    default:
        *s_out = -c;
        *c_out = s;
        break;
    }
}

double ns_det_sin(double x)
{
    double s, c;
    ns_det_sincos(x, &s, &c);
    return s;
}

double ns_det_cos(double x)
{
    double s, c;
    ns_det_sincos(x, &s, &c);
    return c;
}

/* atan t for 0 <= t <= 1: atan(k/8) plus the series at the offset u (|u| <= 1/16). */
static double det_atan01(double t)
{
    int k = (int)(t * 8.0 + 0.5);
    double c = (double)k * 0.125;
    double u = (t - c) / (1.0 + t * c);
    double z = u * u;
    return k_atan_k[k] + (u + u * (z * (A1 + z * (A2 + z * (A3 + z * (A4 + z * (A5 + z * A6)))))));
}

double ns_det_atan2(double y, double x)
{
    double ax = det_fabs(x);
    double ay = det_fabs(y);
    double a;
    if (!(ax <= k_dbl_max && ay <= k_dbl_max)) {
        return from_bits(DET_NAN_BITS);
    }
    if (ay == 0.0) {
        if (x > 0.0 || (x == 0.0 && !(to_bits(x) & DET_SIGN_BIT))) {
            return y;
        }
        return det_copysign(k_pi, y);
    }
    if (ax == 0.0) {
        return det_copysign(k_pio2, y);
    }
    if (ay <= ax) {
        a = det_atan01(ay / ax);
    } else {
        a = k_pio2 - (det_atan01(ax / ay) - k_pio2_lo);
    }
    if (x < 0.0) {
        a = k_pi - (a - k_pi_lo);
    }
    if (y < 0.0) {
        a = -a;
    }
    return a;
}

double ns_det_hypot(double x, double y)
{
    return sqrt(x * x + y * y);
}

/* C's log of NaN, x <= 0 and inf into *out (1), or 0 for finite x > 0. */
static int det_log_special(double x, double *out)
{
    if (x > 0.0) {
        if (x == from_bits(DET_INF_BITS)) {
            *out = x;
            return 1;
        }
        return 0;
    }
    *out = x == 0.0 ? -from_bits(DET_INF_BITS) : from_bits(DET_NAN_BITS);
    return 1;
}

/* *e and log m with x = m 2^e, m in [sqrt(1/2), sqrt(2)), for finite x > 0. */
static double det_log_parts(double x, double *e_out)
{
    int e;
    double m = det_frexp(x, &e);
    double s, z, t;
    if (m < k_sqrt_half) {
        m = m + m;
        e -= 1;
    }
    s = (m - 1.0) / (m + 1.0);
    z = s * s;
    t = s + s;
    *e_out = (double)e;
    return t + t * (z * (L1 + z * (L2 + z * (L3 + z * (L4 + z * (L5 + z * (L6 + z * (L7 + z * (L8 + z * (L9 + z * L10))))))))));
}

double ns_det_log(double x)
{
    double out, e, lm;
    if (det_log_special(x, &out)) {
        return out;
    }
    lm = det_log_parts(x, &e);
    return e * k_ln2_hi + (lm + e * k_ln2_lo);
}

double ns_det_log10(double x)
{
    double out, e, lm;
    if (det_log_special(x, &out)) {
        return out;
    }
    lm = det_log_parts(x, &e);
    return e * k_log10_2_hi + (e * k_log10_2_lo + lm * k_inv_ln10);
}

double ns_det_exp(double x)
{
    double k, r, p;
    int n;
    if (x != x) {
        return x;
    }
    if (x > 710.0) {
        return from_bits(DET_INF_BITS);
    }
    if (x < -746.0) {
        return 0.0;
    }
    k = (x * k_inv_ln2 + k_shift) - k_shift;
    r = (x - k * k_ln2_hi) - k * k_ln2_lo;
    p = 1.0 + r * (1.0 + r * (E2 + r * (E3 + r * (E4 + r * (E5 + r * (E6 + r * (E7 + r * (E8 + r * (E9 + r * (E10 + r * (E11 + r * (E12 + r * (E13 + r * E14)))))))))))));
    n = (int)k;
    if (n > 1000) {
        return (p * det_pow2(1000)) * det_pow2(n - 1000);
    }
    if (n < -1000) {
        return (p * det_pow2(-1000)) * det_pow2(n + 1000);
    }
    return p * det_pow2(n);
}
