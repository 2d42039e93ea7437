/* The world's IR ray casts, compiled (netsim._world, decision 0995).
 *
 * Measurement-side simulator code, not robot code: it shares nothing with firmware/. The
 * loops of netsim/world/world.py's `grid_raycast` and `skip_raycast`, ray by ray, with the
 * same IEEE operations in the same order (comparisons, additions, the products of the skip
 * step), so every range has the bits of the numpy reference; the set-up of each ray stays in
 * numpy. Built with -ffp-contract=off (no fused multiply-add) and no libm.
 */
#ifndef NW_RAY_H
#define NW_RAY_H

#include <stddef.h>
#include <stdint.h>

/* Walk each ray cell boundary by cell boundary (Amanatides-Woo) for at most n_iter crossings:
 * ray r starts in cell (ix[r], iy[r]) with its next crossings t_max_x/y[r] and steps
 * t_delta_x/y[r] (cells along the ray), moving by step_x/y[r] (+1 or -1). It stops at the
 * first cell that is blocked (blocked[iy * nx + ix] != 0) or outside the nx x ny raster:
 * out_t[r] = that crossing and hit[r] = 1, unless the crossing is beyond limit[r]; then, or
 * when no crossing stopped it, out_t[r] = limit[r] and hit[r] = 0. ix, iy, t_max_x and
 * t_max_y are used as scratch. */
void nw_traverse(const uint8_t *blocked, int64_t nx, int64_t ny, size_t n_rays,
                 int64_t *ix, int64_t *iy, double *t_max_x, double *t_max_y,
                 const double *t_delta_x, const double *t_delta_y, const int64_t *step_x,
                 const int64_t *step_y, const double *limit, int64_t n_iter, double *out_t,
                 uint8_t *hit);

/* Jump each ray through provably free space: from the cell at (px + t dx, py + t dy) whose
 * Chebyshev clearance (cells, clearance[iy * nx + ix]; 0 outside the raster) is k >= 3, the
 * ray advances by k - 1.001 cells, while t < limit. t[r] starts at 0 and ends where the
 * jumps stopped (it may pass limit on the last jump). */
void nw_skip(const int64_t *clearance, int64_t nx, int64_t ny, size_t n_rays,
             const double *px, const double *py, const double *dx, const double *dy,
             double limit, double *t);

/* The pairs (a, b) of points closer than d, found by a sweep over the x order: order[] is the
 * points' stable argsort by x, and a candidate is a later point q of the order with
 * x[order[q]] < x[order[p]] + d (numpy's searchsorted of xs + d, side left); it is kept when
 * ex * ex + ey * ey < d2 with ex, ey the differences (earlier - later in the order) and d2 =
 * d * d. Up to cap pairs go to lo[] / hi[] (lo < hi, in the sweep's order); returns how many
 * there are in all (more than cap: call again with a larger cap). */
size_t nw_pairs(const double *x, const double *y, const int64_t *order, size_t n, double d,
                double d2, int64_t *lo, int64_t *hi, size_t cap);

#endif
