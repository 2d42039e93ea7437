/* The world's ray casts (see nw_ray.h). Every expression mirrors one numpy operation of
 * netsim/world/world.py's reference loops, in its order, so the doubles are the same. */
#include "nw_ray.h"

/* floor(x) as int64, for |x| < 2^62 (cell indices): numpy's np.floor(x).astype(np.int64). */
static int64_t floor_i64(double x)
{
    int64_t i = (int64_t)x; /* truncation toward zero */
    if ((double)i > x) {
        i -= 1;
    }
    return i;
}

void nw_traverse(const uint8_t *blocked, int64_t nx, int64_t ny, size_t n_rays,
                 int64_t *ix, int64_t *iy, double *t_max_x, double *t_max_y,
                 const double *t_delta_x, const double *t_delta_y, const int64_t *step_x,
                 const int64_t *step_y, const double *limit, int64_t n_iter, double *out_t,
                 uint8_t *hit)
{
    size_t r;
    for (r = 0; r < n_rays; r++) {
        int64_t cx = ix[r];
        int64_t cy = iy[r];
        double tx = t_max_x[r];
        double ty = t_max_y[r];
        int64_t k;
        out_t[r] = limit[r];
        hit[r] = 0u;
        for (k = 0; k < n_iter; k++) {
            int use_x = tx < ty;
            double t = use_x ? tx : ty;
            int occ;
            /* numpy adds 0 to the coordinate that does not move: + 0.0 turns a -0.0 into
             * +0.0, so it is added here too. */
            cx += use_x ? step_x[r] : 0;
            cy += use_x ? 0 : step_y[r];
            tx += use_x ? t_delta_x[r] : 0.0;
            ty += use_x ? 0.0 : t_delta_y[r];
            occ = !(cx >= 0 && cx < nx && cy >= 0 && cy < ny) || blocked[cy * nx + cx] != 0u;
            if (t > limit[r]) {
                break; /* beyond the range: no hit */
            }
            if (occ) {
                out_t[r] = t;
                hit[r] = 1u;
                break;
            }
        }
        ix[r] = cx;
        iy[r] = cy;
        t_max_x[r] = tx;
        t_max_y[r] = ty;
    }
}

void nw_skip(const int64_t *clearance, int64_t nx, int64_t ny, size_t n_rays,
             const double *px, const double *py, const double *dx, const double *dy,
             double limit, double *t)
{
    size_t r;
    for (r = 0; r < n_rays; r++) {
        double tr = 0.0;
        for (;;) {
            double fx = px[r] + tr * dx[r];
            double fy = py[r] + tr * dy[r];
            int64_t cx = floor_i64(fx);
            int64_t cy = floor_i64(fy);
            int64_t k = 0;
            if (cx >= 0 && cx < nx && cy >= 0 && cy < ny) {
                k = clearance[cy * nx + cx];
            }
            if (k < 3) {
                break;
            }
            tr += (double)k - 1.001;
            if (!(tr < limit)) {
                break;
            }
        }
        t[r] = tr;
    }
}

size_t nw_pairs(const double *x, const double *y, const int64_t *order, size_t n, double d,
                double d2, int64_t *lo, int64_t *hi, size_t cap)
{
    size_t found = 0;
    size_t p;
    for (p = 0; p < n; p++) {
        int64_t a = order[p];
        double reach = x[a] + d; /* numpy: xs + distance_m */
        size_t q;
        for (q = p + 1; q < n && x[order[q]] < reach; q++) {
            int64_t b = order[q];
            double ex = x[a] - x[b];
            double ey = y[a] - y[b];
            if (ex * ex + ey * ey < d2) {
                if (found < cap) {
                    lo[found] = a < b ? a : b;
                    hi[found] = a < b ? b : a;
                }
                found++;
            }
        }
    }
    return found;
}
