/*
 * What bench_tick.c and bench_tfc.c do alike around the core: stop on a refused call, round a
 * double to Q16.16, read a positional count. Host-only; a driver defines BENCH_PROG (its name,
 * for messages) before including it.
 */
#ifndef NS_BENCH_DRIVER_H
#define NS_BENCH_DRIVER_H

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "ns_spec.h"

/* Exit with "PROG: WHAT failed: ERR" unless the core returned NS_OK. */
static void check(ns_err_t err, const char *what)
{
    if (err != NS_OK) {
        fprintf(stderr, BENCH_PROG ": %s failed: %d\n", what, (int)err);
        exit(1);
    }
}

/* v in Q16.16, rounded to nearest (the drivers' world is in doubles, the core's in Q16.16). */
static int32_t q16(double v) { return (int32_t)lround(v * 65536.0); }

/* Positional argument i (1-based) as a count in 0..INT_MAX, or fallback when there are fewer
 * arguments; anything else stops the driver with a message naming the argument. */
static int arg_count(int argc, char **argv, int i, int fallback, const char *name)
{
    char *end;
    long v;
    if (argc <= i) {
        return fallback;
    }
    errno = 0;
    v = strtol(argv[i], &end, 10);
    if (end == argv[i] || *end != '\0' || errno != 0 || v < 0 || v > INT_MAX) {
        fprintf(stderr, BENCH_PROG ": %s = '%s'; allowed: an integer in 0..%d\n", name, argv[i],
                INT_MAX);
        exit(2);
    }
    return (int)v;
}

#endif /* NS_BENCH_DRIVER_H */
