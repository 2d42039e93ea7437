/* The physics step's wall test (see nw_step.h). Every expression mirrors one numpy operation
 * of netsim/world/world.py's `_wall_overlap_np`, in its order, so the doubles are the same. */
#include "nw_step.h"

#include <math.h> /* sqrt only: correctly rounded, the same bits everywhere (0801) */

/* floor(x) as int64, for |x| < 2^62 (cell indices): numpy's np.floor(x).astype(np.int64). */
static int64_t floor_i64(double x)
{
    int64_t i = (int64_t)x; /* truncation toward zero */
    if ((double)i > x) {
        i -= 1;
    }
    return i;
}

/* np.clip(v, lo, hi) for finite doubles with lo <= hi: the maximum with lo, then the minimum
 * with hi (on a tie numpy keeps the bound; a signed zero only ever enters a square). */
static double clip(double v, double lo, double hi)
{
    double m = v > lo ? v : lo;
    return m < hi ? m : hi;
}

/* One beam's entry into a body (numpy's proj, perp2, t and its mask, in their order), or
 * -1.0 when it does not count (a counted entry is >= 0). */
static double entry(double ex, double ey, double dx, double dy, double r2)
{
    const double proj = ex * dx + ey * dy;
    const double perp2 = ex * ex + ey * ey - proj * proj;
    double q = r2 - perp2;
    double t;
    q = q >= 0.0 ? q : 0.0; /* np.maximum(q, 0.0) */
    t = proj - sqrt(q);
    return (perp2 <= r2 && proj > 0.0 && t >= 0.0) ? t : -1.0;
}

void nw_bodies(size_t n_pairs, const int64_t *rows, const int64_t *others, const double *ex,
               const double *ey, const double *dir_x, const double *dir_y, int64_t beams,
               double r, const double *wall, double *best, int64_t *who)
{
    const double r2 = r * r;
    size_t p;
    int64_t k;
    for (p = 0; p < n_pairs; p++) {
        const int64_t base = rows[p] * beams;
        for (k = 0; k < beams; k++) {
            const double t = entry(ex[p], ey[p], dir_x[base + k], dir_y[base + k], r2);
            if (t >= 0.0 && t < best[base + k]) {
                best[base + k] = t; /* np.minimum.at keeps the old value on a tie */
            }
        }
    }
    for (p = 0; p < n_pairs; p++) {
        const int64_t base = rows[p] * beams;
        for (k = 0; k < beams; k++) {
            const double t = entry(ex[p], ey[p], dir_x[base + k], dir_y[base + k], r2);
            /* a body wins only below its beam's wall */
            if (t >= 0.0 && t == best[base + k] && t < wall[base + k]) {
                who[base + k] = others[p];
            }
        }
    }
}

void nw_wall_overlap(const uint8_t *blocked, const int64_t *clearance, int64_t nx, int64_t ny,
                     double origin_x, double origin_y, double res, size_t n, const double *x,
                     const double *y, double r, int64_t k_clear, int64_t k_off, uint8_t *out)
{
    const double r2 = r * r;
    size_t i;
    for (i = 0; i < n; i++) {
        const double px = x[i];
        const double py = y[i];
        const int64_t ix = floor_i64((px - origin_x) / res);
        const int64_t iy = floor_i64((py - origin_y) / res);
        const int inside = ix >= 0 && ix < nx && iy >= 0 && iy < ny;
        int64_t oy;
        out[i] = 0u;
        if (clearance != NULL) {
            const int64_t k = inside ? clearance[iy * nx + ix] : 0;
            if (k > k_clear) {
                continue; /* nothing blocked within reach of the disc */
            }
        }
        for (oy = -k_off; oy <= k_off && out[i] == 0u; oy++) {
            const int64_t cy = iy + oy;
            int64_t ox;
            for (ox = -k_off; ox <= k_off; ox++) {
                const int64_t cx = ix + ox;
                const int occ = !(cx >= 0 && cx < nx && cy >= 0 && cy < ny)
                                || blocked[cy * nx + cx] != 0u;
                double lo_x, lo_y, ex, ey;
                if (!occ) {
                    continue; /* touches & occ: a free cell never counts */
                }
                lo_x = origin_x + (double)cx * res;
                lo_y = origin_y + (double)cy * res;
                ex = clip(px, lo_x, lo_x + res) - px;
                ey = clip(py, lo_y, lo_y + res) - py;
                if (ex * ex + ey * ey < r2) {
                    out[i] = 1u;
                    break;
                }
            }
        }
    }
}
