/* The line-of-sight wall count of many segments at once, in C (decision 0989).
 *
 * `WallRaster.cells_crossed_rows` (netsim/engine/geometry.py) is the reference: this is the
 * same computation in the same floating-point operations, one row per segment, so each row's
 * count is the numpy one bit for bit (built with -ffp-contract=off: no fused multiply-add).
 * Simulator code, part of the engine's compiled module `netsim._medium`; nothing of a robot.
 */
#ifndef NC_WALLS_H
#define NC_WALLS_H

#include <stdint.h>

/* For every segment k, p0[2k..2k+1] -> pts[2k..2k+1] (metres), sampled at samples[k] >= 2
 * points: out[k] = the distinct wall cells its samples fall in (consecutive samples in one
 * cell count once). A segment first passes the bounding-box test of `box_pieces` pieces in
 * the summed-area table `sat` ((rows + 1) x (cols + 1), row-major); one that fails counts 0.
 * walls: rows x cols bytes, row-major, nonzero = wall. */
void nc_walls_crossed_rows(const double *p0, const double *pts, const int64_t *samples,
                           int64_t n_rows, const uint8_t *walls, const int64_t *sat,
                           int64_t rows, int64_t cols, double origin_x, double origin_y,
                           double res, int64_t box_pieces, int64_t *out);

#endif
