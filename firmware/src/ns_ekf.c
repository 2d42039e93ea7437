/*
 * The BA-EKF in Q16.16: protocol/ekf.py's `FixedEkf` (the one Q16.16 filter in Python), statement
 * for statement, and the budget schedule `_Ekf.step` it shares with the float reference `FloatEkf`
 * (the comments name the Python lines they mirror where the order matters).
 * Divisions whose divisor is nonzero by construction use div_nz(); the one divisor that the
 * data could make zero (the innovation variance) is checked and reported.
 */
#include "ns_ekf.h"

#include "ns_map_internal.h"

#define HALF_Q ((int32_t)32768)

/* a / b for a divisor the caller has proved nonzero. */
static int32_t div_nz(int32_t a, int32_t b)
{
    int32_t q = 0;
    if (ns_fx_div(a, b, &q) != NS_OK) {
        return 0; /* unreachable: every caller's divisor is nonzero */
    }
    return q;
}

/* Centiradians to radians: a division by from_int(100) (ns_fx_div_int: the same result
 * without a 64-bit division). */
static int32_t rad_of(int32_t crad) { return ns_fx_div_int(crad, 100u); }

/* a / cell_q, by ns_fx_div_int when the cell is a whole number of cm (2 cm: always). */
static int32_t div_cell(int32_t a, int32_t cell_q)
{
    if ((cell_q & 0xFFFF) == 0 && cell_q > 0) {
        return ns_fx_div_int(a, (uint32_t)cell_q >> 16);
    }
    return div_nz(a, cell_q);
}

/* FixedEkf._wrap: into [-pi*100, pi*100) by whole turns. The saturating sub/add cannot saturate
 * here (crad >= pi*100 > 0 before a subtraction, < -pi*100 before an addition), so Python's
 * plain int loop gives the same. */
static int32_t wrap_crad(int32_t crad)
{
    while (crad >= NS_EKF_PI_CRAD_Q) {
        crad = ns_fx_sub(crad, NS_EKF_TWO_PI_CRAD_Q);
    }
    while (crad < -NS_EKF_PI_CRAD_Q) {
        crad = ns_fx_add(crad, NS_EKF_TWO_PI_CRAD_Q);
    }
    return crad;
}

static int cost_ok(int32_t v) { return v >= 1 && v <= 10000000; }

ns_err_t ns_ekf_config_default(ns_ekf_config_t *cfg, int32_t max_range_q)
{
    if (cfg == NULL || max_range_q <= 0) {
        return NS_ERR_ARG;
    }
    ns_mem_zero(cfg, sizeof *cfg);
    /* from_float of EkfConfig()'s DerivedConstants, as ekf_config_q computes them (the
     * values test_ekf.c recorded from Python and checks this function against). */
    cfg->odom_frac2_q = 29;
    cfg->odom_floor_q = 26;
    cfg->gyro_var_q = 7;
    cfg->range_var_q = 262144;
    cfg->max_range_q = max_range_q;
    cfg->cell_q = 131072;
    cfg->surface_q = 65536;
    cfg->floor_xy_q = 21845;
    cfg->floor_th_q = 16384;
    cfg->follow_q = 4096;  /* 1/16 */
    cfg->odom_scale_q = 65536;
    cfg->bias_var_q = 0;
    cfg->bias_walk_q = 0;
    cfg->k_max = 4;
    cfg->heading_consider = 0;
    cfg->contact_range_mm = 0;
    cfg->cycle_budget = 6000;
    cfg->cost.predict_cycles = 350;
    cfg->cost.march_setup_cycles = 400;
    cfg->cost.march_step_cycles = 25;
    cfg->cost.update_cycles = 420;
    cfg->cost.consider_predict_cycles = 250;
    cfg->cost.consider_update_cycles = 200;
    return NS_OK;
}

