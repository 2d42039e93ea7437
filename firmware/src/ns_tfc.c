/*
 * The TFC controller: Tfc.command of protocol/tfc.py in C (see ns_tfc.h). The frontier
 * search is ns_tfc_plan.c's, the neighbour table ns_nbr.c's.
 *
 * Identity with Python on the host rests on three things, each kept here on purpose:
 * - every real expression is evaluated in Python's order (left to right, no reassociation, no
 *   fused multiply-add: the core is built with -ffp-contract=off), and every sum is an
 *   explicit loop in index order (the centroid too: CPython 3.12's sum() of floats is
 *   compensated, so Python uses the same loop);
 * - Python's float `//` and `%` (CPython's float_floor_div / float_rem: fmod, then a sign
 *   fix-up and a snap to the nearest integer) are reproduced operation by operation, because
 *   floor(x / c) rounds differently; fmod is exact;
 * - sin, cos, atan2 and hypot are the project's (ns_detmath.h, netsim_protocol.detmath): the
 *   same operations as Python's, never libm's, whose results differ between CPUs
 *   (docs/decisions/0801-determinism-rule.md).
 */
#include "ns_tfc.h"

#include "ns_detmath.h"
#include "ns_internal.h"
#include "ns_tfc_plan.h"

/* The core is built without the C library's headers (the Xtensa toolchain has none), so the
 * libm functions the controller calls are declared here with their standard types: fmod
 * (exact) in double builds; the float port's own functions with NS_CFG_TFC_FLOAT. */
#ifdef NS_CFG_TFC_FLOAT
float cosf(float x);
float sinf(float x);
float atan2f(float y, float x);
float sqrtf(float x);
float fmodf(float x, float y);
#define TFC_ATAN2 atan2f
#define TFC_FMOD fmodf
#define R(x) ((ns_tfc_real_t)(x))
#else
double fmod(double x, double y);
#define TFC_ATAN2 ns_det_atan2
#define TFC_FMOD fmod
#define R(x) (x)
#endif

typedef ns_tfc_real_t real;

/* Small helpers called from several places stay out of line in a size-optimised build (the
 * Xtensa image's -Os: .text); the host's -O2 build inlines them for speed. */
#if (defined(__GNUC__) || defined(__clang__)) && defined(__OPTIMIZE_SIZE__)
#define TFC_NOINLINE __attribute__((noinline))
#else
#define TFC_NOINLINE
#endif

/* math.pi and the constants Python's expressions compute from it. */
#define TFC_PI R(3.141592653589793)
#define TFC_TWO_PI (R(2.0) * TFC_PI)
#define TFC_CELL_M R(NS_GEOMETRY_CELL_SIZE_M)
#define TFC_EPS R(1e-9)
/* The neighbour sort's scratch, shared by every controller (ns_tfc.h: calls must not overlap). */
static struct {
    real dist[NS_CFG_TFC_MAX_NEIGHBOURS];
    uint16_t order[NS_CFG_TFC_MAX_NEIGHBOURS];
} g_sort;

/* ---- Python's float arithmetic ----------------------------------------------------------- */

static real tfc_fabs(real x)
{
    /* Clear the sign bit (also of -0.0, as C's fabs): no libm call for it. */
    return (x < R(0.0) || (x == R(0.0) && R(1.0) / x < R(0.0))) ? -x : x;
}

/* Python's `vx // wx` for finite vx and wx > 0 (CPython float_floor_div). */
static real py_floordiv(real vx, real wx)
{
    real mod = TFC_FMOD(vx, wx);
    real div = (vx - mod) / wx;
    real floordiv;
    if (mod != R(0.0) && mod < R(0.0)) {
        div -= R(1.0); /* wx > 0: the remainder must not be negative */
    }
    if (div != R(0.0)) {
        /* Snap to the nearest integer: floor, then round up past one half. */
        floordiv = (real)(int64_t)div;
        if (floordiv > div) {
            floordiv -= R(1.0);
        }
        if (div - floordiv > R(0.5)) {
            floordiv += R(1.0);
        }
    } else {
        floordiv = R(0.0); /* Python keeps the quotient's sign; int() drops it */
    }
    return floordiv;
}

