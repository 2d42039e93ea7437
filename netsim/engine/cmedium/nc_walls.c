/* See nc_walls.h. Every expression follows geometry.py's numpy one operation by operation;
 * the comments name the numpy line each mirrors. */
#include "nc_walls.h"

#include <math.h>

static double clip(double v, double lo, double hi)
{
    /* np.clip(v, lo, hi) on finite values */
    return v < lo ? lo : (v > hi ? hi : v);
}

/* One segment's box test: True when a wall cell may lie near it (geometry.py's `maybe`). */
static int maybe_wall(double x0, double y0, double x1, double y1, const int64_t *sat,
                      int64_t rows, int64_t cols, double ox, double oy, double res,
                      int64_t pieces)
{
    const int64_t w = cols + 1;
    double dx = x1 - x0, dy = y1 - y0;
    double pbx = 0.0, pby = 0.0;
    for (int64_t k = 0; k <= pieces; k++) {
        /* frac = np.arange(P + 1) / P; b = floor((p0 + frac * (pts - p0) - o) / res) */
        double frac = (double)k / (double)pieces;
        double bx = floor((x0 + frac * dx - ox) / res);
        double by = floor((y0 + frac * dy - oy) / res);
        if (k > 0) {
            int64_t xa = (int64_t)clip((pbx < bx ? pbx : bx) - 1.0, 0.0, (double)cols);
            int64_t xb = (int64_t)clip((pbx > bx ? pbx : bx) + 2.0, 0.0, (double)cols);
            int64_t ya = (int64_t)clip((pby < by ? pby : by) - 1.0, 0.0, (double)rows);
            int64_t yb = (int64_t)clip((pby > by ? pby : by) + 2.0, 0.0, (double)rows);
            int64_t boxed = sat[yb * w + xb] - sat[ya * w + xb] - sat[yb * w + xa]
                            + sat[ya * w + xa];
            if (boxed > 0) {
                return 1;
            }
        }
        pbx = bx;
        pby = by;
    }
    return 0;
}

void nc_walls_crossed_rows(const double *p0, const double *pts, const int64_t *samples,
                           int64_t n_rows, const uint8_t *walls, const int64_t *sat,
                           int64_t rows, int64_t cols, double origin_x, double origin_y,
                           double res, int64_t box_pieces, int64_t *out)
{
    for (int64_t r = 0; r < n_rows; r++) {
        double x0 = p0[2 * r], y0 = p0[2 * r + 1];
        double x1 = pts[2 * r], y1 = pts[2 * r + 1];
        out[r] = 0;
        if (!maybe_wall(x0, y0, x1, y1, sat, rows, cols, origin_x, origin_y, res,
                        box_pieces)) {
            continue;
        }
        int64_t m = samples[r];
        /* t = np.linspace(0.0, 1.0, m): i * (1.0 / (m - 1)), the last exactly 1.0 */
        double step = 1.0 / (double)(m - 1);
        double dx = x1 - x0, dy = y1 - y0;
        int64_t count = 0, prev_cell = 0;
        for (int64_t i = 0; i < m; i++) {
            double t = i == m - 1 ? 1.0 : (double)i * step + 0.0;
            /* xs = x0 + t * (pts - x0); ix = floor((xs - ox) / res).astype(int64) */
            int64_t ix = (int64_t)floor((x0 + t * dx - origin_x) / res);
            int64_t iy = (int64_t)floor((y0 + t * dy - origin_y) / res);
            int64_t cell = iy * cols + ix;
            /* _walls_sampled: a wall sample counts when its cell differs from the last */
            int inside = ix >= 0 && ix < cols && iy >= 0 && iy < rows;
            if (inside && walls[iy * cols + ix] && (i == 0 || cell != prev_cell)) {
                count++;
            }
            prev_cell = cell;
        }
        out[r] = count;
    }
}