ns_err_t ns_ekf_init(ns_ekf_t *ekf, const ns_ekf_config_t *cfg, int32_t x_q, int32_t y_q,
                     int32_t th_q, int32_t var_xy_q, int32_t var_th_q)
{
    int i;
    int j;
    if (ekf == NULL || cfg == NULL || cfg->k_max > NS_CFG_EKF_MAX_UPDATES ||
        cfg->cycle_budget < 0 || cfg->cycle_budget > 1000000000 || cfg->cell_q <= 0 ||
        cfg->max_range_q <= 0 || !cost_ok(cfg->cost.predict_cycles) ||
        !cost_ok(cfg->cost.march_setup_cycles) || !cost_ok(cfg->cost.march_step_cycles) ||
        !cost_ok(cfg->cost.update_cycles) || !cost_ok(cfg->cost.consider_predict_cycles) ||
        !cost_ok(cfg->cost.consider_update_cycles) || cfg->follow_q < 0 ||
        cfg->follow_q > HALF_Q || cfg->odom_scale_q < HALF_Q || cfg->odom_scale_q > NS_FX_ONE ||
        cfg->bias_var_q < 0 || cfg->bias_walk_q < 0 || cfg->heading_consider > 1u) {
        return NS_ERR_ARG;
    }
    ns_mem_copy(&ekf->cfg, cfg, sizeof ekf->cfg); /* no struct assignment: no memcpy */
    ekf->x_q = x_q;
    ekf->y_q = y_q;
    ekf->th_q = th_q;
    for (i = 0; i < 3; i++) {
        for (j = 0; j < 3; j++) {
            ekf->p[i][j] = 0;
        }
    }
    ekf->p[0][0] = var_xy_q;
    ekf->p[1][1] = var_xy_q;
    ekf->p[2][2] = var_th_q;
    for (i = 0; i < 3; i++) {
        for (j = 0; j < 3; j++) {
            /* the first map is drawn from the deployment pose: its error is the pose's */
            ekf->c[i][j] = cfg->follow_q > 0 ? ekf->p[i][j] : 0;
            ekf->m[i][j] = ekf->c[i][j];
        }
    }
    for (i = 0; i < 3; i++) {
        /* the bias's error is independent of the deployment pose's and the first map's */
        ekf->u[i] = 0;
        ekf->w[i] = 0;
    }
    ekf->pbb = cfg->bias_var_q;
    ekf->nis_sum_q = 0;
    ekf->credit = 0;
    ekf->cycles_used = 0;
    ekf->updates_applied = 0;
    ekf->updates_rejected = 0;
    return NS_OK;
}

/* The update cost of this filter: the seed's, plus the consider terms when on. */
static int64_t update_cost(const ns_ekf_t *ekf)
{
    return (int64_t)ekf->cfg.cost.update_cycles +
           (ekf->cfg.follow_q > 0 || ekf->cfg.bias_var_q > 0
                ? ekf->cfg.cost.consider_update_cycles
                : 0);
}

/* _Ekf._follow: propagate c and m over one tick from the pre-predict P; a = dx/dtheta,
 * b = dy/dtheta of F. With A = stay c + follow P: c' = F A,
 * m' = stay (stay m + follow c^T) + follow A (upper triangle, mirrored). */
static void follow_map(ns_ekf_t *ekf, int32_t a, int32_t b)
{
    int32_t al = ekf->cfg.follow_q;
    int32_t be = NS_FX_ONE - al; /* 0 <= al <= 1/2 (ns_ekf_init): no overflow */
    int32_t am[3][3];
    int i;
    int j;
    for (i = 0; i < 3; i++) {
        for (j = 0; j < 3; j++) {
            am[i][j] = ns_fx_add(ns_fx_mul(be, ekf->c[i][j]), ns_fx_mul(al, ekf->p[i][j]));
        }
    }
    for (i = 0; i < 3; i++) {
        for (j = i; j < 3; j++) {
            int32_t bij = ns_fx_add(ns_fx_mul(be, ekf->m[i][j]), ns_fx_mul(al, ekf->c[j][i]));
            int32_t v = ns_fx_add(ns_fx_mul(be, bij), ns_fx_mul(al, am[i][j]));
            ekf->m[i][j] = v;
            ekf->m[j][i] = v;
        }
    }
    for (j = 0; j < 3; j++) {
        ekf->c[0][j] = ns_fx_add(am[0][j], ns_fx_mul(a, am[2][j]));
        ekf->c[1][j] = ns_fx_add(am[1][j], ns_fx_mul(b, am[2][j]));
        ekf->c[2][j] = am[2][j];
    }
    ekf->cycles_used += (uint64_t)ekf->cfg.cost.consider_predict_cycles;
}

/* _Ekf._bias_predict (decision 0956): the gyro-bias consider terms of one predict, after p
 * (and c, m) hold the predict without them; u and w are still the pre-predict ones.
 * v = F u: p += g (v e3^T + e3 v^T) + g^2 pbb e3 e3^T, u' = v + g pbb e3,
 * w' = stay w + follow u and c[2] += g w' (map-consider filter only), pbb += walk. */