/* Python's `vx % wx` for finite vx and wx > 0 (CPython float_rem). */
static real py_mod(real vx, real wx)
{
    real mod = TFC_FMOD(vx, wx);
    if (mod != R(0.0)) {
        if (mod < R(0.0)) {
            mod += wx;
        }
    } else {
        mod = R(0.0);
    }
    return mod;
}

/* netsim_protocol.tfc._wrap: (a + pi) % (2 pi) - pi. */
static real tfc_wrap(real a)
{
    return py_mod(a + TFC_PI, TFC_TWO_PI) - TFC_PI;
}

/* netsim_protocol.detmath.hypot: sqrt(x * x + y * y) (coordinates are within
 * NS_TFC_COORD_LIMIT_M, so the squares are far from overflow). */
static real tfc_hypot(real x, real y)
{
#ifdef NS_CFG_TFC_FLOAT
    return sqrtf(x * x + y * y);
#else
    return ns_det_hypot(x, y);
#endif
}

/* (sin a, cos a): detmath.sincos, or the float port's libm. */
static void tfc_sincos(real a, real *s, real *c)
{
#ifdef NS_CFG_TFC_FLOAT
    *s = sinf(a);
    *c = cosf(a);
#else
    ns_det_sincos(a, s, c);
#endif
}

ns_err_t ns_tfc_hypot(ns_tfc_real_t x, ns_tfc_real_t y, ns_tfc_real_t *out)
{
    if (out == NULL || !(x - x == R(0.0)) || !(y - y == R(0.0))) { /* NaN or inf */
        return NS_ERR_ARG;
    }
    *out = tfc_hypot(x, y);
    return NS_OK;
}

static int is_finite(real x)
{
    return x - x == R(0.0); /* false for NaN and +-inf */
}

/* +inf by its bits (no libm, no overflowing constant). */
static real tfc_inf(void)
{
#ifdef NS_CFG_TFC_FLOAT
    union {
        float f;
        uint32_t u;
    } v;
    v.u = UINT32_C(0x7F800000);
    return v.f;
#else
    union {
        double d;
        uint64_t u;
    } v;
    v.u = UINT64_C(0x7FF0000000000000);
    return v.d;
#endif
}

/* ---- public API --------------------------------------------------------------------------- */

/* netsim_protocol.tfc.TfcConfig's defaults, in field order. */
static const ns_tfc_config_t k_default_config = {
    R(0.08),  /* v_max_m_s */
    R(2.0),   /* omega_max_rad_s */
    R(2.5),   /* heading_gain */
    R(1.0),   /* w_frontier */
    R(1.5),   /* w_repulse */
    R(1.0),   /* w_separation */
    R(0.5),   /* w_cohesion */
    R(0.10),  /* repulse_range_m */
    R(0.12),  /* separation_m */
    R(0.12),  /* safety_slow_m */
    R(0.045), /* safety_stop_m */
    R(1.0),   /* radio_range_m */
    R(0.6),   /* cohesion_frac */
    1u,       /* k_neighbours */
    10u,      /* replan_every_ticks */
    20000u,   /* bfs_max_cells */
    5u,       /* lookahead_cells */
    50u,      /* min_known_cells */
    3u,       /* done_after_plans */
};

ns_err_t ns_tfc_config_default(ns_tfc_config_t *cfg)
{
    if (cfg == NULL) {
        return NS_ERR_ARG;
    }
    ns_mem_copy(cfg, &k_default_config, sizeof *cfg);
    return NS_OK;
}

static int in_open(real v, real hi) { return v > R(0.0) && v <= hi; }
static int in_closed(real v, real hi) { return v >= R(0.0) && v <= hi; }

/* TfcConfig's ranges as tables (one loop each: smaller code than a comparison per field). */
#define TFC_OFF(f) ((uint8_t)offsetof(ns_tfc_config_t, f))
static const uint8_t k_real_open[] = {TFC_OFF(v_max_m_s),       TFC_OFF(omega_max_rad_s),
                                      TFC_OFF(heading_gain),    TFC_OFF(repulse_range_m),
                                      TFC_OFF(separation_m),    TFC_OFF(safety_slow_m),
                                      TFC_OFF(radio_range_m)};
static const uint8_t k_real_weight[] = {TFC_OFF(w_frontier), TFC_OFF(w_repulse),
                                        TFC_OFF(w_separation), TFC_OFF(w_cohesion)};
