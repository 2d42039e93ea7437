/* The physics step's wall test, compiled (netsim._world, decision 1008).
 *
 * Measurement-side simulator code, not robot code: it shares nothing with firmware/. The
 * disc-against-raster test of netsim/world/world.py's `_wall_overlap_np`, disc by disc, with
 * the same IEEE operations in the same order, so every answer is the numpy reference's. Built
 * with -ffp-contract=off (no fused multiply-add) and no libm.
 */
#ifndef NW_STEP_H
#define NW_STEP_H

#include <stddef.h>
#include <stdint.h>

/* For each of n discs of radius r centred at (x[i], y[i]), out[i] = 1 when it touches a
 * blocked cell (blocked[iy * nx + ix] != 0, or any cell outside the nx x ny raster) of side
 * res with the raster's lower-left corner at (origin_x, origin_y), else 0. The disc's cell is
 * (floor((x - origin_x) / res), likewise y); the cells tested are those within k_off of it in
 * both axes; a cell touches when its nearest point to the centre (the centre clipped to the
 * cell) is at squared distance < r * r. With clearance (Chebyshev cells to the nearest blocked
 * cell, clearance[iy * nx + ix]; 0 outside the raster) not NULL, a disc whose cell's clearance
 * exceeds k_clear touches nothing and is not tested. */
void nw_wall_overlap(const uint8_t *blocked, const int64_t *clearance, int64_t nx, int64_t ny,
                     double origin_x, double origin_y, double res, size_t n, const double *x,
                     const double *y, double r, int64_t k_clear, int64_t k_off, uint8_t *out);

/* The scan's body test. Pair p: the robot of row rows[p] sees another body of radius r at
 * (ex[p], ey[p]) from its centre; beam k of a row points along (dir_x, dir_y)[row * beams + k].
 * For every beam of the pair: proj = ex dx + ey dy, perp2 = ex ex + ey ey - proj proj, and
 * the entry t = proj - sqrt(max(r r - perp2, 0)) counts when perp2 <= r r, proj > 0 and
 * t >= 0. best[row * beams + k] (in: a copy of the wall ranges wall[]) becomes the least of
 * itself and its entries; then who[row * beams + k] = others[p] for the last pair p (in
 * order) whose entry equals that least value and is below the wall range. */
void nw_bodies(size_t n_pairs, const int64_t *rows, const int64_t *others, const double *ex,
               const double *ey, const double *dir_x, const double *dir_y, int64_t beams,
               double r, const double *wall, double *best, int64_t *who);

#endif