static void bias_predict(ns_ekf_t *ekf, int32_t a, int32_t b)
{
    const int32_t g = NS_EKF_BIAS_GAIN_Q;
    int32_t v0;
    int32_t v1;
    int32_t v2;
    int32_t g2;
    int j;
    if (ekf->cfg.follow_q > 0) {
        int32_t al = ekf->cfg.follow_q;
        int32_t be = NS_FX_ONE - al;
        for (j = 0; j < 3; j++) {
            ekf->w[j] = ns_fx_add(ns_fx_mul(be, ekf->w[j]), ns_fx_mul(al, ekf->u[j]));
        }
        for (j = 0; j < 3; j++) {
            ekf->c[2][j] = ns_fx_add(ekf->c[2][j], ns_fx_mul(g, ekf->w[j]));
        }
    }
    v0 = ns_fx_add(ekf->u[0], ns_fx_mul(a, ekf->u[2]));
    v1 = ns_fx_add(ekf->u[1], ns_fx_mul(b, ekf->u[2]));
    v2 = ekf->u[2];
    ekf->p[0][2] = ns_fx_add(ekf->p[0][2], ns_fx_mul(g, v0));
    ekf->p[2][0] = ekf->p[0][2];
    ekf->p[1][2] = ns_fx_add(ekf->p[1][2], ns_fx_mul(g, v1));
    ekf->p[2][1] = ekf->p[1][2];
    g2 = ns_fx_mul(g, v2);
    ekf->p[2][2] = ns_fx_add(ns_fx_add(ekf->p[2][2], ns_fx_add(g2, g2)),
                             ns_fx_mul(g, ns_fx_mul(g, ekf->pbb)));
    ekf->u[0] = v0;
    ekf->u[1] = v1;
    ekf->u[2] = ns_fx_add(v2, ns_fx_mul(g, ekf->pbb));
    ekf->pbb = ns_fx_add(ekf->pbb, ekf->cfg.bias_walk_q);
}

/* FixedEkf.predict with its `blocked` flag (decision 1000): a blocked body keeps its
 * position, and the reported travel's square joins its variance along the heading. */
static ns_err_t predict(ns_ekf_t *ekf, int32_t d_left_q, int32_t d_right_q,
                        int32_t dtheta_crad_q, int blocked)
{
    int32_t ds;
    int32_t reported;
    int32_t mid;
    int32_t c;
    int32_t s;
    int32_t a;
    int32_t b;
    int32_t p02;
    int32_t p12;
    int32_t p22;
    int32_t n00;
    int32_t n01;
    int32_t n02;
    int32_t n11;
    int32_t n12;
    int32_t n22;
    int32_t abs_ds;
    int32_t var_ds;
    if (ekf == NULL) {
        return NS_ERR_ARG;
    }
    ds = ns_fx_mul(ns_fx_mul(ns_fx_add(d_left_q, d_right_q), HALF_Q), ekf->cfg.odom_scale_q);
    reported = ds;
    if (blocked) {
        ds = 0;
    }
    mid = ns_fx_add(ekf->th_q, ns_fx_mul(dtheta_crad_q, HALF_Q));
    c = ns_fx_cos(rad_of(mid));
    s = ns_fx_sin(rad_of(mid));
    ekf->x_q = ns_fx_add(ekf->x_q, ns_fx_mul(ds, c));
    ekf->y_q = ns_fx_add(ekf->y_q, ns_fx_mul(ds, s));
    ekf->th_q = wrap_crad(ns_fx_add(ekf->th_q, dtheta_crad_q));
    a = ns_fx_sub(0, ns_fx_div_int(ns_fx_mul(ds, s), 100u)); /* dx/dtheta */
    b = ns_fx_div_int(ns_fx_mul(ds, c), 100u);               /* dy/dtheta */
    if (ekf->cfg.follow_q > 0) {
        follow_map(ekf, a, b);
    }
    p02 = ekf->p[0][2];
    p12 = ekf->p[1][2];
    p22 = ekf->p[2][2];
    n00 = ns_fx_add(ns_fx_add(ekf->p[0][0], ns_fx_mul(ns_fx_add(a, a), p02)),
                    ns_fx_mul(ns_fx_mul(a, a), p22));
    n01 = ns_fx_add(ns_fx_add(ns_fx_add(ekf->p[0][1], ns_fx_mul(a, p12)), ns_fx_mul(b, p02)),
                    ns_fx_mul(ns_fx_mul(a, b), p22));
    n02 = ns_fx_add(p02, ns_fx_mul(a, p22));
    n11 = ns_fx_add(ns_fx_add(ekf->p[1][1], ns_fx_mul(ns_fx_add(b, b), p12)),
                    ns_fx_mul(ns_fx_mul(b, b), p22));
    n12 = ns_fx_add(p12, ns_fx_mul(b, p22));
    abs_ds = ns_fx_abs(reported);
    var_ds = ns_fx_add(ns_fx_mul(ns_fx_mul(abs_ds, abs_ds), ekf->cfg.odom_frac2_q),
                       ekf->cfg.odom_floor_q);
    if (blocked) { /* the travel is 0 or the reported one: its square as its variance */
        var_ds = ns_fx_add(var_ds, ns_fx_mul(abs_ds, abs_ds));
    }
    n00 = ns_fx_add(n00, ns_fx_mul(var_ds, ns_fx_mul(c, c)));
    n01 = ns_fx_add(n01, ns_fx_mul(var_ds, ns_fx_mul(c, s)));
    n11 = ns_fx_add(n11, ns_fx_mul(var_ds, ns_fx_mul(s, s)));
    n22 = ns_fx_add(p22, ekf->cfg.gyro_var_q);
    ekf->p[0][0] = n00;
    ekf->p[0][1] = n01;
    ekf->p[0][2] = n02;
    ekf->p[1][0] = n01;
    ekf->p[1][1] = n11;
    ekf->p[1][2] = n12;
    ekf->p[2][0] = n02;
    ekf->p[2][1] = n12;
    ekf->p[2][2] = n22;
    if (ekf->cfg.bias_var_q > 0) {
        bias_predict(ekf, a, b);
    }
    ekf->cycles_used += (uint64_t)ekf->cfg.cost.predict_cycles;
    return NS_OK;
}

