/*
 * BA-EKF: the budget-aware 3-state pose EKF in Q16.16, the C twin of netsim_protocol.ekf.FixedEkf
 * (the one Q16.16 filter in Python; its tick schedule is `_Ekf.step`, shared with the float
 * reference FloatEkf), bit for bit: predict, the DDA march of the robot's
 * own map, beam ranking, gated sequential scalar updates, the covariance floors, and the
 * credit/cycle cost model with its `cycles_used` count.
 *
 * State (x_cm, y_cm, theta_crad) in Q16.16 centimetres and centiradians; P in cm^2, cm*crad,
 * crad^2. The map is read through the same classification netsim_protocol.node.Node.classify()
 * gives (-1 free, 0 unknown, +1 occupied of each coarse cell's coarse view). No floats: the
 * caller converts the real-valued configuration once (netsim_protocol.fixed.from_float, see
 * netsim/agents/firmware.py), and all inputs are Q16.16 ints. Everything lives in the
 * caller-owned ns_ekf_t; nothing is allocated.
 */
#ifndef NS_EKF_H
#define NS_EKF_H

#include "ns_fixed.h"
#include "ns_map.h"

/* NS_CFG_EKF_MAX_UPDATES (ns_config.h) bounds EkfConfig.k_max. */

/* Fixed constants of netsim_protocol.ekf, as from_float rounds them. */
#define NS_EKF_HUNDRED_Q ((int32_t)(100 * 65536))
#define NS_EKF_PI_CRAD_Q ((int32_t)20588742)     /* pi * 100 */
#define NS_EKF_TWO_PI_CRAD_Q ((int32_t)41177483) /* 2 pi * 100 */
#define NS_EKF_GATE_Q ((int32_t)434504)          /* chi^2(1) 99 %: 6.63 */
#define NS_EKF_BIG_Q ((int32_t)655360000)        /* 1e4: "no crossing" in the DDA */
#define NS_EKF_TINY_Q ((int32_t)7)               /* 1e-4: a cosine treated as zero */
#define NS_EKF_MIN_INCIDENCE_Q ((int32_t)32768)  /* |cos| >= 1/2: within 60 degrees */
#define NS_EKF_BIAS_GAIN_Q ((int32_t)64)         /* 1 / BIAS_TICKS (1024): exact */
#define NS_EKF_HALF_PI_CRAD_Q ((int32_t)10294371) /* pi / 2 * 100: a beam facing the travel */

/* The cycle cost model (netsim_protocol.ekf.CostModel); each 1 .. 10^7. */
typedef struct {
    int32_t predict_cycles;
    int32_t march_setup_cycles;
    int32_t march_step_cycles;
    int32_t update_cycles;
    int32_t consider_predict_cycles; /* added to a predict by the map-consider filter */
    int32_t consider_update_cycles;  /* added to an update by the map-consider filter */
} ns_ekf_cost_t;

/* netsim_protocol.ekf.EkfConfig converted once to Q16.16 (suffix _q) and ints. */
typedef struct {
    int32_t odom_frac2_q;   /* from_float(odom_frac^2 / 2) */
    int32_t odom_floor_q;   /* odom_floor_cm2 */
    int32_t gyro_var_q;     /* gyro_var_crad2 */
    int32_t range_var_q;    /* range_var_cm2 */
    int32_t max_range_q;    /* max_range_cm */
    int32_t cell_q;         /* coarse cell side in cm (2 cm: 131072) */
    int32_t surface_q;      /* cell_cm * surface_offset_cells */
    int32_t floor_xy_q;     /* cell_cm^2 / 12: position variance floor */
    int32_t floor_th_q;     /* theta_floor_crad2 */
    int32_t follow_q;       /* map_follow (decision 0930); 0: the seed's filter */
    int32_t odom_scale_q;   /* 1 / (1 + odom_bias_frac) (decision 0957); 1: the seed's */
    int32_t bias_var_q;     /* gyro_bias_var_crad2 (decision 0956); 0: no bias state */
    int32_t bias_walk_q;    /* gyro_bias_walk_crad2 */
    uint16_t k_max;         /* 0 .. NS_CFG_EKF_MAX_UPDATES */
    uint8_t heading_consider; /* 1: the updates' heading gain is 0 (decision 0982); 0 or 1.
                               * Sits in the padding before cycle_budget: no RAM. */
    uint8_t contact_range_mm; /* a hit nearer than this on a beam facing the travel: the body
                               * may be blocked (decision 1000); 0: off. The last padding
                               * byte before cycle_budget: no RAM. */
    int32_t cycle_budget;   /* 0 .. 10^9 per tick */
    ns_ekf_cost_t cost;
} ns_ekf_config_t;