static const struct {
    uint8_t off;
    uint32_t lo;
    uint32_t hi;
} k_int_range[] = {{TFC_OFF(k_neighbours), 0u, 254u},
                   {TFC_OFF(replan_every_ticks), 1u, 1000000u},
                   {TFC_OFF(bfs_max_cells), 1u, 10000000u},
                   {TFC_OFF(lookahead_cells), 1u, 10000u},
                   {TFC_OFF(min_known_cells), 1u, 10000000u},
                   {TFC_OFF(done_after_plans), 1u, 1000000u}};

static real cfg_real(const ns_tfc_config_t *cfg, uint8_t off)
{
    return *(const real *)(const void *)((const uint8_t *)cfg + off);
}

ns_err_t ns_tfc_init(ns_tfc_t *tfc, const ns_tfc_config_t *cfg)
{
    size_t i;
    if (tfc == NULL || cfg == NULL ||
        !(cfg->safety_stop_m >= R(0.0) && cfg->safety_stop_m < cfg->safety_slow_m) ||
        !in_open(cfg->cohesion_frac, R(1.0))) {
        return NS_ERR_ARG;
    }
    for (i = 0; i < sizeof k_real_open; i++) {
        if (!in_open(cfg_real(cfg, k_real_open[i]), R(1e3))) {
            return NS_ERR_ARG;
        }
    }
    for (i = 0; i < sizeof k_real_weight; i++) {
        if (!in_closed(cfg_real(cfg, k_real_weight[i]), R(1e3))) {
            return NS_ERR_ARG;
        }
    }
    for (i = 0; i < sizeof k_int_range / sizeof k_int_range[0]; i++) {
        uint32_t v = *(const uint32_t *)(const void *)((const uint8_t *)cfg + k_int_range[i].off);
        if (v < k_int_range[i].lo || v > k_int_range[i].hi) {
            return NS_ERR_ARG;
        }
    }
    ns_mem_zero(tfc, sizeof *tfc);
    ns_mem_copy(&tfc->cfg, cfg, sizeof tfc->cfg);
    tfc->last_plan = -1000000000;
    return NS_OK;
}

/* Cell i of the path (0 = the first), walking its steps. */
static void path_cell(const ns_tfc_t *tfc, uint32_t i, int32_t *cx, int32_t *cy)
{
    int32_t x = tfc->path_cx;
    int32_t y = tfc->path_cy;
    uint32_t k;
    for (k = 0; k < i; k++) {
        unsigned d = get2(tfc->path_steps, tfc->path_off + k);
        x += k_dx[d];
        y += k_dy[d];
    }
    *cx = x;
    *cy = y;
}

/* (*fx, *fy) += (w * dx / d, w * dy / d): Python's `fx_ += w * dx / d` (a repulsion passes
 * -push: a + (-b) is a - b exactly in IEEE arithmetic, signed zeros included). */
static TFC_NOINLINE void add_force(real *fx, real *fy, real w, real dx, real dy, real d)
{
    *fx += w * dx / d;
    *fy += w * dy / d;
}

static int64_t iabs64(int64_t v) { return v < 0 ? -v : v; }

static int coord_ok(real v)
{
    return is_finite(v) && v <= R(NS_TFC_COORD_LIMIT_M) && v >= -R(NS_TFC_COORD_LIMIT_M);
}