ns_err_t ns_ekf_predict(ns_ekf_t *ekf, int32_t d_left_q, int32_t d_right_q,
                        int32_t dtheta_crad_q)
{
    return predict(ekf, d_left_q, d_right_q, dtheta_crad_q, 0);
}

/* _Ekf._may_be_blocked (decision 1000): a hit nearer than contact_range_mm on a beam within
 * 90 degrees of the travel's direction (forward: of the heading; backward: of its reverse). */
static int may_be_blocked(const ns_ekf_t *ekf, int32_t d_left_q, int32_t d_right_q,
                          const int32_t *ranges_cm_q, const uint8_t *hits,
                          const int32_t *angles_crad_q, size_t n)
{
    /* from_float(mm / 10) as an integer: mm * 6553.6 is never a tie */
    int32_t range_q = (int32_t)(((int32_t)ekf->cfg.contact_range_mm * 65536 + 5) / 10);
    int32_t travel = ns_fx_add(d_left_q, d_right_q);
    size_t k;
    if (travel == 0) {
        return 0;
    }
    for (k = 0; k < n; k++) {
        int32_t a;
        if (!hits[k] || !(ranges_cm_q[k] < range_q)) {
            continue;
        }
        a = ns_fx_abs(wrap_crad(angles_crad_q[k]));
        if (travel > 0 ? a < NS_EKF_HALF_PI_CRAD_Q : a > NS_EKF_HALF_PI_CRAD_Q) {
            return 1;
        }
    }
    return 0;
}

/* The class the Python node's classify() gives cell (cx, cy), which must be on the map:
 * -1 free, 0 unknown, +1 occupied (of the coarse view, which is down(fine) when stored). */
static int cell_class(const ns_map_t *m, int32_t cx, int32_t cy)
{
    uint32_t ux = (uint32_t)cx;
    uint32_t uy = (uint32_t)cy;
    uint32_t t = (uy >> 3) * m->tiles_x + (ux >> 3);
    unsigned k = nsi_cell_class(m->coarse[t][(uy & 7u) * 8u + (ux & 7u)]);
    return k == 1u ? 1 : (k == 2u ? -1 : 0);
}

