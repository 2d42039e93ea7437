/*
 * The project's elementary functions in double precision: the C twin of
 * protocol/detmath.py (netsim_protocol.detmath), bit for bit on every IEEE 754 target.
 *
 * libm's sin, cos, atan2, log and exp differ between C libraries and, on x86, between CPUs
 * (glibc picks FMA or AVX2 kernels at run time), so a decision that reads them is not
 * reproducible. These use only the four basic operations and sqrt (correctly rounded by IEEE
 * 754, hence identical everywhere) and exact bit manipulation, in the order the Python
 * module's docstring specifies; the core is compiled with -ffp-contract=off so no multiply
 * and add are fused. tests/firmware/test_detmath_differential.py compares the IEEE bytes.
 * Rule and measurements: docs/decisions/0801-determinism-rule.md.
 *
 * Special values (as netsim_protocol.detmath): sin/cos are NaN for |x| > NS_DET_TRIG_MAX_ABS
 * and non-finite x; atan2 follows C99 for finite arguments and is NaN for any non-finite
 * one; log and log10 follow C (NaN below 0, -inf at +-0, inf at inf); exp is inf above 710
 * and 0 below -746. hypot is sqrt(x * x + y * y) without scaling (|x|, |y| < 1e150).
 */
#ifndef NS_DETMATH_H
#define NS_DETMATH_H

/* Largest |x| the trigonometric functions reduce: 2^20. */
#define NS_DET_TRIG_MAX_ABS 1048576.0

double ns_det_sin(double x);
double ns_det_cos(double x);
/* *s = sin x, *c = cos x from one reduction (both pointers required). */
void ns_det_sincos(double x, double *s, double *c);
double ns_det_atan2(double y, double x);
double ns_det_hypot(double x, double y);
double ns_det_log(double x);
double ns_det_log10(double x);
double ns_det_exp(double x);

#endif /* NS_DETMATH_H */
