/* The physics step's wall test (see nw_step.h). Every expression mirrors one numpy operation
 * of netsim/world/world.py's `_wall_overlap_np`, in its order, so the doubles are the same. */
#include "nw_step.h"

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