ns_err_t ns_ekf_expected(const ns_ekf_t *ekf, int32_t beam_angle_crad_q, const ns_map_t *map,
                         ns_ekf_expected_t *out, uint8_t *usable)
{
    const ns_ekf_config_t *cfg;
    int32_t phi;
    int32_t c;
    int32_t s;
    int32_t px;
    int32_t py;
    int32_t ix;
    int32_t iy;
    int32_t step_x;
    int32_t step_y;
    int32_t t_dx;
    int32_t t_mx;
    int32_t t_dy;
    int32_t t_my;
    int32_t limit;
    int32_t steps = 0;
    int32_t t;
    int face;
    int32_t w;
    int32_t hgt;
    int32_t side[4][2];
    int n;
    int32_t r;
    if (ekf == NULL || map == NULL || out == NULL || usable == NULL) {
        return NS_ERR_ARG;
    }
    cfg = &ekf->cfg;
    *usable = 0;
    out->steps = 0;
    w = (int32_t)map->tiles_x * NS_TILE_SIDE;
    hgt = (int32_t)map->tiles_y * NS_TILE_SIDE;
    phi = wrap_crad(ns_fx_add(ekf->th_q, beam_angle_crad_q));
    c = ns_fx_cos(rad_of(phi));
    s = ns_fx_sin(rad_of(phi));
    px = div_cell(ekf->x_q, cfg->cell_q); /* position in cells */
    py = div_cell(ekf->y_q, cfg->cell_q);
    ix = ns_fx_floor_int(px);
    iy = ns_fx_floor_int(py);
    step_x = c > 0 ? 1 : -1;
    step_y = s > 0 ? 1 : -1;
    if (ns_fx_abs(c) > NS_EKF_TINY_Q) {
        t_dx = div_nz(NS_FX_ONE, ns_fx_abs(c));
        t_mx = div_nz(ns_fx_sub(ns_fx_from_int(step_x > 0 ? (int64_t)ix + 1 : ix), px), c);
    } else {
        t_dx = NS_EKF_BIG_Q;
        t_mx = NS_EKF_BIG_Q;
    }
    if (ns_fx_abs(s) > NS_EKF_TINY_Q) {
        t_dy = div_nz(NS_FX_ONE, ns_fx_abs(s));
        t_my = div_nz(ns_fx_sub(ns_fx_from_int(step_y > 0 ? (int64_t)iy + 1 : iy), py), s);
    } else {
        t_dy = NS_EKF_BIG_Q;
        t_my = NS_EKF_BIG_Q;
    }
    limit = div_cell(cfg->max_range_q, cfg->cell_q);
    /* Ends: each step adds at least ONE (t_d >= 1) to one of t_mx, t_my until t > limit. */
    for (;;) {
        int k;
        steps++;
        out->steps = steps;
        if (t_mx < t_my) {
            t = t_mx;
            face = 0;
            ix += step_x;
            t_mx = ns_fx_add(t_mx, t_dx);
        } else {
            t = t_my;
            face = 1;
            iy += step_y;
            t_my = ns_fx_add(t_my, t_dy);
        }
        if (t > limit || ix < 0 || ix >= w || iy < 0 || iy >= hgt) {
            return NS_OK;
        }
        k = cell_class(map, ix, iy);
        if (k > 0) {
            break;
        }
        if (k == 0) {
            return NS_OK; /* an unknown cell: the wall behind it is not trustworthy */
        }
    }
    /* A flat face only: both cells beside the hit cell along the face occupied, the cells
     * in front of them free. */
    if (face == 0) {
        side[0][0] = ix; side[0][1] = iy - 1;
        side[1][0] = ix; side[1][1] = iy + 1;
        side[2][0] = ix - step_x; side[2][1] = iy - 1;
        side[3][0] = ix - step_x; side[3][1] = iy + 1;
    } else {
        side[0][0] = ix - 1; side[0][1] = iy;
        side[1][0] = ix + 1; side[1][1] = iy;
        side[2][0] = ix - 1; side[2][1] = iy - step_y;
        side[3][0] = ix + 1; side[3][1] = iy - step_y;
    }
    for (n = 0; n < 4; n++) {
        int32_t sx = side[n][0];
        int32_t sy = side[n][1];
        if (sx < 0 || sx >= w || sy < 0 || sy >= hgt) {
            return NS_OK;
        }
        if ((cell_class(map, sx, sy) > 0) != (n < 2)) {
            return NS_OK;
        }
    }
    r = ns_fx_mul(t, cfg->cell_q);
    if (face == 0) {
        if (ns_fx_abs(c) < NS_EKF_MIN_INCIDENCE_Q) {
            return NS_OK;
        }
        /* The surface lies on average surface_q behind the entered face (1/|cos| along). */
        r = ns_fx_add(r, div_nz(cfg->surface_q, ns_fx_abs(c)));
        out->h[0] = ns_fx_sub(0, div_nz(NS_FX_ONE, c));
        out->h[1] = 0;
        out->h[2] = div_nz(ns_fx_mul(r, s), ns_fx_mul(NS_EKF_HUNDRED_Q, c));
    } else {
        if (ns_fx_abs(s) < NS_EKF_MIN_INCIDENCE_Q) {
            return NS_OK;
        }
        r = ns_fx_add(r, div_nz(cfg->surface_q, ns_fx_abs(s)));
        out->h[0] = 0;
        out->h[1] = ns_fx_sub(0, div_nz(NS_FX_ONE, s));
        out->h[2] = ns_fx_sub(0, div_nz(ns_fx_mul(r, c), ns_fx_mul(NS_EKF_HUNDRED_Q, s)));
    }
    out->range_q = r;
    *usable = 1;
    return NS_OK;
}