typedef struct {
    ns_ekf_config_t cfg;
    int32_t x_q;  /* cm */
    int32_t y_q;  /* cm */
    int32_t th_q; /* crad, in [-pi*100, pi*100) */
    int32_t p[3][3];
    /* The map-consider state (decision 0930; zero in the seed's filter, follow_q == 0):
     * c = cov(pose error, local map error), m = cov(local map error). */
    int32_t c[3][3];
    int32_t m[3][3];
    /* The gyro-bias consider parameter (decision 0956; zero when bias_var_q == 0):
     * u = cov(pose error, bias), w = cov(map error, bias), pbb = var(bias). */
    int32_t u[3];
    int32_t w[3];
    int32_t pbb;
    int64_t nis_sum_q; /* the NIS (Q16.16) of every accepted update, summed (int64) */
    int64_t credit;       /* cycles; at most 2 * cycle_budget */
    uint64_t cycles_used; /* cycles charged so far (the cost model's, not measured) */
    uint32_t updates_applied;
    uint32_t updates_rejected;
} ns_ekf_t;

/* An expected range from the march and its Jacobian row (Q16.16). */
typedef struct {
    int32_t range_q;
    int32_t h[3];
    int32_t steps;
} ns_ekf_expected_t;

/*
 * Fill *cfg with netsim_protocol.ekf.EkfConfig(max_range_cm=...)'s other defaults and the
 * default CostModel, converted as netsim.cstack.robot.ekf_config_q converts them (2 cm cells;
 * tests/test_ekf.c holds it to the values recorded from Python); max_range_q is the IR range
 * in Q16.16 cm, > 0. For a robot that runs the default filter (port/esp_idf/example).
 * NS_ERR_ARG for NULL or max_range_q <= 0.
 */
NS_CHECK_RESULT ns_err_t ns_ekf_config_default(ns_ekf_config_t *cfg, int32_t max_range_q);

/*
 * Reset *ekf (caller-owned) with config *cfg (copied) at pose (x_q, y_q, th_q), P =
 * diag(var_xy_q, var_xy_q, var_th_q) (and c = m = P when follow_q > 0, else 0; u = w = 0,
 * pbb = bias_var_q), credit 0,
 * counters 0. th_q is taken as given (the
 * caller wraps it as FixedEkf does). NS_ERR_ARG for NULL or a field outside its range
 * (k_max > NS_CFG_EKF_MAX_UPDATES, a cost outside 1 .. 10^7, a budget outside 0 .. 10^9,
 * cell_q <= 0, max_range_q <= 0, follow_q outside 0 .. 1/2, odom_scale_q outside
 * 1/2 .. 1, bias_var_q or bias_walk_q < 0, heading_consider > 1).
 */
NS_CHECK_RESULT ns_err_t ns_ekf_init(ns_ekf_t *ekf, const ns_ekf_config_t *cfg, int32_t x_q,
                                     int32_t y_q, int32_t th_q, int32_t var_xy_q,
                                     int32_t var_th_q);

/*
 * Predict with this tick's wheel travel (Q16.16 cm) and gyro heading change (Q16.16 crad);
 * charges predict_cycles to cycles_used. NS_ERR_ARG for NULL. (ns_ekf_step's predict also
 * applies the contact test of decision 1000, which needs the scan; this one never does.)
 */
NS_CHECK_RESULT ns_err_t ns_ekf_predict(ns_ekf_t *ekf, int32_t d_left_q, int32_t d_right_q,
                                        int32_t dtheta_crad_q);

/*
 * March the map along one beam (angle relative to the heading, Q16.16 crad) from the
 * estimate. *usable = 1 and *out filled when the beam is informative, else *usable = 0
 * (out->steps still holds the steps marched). map is read only. NS_ERR_ARG for NULL.
 */
NS_CHECK_RESULT ns_err_t ns_ekf_expected(const ns_ekf_t *ekf, int32_t beam_angle_crad_q,
                                         const ns_map_t *map, ns_ekf_expected_t *out,
                                         uint8_t *usable);

/*
 * One gated scalar update with the measured range (Q16.16 cm) against *exp; *accepted = 1
 * when applied, 0 when the gate rejected it. Charges update_cycles. NS_ERR_ARG for NULL or
 * a zero innovation variance (then P and the pose are unchanged; the Python filter raises).
 */
NS_CHECK_RESULT ns_err_t ns_ekf_update_one(ns_ekf_t *ekf, int32_t measured_q,
                                           const ns_ekf_expected_t *exp, uint8_t *accepted);

/*
 * One tick: predict, then the budgeted beam updates against map (NULL: no map, predict
 * only). ranges_cm_q[0 .. n-1] (Q16.16 cm), hits[0 .. n-1] (0/1), angles_crad_q[0 .. n-1]
 * (Q16.16 crad, relative to the heading) are read only; n <= NS_CFG_MAX_BEAMS (NULL arrays
 * allowed when n == 0). *applied receives the updates applied. NS_ERR_ARG for NULL or n
 * too large (nothing changes), or the update's zero innovation variance.
 */
NS_CHECK_RESULT ns_err_t ns_ekf_step(ns_ekf_t *ekf, int32_t d_left_q, int32_t d_right_q,
                                     int32_t dtheta_crad_q, const int32_t *ranges_cm_q,
                                     const uint8_t *hits, const int32_t *angles_crad_q,
                                     size_t n, const ns_map_t *map, uint32_t *applied);

#endif /* NS_EKF_H */