ns_err_t ns_tfc_command(ns_tfc_t *tfc, const ns_node_t *node, uint32_t tick,
                        const ns_tfc_pose_t *pose, const ns_tfc_real_t *ranges_m,
                        const uint8_t *hits, const ns_tfc_real_t *angles_rad, size_t n_beams,
                        const ns_tfc_point_t *neighbours, size_t n_neighbours,
                        ns_tfc_real_t *v_m_s, ns_tfc_real_t *omega_rad_s)
{
    const ns_tfc_config_t *c;
    const ns_map_t *m;
    ns_tfc_geom_t g;
    real x, y, th, fx, fy, nearest_ahead, err, omega, safety, v, lim, cs, sn_err;
    int64_t sx, sy;
    int stale;
    size_t i;
    size_t n_close;
    ns_err_t e;
    if (tfc == NULL || node == NULL || pose == NULL || v_m_s == NULL || omega_rad_s == NULL ||
        n_beams > NS_CFG_MAX_BEAMS || n_neighbours > NS_CFG_TFC_MAX_NEIGHBOURS ||
        (n_beams > 0u && (ranges_m == NULL || hits == NULL || angles_rad == NULL)) ||
        (n_neighbours > 0u && neighbours == NULL) || !coord_ok(pose->x_m) ||
        !coord_ok(pose->y_m) || !is_finite(pose->heading_rad)) {
        return NS_ERR_ARG;
    }
    for (i = 0; i < n_beams; i++) {
        if (!(ranges_m[i] >= R(0.0)) || hits[i] > 1u || !is_finite(angles_rad[i])) {
            return NS_ERR_ARG;
        }
    }
    for (i = 0; i < n_neighbours; i++) {
        if (!coord_ok(neighbours[i].x_m) || !coord_ok(neighbours[i].y_m)) {
            return NS_ERR_ARG;
        }
    }
    m = &node->map;
    e = ns_tfc_geom(tfc, m, &g);
    if (e != NS_OK) {
        return e;
    }
    c = &tfc->cfg;
    if (tfc->done) {
        goto stop;
    }
    x = pose->x_m;
    y = pose->y_m;
    th = pose->heading_rad;
    sx = (int64_t)py_floordiv(x, TFC_CELL_M);
    sy = (int64_t)py_floordiv(y, TFC_CELL_M);
    /* A target always lies on the map it was planned on; one off this map is stale. */
    stale = !tfc->has_target || (uint32_t)tfc->target_cx >= g.w ||
            (uint32_t)tfc->target_cy >= g.h ||
            !ns_tfc_is_frontier(m, g.w, g.h, (uint32_t)tfc->target_cx, (uint32_t)tfc->target_cy);
    if ((int64_t)tick - tfc->last_plan >= (int64_t)c->replan_every_ticks ||
        (stale && (int64_t)tick - tfc->last_plan >= 2)) {
        tfc->last_plan = (int64_t)tick;
        ns_tfc_search(tfc, m, &g, sx, sy);
        if (tfc->done) {
            goto stop;
        }
    }
    fx = R(0.0);
    fy = R(0.0);
    if (tfc->path_len > 0u) {
        int32_t wx;
        int32_t wy;
        real dx, dy, d;
        uint32_t k;
        /* Drop the cells already reached, then aim lookahead cells further on. */
        while (tfc->path_len > 1u &&
               iabs64((int64_t)tfc->path_cx - sx) + iabs64((int64_t)tfc->path_cy - sy) <= 1) {
            unsigned dir = get2(tfc->path_steps, tfc->path_off);
            tfc->path_cx += k_dx[dir];
            tfc->path_cy += k_dy[dir];
            tfc->path_off++;
            tfc->path_len--;
        }
        k = c->lookahead_cells < tfc->path_len ? c->lookahead_cells : tfc->path_len;
        path_cell(tfc, k - 1u, &wx, &wy);
        dx = ((real)wx + R(0.5)) * TFC_CELL_M - x;
        dy = ((real)wy + R(0.5)) * TFC_CELL_M - y;
        d = tfc_hypot(dx, dy);
        if (d > TFC_EPS) {
            add_force(&fx, &fy, c->w_frontier, dx, dy, d);
        }
    } else {
        /* No path yet (nothing known around): go ahead and let repulsion steer. */
        real sn, cn;
        tfc_sincos(th, &sn, &cn);
        fx += c->w_frontier * R(0.5) * cn;
        fy += c->w_frontier * R(0.5) * sn;
    }
    nearest_ahead = tfc_inf(); /* math.inf */
    for (i = 0; i < n_beams; i++) {
        real r = ranges_m[i];
        real a = angles_rad[i];
        if (!hits[i]) {
            continue;
        }
        if (tfc_fabs(tfc_wrap(a)) <= TFC_PI / R(3.0) && r < nearest_ahead) {
            nearest_ahead = r;
        }
        if (r < c->repulse_range_m) {
            real push = c->w_repulse * (c->repulse_range_m - r) / c->repulse_range_m;
            real sn, cn;
            tfc_sincos(th + a, &sn, &cn);
            fx -= push * cn;
            fy -= push * sn;
        }
    }
    /* sorted((hypot, i)): insertion sort by distance, then index (stable on ties). */
    for (i = 0; i < n_neighbours; i++) {
        real d = tfc_hypot(neighbours[i].x_m - x, neighbours[i].y_m - y);
        size_t j = i;
        while (j > 0u && d < g_sort.dist[j - 1u]) {
            g_sort.dist[j] = g_sort.dist[j - 1u];
            g_sort.order[j] = g_sort.order[j - 1u];
            j--;
        }
        g_sort.dist[j] = d;
        g_sort.order[j] = (uint16_t)i;
    }
    for (i = 0; i < n_neighbours; i++) {
        real d = g_sort.dist[i];
        if (d >= c->separation_m) {
            break;
        }
        if (d > TFC_EPS) {
            const ns_tfc_point_t *p = &neighbours[g_sort.order[i]];
            real push = c->w_separation * (c->separation_m - d) / c->separation_m;
            add_force(&fx, &fy, -push, p->x_m - x, p->y_m - y, d);
        }
    }
    if (c->k_neighbours > 0u && n_neighbours > 0u) {
        real keep = c->cohesion_frac * c->radio_range_m;
        n_close = 0;
        for (i = 0; i < n_neighbours; i++) {
            if (g_sort.dist[i] <= keep) {
                n_close++;
            }
        }
        if (n_close < c->k_neighbours) {
            size_t k = c->k_neighbours < n_neighbours ? c->k_neighbours : n_neighbours;
            /* Python's explicit loops: 0.0 + x0, then plain additions in distance order. */
            real sxm = R(0.0);
            real sym = R(0.0);
            real ccx, ccy, d;
            for (i = 0; i < k; i++) {
                sxm += neighbours[g_sort.order[i]].x_m;
            }
            for (i = 0; i < k; i++) {
                sym += neighbours[g_sort.order[i]].y_m;
            }
            ccx = sxm / (real)k;
            ccy = sym / (real)k;
            d = tfc_hypot(ccx - x, ccy - y);
            if (d > TFC_EPS) {
                add_force(&fx, &fy, c->w_cohesion, ccx - x, ccy - y, d);
            }
        }
    }
    if (tfc_hypot(fx, fy) < TFC_EPS) {
        goto stop;
    }
    /* detmath.atan2: C99's signs and zeros for every finite case. */
    err = tfc_wrap(TFC_ATAN2(fy, fx) - th);
    lim = c->heading_gain * err;
    omega = lim < c->omega_max_rad_s ? lim : c->omega_max_rad_s; /* min(om, g * err) */
    omega = omega > -c->omega_max_rad_s ? omega : -c->omega_max_rad_s;
    safety = (nearest_ahead - c->safety_stop_m) / (c->safety_slow_m - c->safety_stop_m);
    safety = safety < R(1.0) ? safety : R(1.0);
    safety = safety > R(0.0) ? safety : R(0.0);
    tfc_sincos(err, &sn_err, &cs);
    v = c->v_max_m_s * (cs > R(0.0) ? cs : R(0.0)) * safety;
    *v_m_s = v;
    *omega_rad_s = omega;
    return NS_OK;
stop: /* done, or no force at all: stand still */
    *v_m_s = R(0.0);
    *omega_rad_s = R(0.0);
    return NS_OK;
}

ns_err_t ns_tfc_path(const ns_tfc_t *tfc, int32_t *xy, size_t cap_cells, size_t *n)
{
    uint32_t i;
    int32_t x;
    int32_t y;
    if (tfc == NULL || n == NULL || (xy == NULL && cap_cells > 0u)) {
        return NS_ERR_ARG;
    }
    *n = tfc->path_len;
    x = tfc->path_cx;
    y = tfc->path_cy;
    for (i = 0; i < tfc->path_len && i < cap_cells; i++) {
        if (i > 0u) {
            unsigned d = get2(tfc->path_steps, tfc->path_off + i - 1u);
            x += k_dx[d];
            y += k_dy[d];
        }
        xy[2u * i] = x;
        xy[2u * i + 1u] = y;
    }
    return tfc->path_len > cap_cells ? NS_ERR_SHORT : NS_OK;
}

ns_err_t ns_tfc_scratch_bytes(size_t *bytes)
{
    if (bytes == NULL) {
        return NS_ERR_ARG;
    }
    *bytes = sizeof g_sort + ns_tfc_search_scratch_bytes();
    return NS_OK;
}