/* P h^T (FixedEkf._pht). */
static void pht_of(const ns_ekf_t *ekf, const int32_t h[3], int32_t out[3])
{
    int i;
    for (i = 0; i < 3; i++) {
        out[i] = ns_fx_add(ns_fx_add(ns_fx_mul(ekf->p[i][0], h[0]), ns_fx_mul(ekf->p[i][1], h[1])),
                           ns_fx_mul(ekf->p[i][2], h[2]));
    }
}

static int32_t dot3(const int32_t h[3], const int32_t v[3])
{
    return ns_fx_add(ns_fx_add(ns_fx_mul(h[0], v[0]), ns_fx_mul(h[1], v[1])),
                     ns_fx_mul(h[2], v[2]));
}

/* Symmetrise nw, floor its diagonal, and store it as P (both updates' last step). */
static void store_p(ns_ekf_t *ekf, int32_t nw[3][3])
{
    int i;
    int j;
    /* Keep P symmetric despite rounding. */
    for (i = 0; i < 3; i++) {
        for (j = i + 1; j < 3; j++) {
            int32_t m = ns_fx_mul(ns_fx_add(nw[i][j], nw[j][i]), HALF_Q);
            nw[i][j] = m;
            nw[j][i] = m;
        }
    }
    /* Floor the diagonal: the map is quantised to cells, so the filter must never claim to
     * know the pose better than the lattice. */
    if (nw[0][0] < ekf->cfg.floor_xy_q) {
        nw[0][0] = ekf->cfg.floor_xy_q;
    }
    if (nw[1][1] < ekf->cfg.floor_xy_q) {
        nw[1][1] = ekf->cfg.floor_xy_q;
    }
    if (nw[2][2] < ekf->cfg.floor_th_q) {
        nw[2][2] = ekf->cfg.floor_th_q;
    }
    for (i = 0; i < 3; i++) {
        for (j = 0; j < 3; j++) {
            ekf->p[i][j] = nw[i][j];
        }
    }
}

/* The tail both updates share: charge the update, gate nu^2 / s, and when accepted apply the
 * gain k = v / s (v: P h^T in the seed's filter, (P - c) h in the consider filter) to the
 * pose and P (P - k v^T, symmetrised and floored). k is left for the caller. */
static ns_err_t gated_update(ns_ekf_t *ekf, int32_t nu, int32_t s, const int32_t v[3],
                             int32_t k[3], uint8_t *accepted)
{
    int32_t nis;
    int32_t nw[3][3];
    int i;
    int j;
    ekf->cycles_used += (uint64_t)update_cost(ekf);
    if (ns_fx_div(ns_fx_mul(nu, nu), s, &nis) != NS_OK) {
        return NS_ERR_ARG; /* s == 0 (a range_var_q of 0): FixedEkf raises here too */
    }
    if (nis > NS_EKF_GATE_Q) {
        ekf->updates_rejected++;
        return NS_OK;
    }
    for (i = 0; i < 3; i++) {
        k[i] = div_nz(v[i], s);
    }
    if (ekf->cfg.heading_consider) {
        k[2] = 0; /* decision 0982: the heading is considered, not estimated */
    }
    ekf->x_q = ns_fx_add(ekf->x_q, ns_fx_mul(k[0], nu));
    ekf->y_q = ns_fx_add(ekf->y_q, ns_fx_mul(k[1], nu));
    ekf->th_q = wrap_crad(ns_fx_add(ekf->th_q, ns_fx_mul(k[2], nu)));
    for (i = 0; i < 3; i++) {
        for (j = 0; j < 3; j++) {
            nw[i][j] = ns_fx_sub(ekf->p[i][j], ns_fx_mul(k[i], v[j]));
        }
    }
    if (ekf->cfg.heading_consider) {
        /* _Ekf._mirror_heading: the heading's row takes its updated column */
        nw[2][0] = nw[0][2];
        nw[2][1] = nw[1][2];
    }
    store_p(ekf, nw);
    ekf->nis_sum_q += nis;
    ekf->updates_applied++;
    *accepted = 1;
    return NS_OK;
}

/* _Ekf._update_consider: the Schmidt update against a map whose error is the consider state.
 * d = (P - c) h, g = (m - c^T) h, S = h.d + h.g + R (at least R), K = d / S, P' = P - K d^T,
 * c' = c + K g^T; m is not updated. */
static ns_err_t update_consider(ns_ekf_t *ekf, int32_t measured_q, const ns_ekf_expected_t *exp,
                                uint8_t *accepted)
{
    const int32_t *h = exp->h;
    int32_t nu;
    int32_t d[3];
    int32_t g[3];
    int32_t s;
    int32_t k[3];
    ns_err_t err;
    int i;
    int j;
    nu = ns_fx_sub(measured_q, exp->range_q);
    for (i = 0; i < 3; i++) {
        d[i] = ns_fx_add(
            ns_fx_add(ns_fx_mul(ns_fx_sub(ekf->p[i][0], ekf->c[i][0]), h[0]),
                      ns_fx_mul(ns_fx_sub(ekf->p[i][1], ekf->c[i][1]), h[1])),
            ns_fx_mul(ns_fx_sub(ekf->p[i][2], ekf->c[i][2]), h[2]));
        g[i] = ns_fx_add(
            ns_fx_add(ns_fx_mul(ns_fx_sub(ekf->m[i][0], ekf->c[0][i]), h[0]),
                      ns_fx_mul(ns_fx_sub(ekf->m[i][1], ekf->c[1][i]), h[1])),
            ns_fx_mul(ns_fx_sub(ekf->m[i][2], ekf->c[2][i]), h[2]));
    }
    s = ns_fx_add(ns_fx_add(dot3(h, d), dot3(h, g)), ekf->cfg.range_var_q);
    /* a variance plus R: rounding must not take it below the sensor's own variance */
    if (s < ekf->cfg.range_var_q) {
        s = ekf->cfg.range_var_q;
    }
    err = gated_update(ekf, nu, s, d, k, accepted);
    if (err != NS_OK || !*accepted) {
        return err;
    }
    for (i = 0; i < 3; i++) {
        for (j = 0; j < 3; j++) {
            ekf->c[i][j] = ns_fx_add(ekf->c[i][j], ns_fx_mul(k[i], g[j]));
        }
    }
    if (ekf->cfg.bias_var_q > 0) {
        /* cov(innovation, bias) = h (u - w): the bias is considered, not updated */
        int32_t q = ns_fx_add(ns_fx_add(ns_fx_mul(h[0], ns_fx_sub(ekf->u[0], ekf->w[0])),
                                        ns_fx_mul(h[1], ns_fx_sub(ekf->u[1], ekf->w[1]))),
                              ns_fx_mul(h[2], ns_fx_sub(ekf->u[2], ekf->w[2])));
        for (i = 0; i < 3; i++) {
            ekf->u[i] = ns_fx_sub(ekf->u[i], ns_fx_mul(k[i], q));
        }
    }
    return NS_OK;
}

ns_err_t ns_ekf_update_one(ns_ekf_t *ekf, int32_t measured_q, const ns_ekf_expected_t *exp,
                           uint8_t *accepted)
{
    int32_t pht[3];
    int32_t k[3];
    if (ekf == NULL || exp == NULL || accepted == NULL) {
        return NS_ERR_ARG;
    }
    *accepted = 0;
    if (ekf->cfg.follow_q > 0 || ekf->cfg.bias_var_q > 0) {
        return update_consider(ekf, measured_q, exp, accepted);
    }
    pht_of(ekf, exp->h, pht);
    return gated_update(ekf, ns_fx_sub(measured_q, exp->range_q),
                        ns_fx_add(dot3(exp->h, pht), ekf->cfg.range_var_q), pht, k, accepted);
}

typedef struct {
    int32_t info;
    uint16_t beam;
    ns_ekf_expected_t exp;
} candidate_t;

ns_err_t ns_ekf_step(ns_ekf_t *ekf, int32_t d_left_q, int32_t d_right_q, int32_t dtheta_crad_q,
                     const int32_t *ranges_cm_q, const uint8_t *hits,
                     const int32_t *angles_crad_q, size_t n, const ns_map_t *map,
                     uint32_t *applied)
{
    const ns_ekf_cost_t *cost;
    int64_t budget;
    int64_t min_cost;
    int64_t upd;
    uint64_t before;
    candidate_t cand[NS_CFG_EKF_MAX_UPDATES];
    size_t n_cand = 0;
    size_t kmax;
    size_t k;
    ns_err_t err;
    if (ekf == NULL || applied == NULL || n > NS_CFG_MAX_BEAMS ||
        (n > 0u && (ranges_cm_q == NULL || hits == NULL || angles_crad_q == NULL))) {
        return NS_ERR_ARG;
    }
    *applied = 0;
    cost = &ekf->cfg.cost;
    budget = ekf->cfg.cycle_budget;
    ekf->credit = ekf->credit + budget < 2 * budget ? ekf->credit + budget : 2 * budget;
    before = ekf->cycles_used;
    err = predict(ekf, d_left_q, d_right_q, dtheta_crad_q,
                  ekf->cfg.contact_range_mm > 0u &&
                      may_be_blocked(ekf, d_left_q, d_right_q, ranges_cm_q, hits,
                                     angles_crad_q, n));
    if (err != NS_OK) {
        return err;
    }
    ekf->credit -= (int64_t)(ekf->cycles_used - before);
    if (map == NULL || ekf->cfg.k_max == 0u) {
        return NS_OK;
    }
    upd = update_cost(ekf);
    min_cost = (int64_t)cost->march_setup_cycles + upd;
    if (ekf->credit < min_cost) {
        return NS_OK; /* save the credit: the update rate drops with the budget */
    }
    kmax = ekf->cfg.k_max;
    for (k = 0; k < n; k++) {
        ns_ekf_expected_t exp;
        uint8_t usable = 0;
        int64_t spent;
        int32_t pht[3];
        int32_t info;
        size_t pos;
        size_t m;
        if (!hits[k]) {
            continue;
        }
        if (ekf->credit - cost->march_setup_cycles < upd) {
            break;
        }
        err = ns_ekf_expected(ekf, angles_crad_q[k], map, &exp, &usable);
        if (err != NS_OK) {
            return err;
        }
        spent = (int64_t)cost->march_setup_cycles +
                (int64_t)(usable ? exp.steps : 1) * cost->march_step_cycles;
        ekf->credit -= spent;
        ekf->cycles_used += (uint64_t)spent;
        if (!usable) {
            continue;
        }
        pht_of(ekf, exp.h, pht);
        info = dot3(exp.h, pht);
        /* Keep the best kmax by (-info, beam): the head of Python's sorted list. A later beam
         * goes after every candidate of equal information. */
        pos = n_cand;
        while (pos > 0u && cand[pos - 1u].info < info) {
            pos--;
        }
        if (pos >= kmax) {
            continue;
        }
        m = n_cand < kmax ? n_cand : kmax - 1u;
        for (; m > pos; m--) {
            ns_mem_copy(&cand[m], &cand[m - 1u], sizeof cand[m]);
        }
        cand[pos].info = info;
        cand[pos].beam = (uint16_t)k;
        ns_mem_copy(&cand[pos].exp, &exp, sizeof exp);
        if (n_cand < kmax) {
            n_cand++;
        }
    }
    for (k = 0; k < n_cand; k++) {
        uint8_t accepted = 0;
        if (ekf->credit < upd) {
            break;
        }
        ekf->credit -= upd;
        err = ns_ekf_update_one(ekf, ranges_cm_q[cand[k].beam], &cand[k].exp, &accepted);
        if (err != NS_OK) {
            return err;
        }
        if (accepted) {
            (*applied)++;
        }
    }
    return NS_OK;
}
