/* The BA-EKF and the fused robot against values recorded from netsim_protocol.ekf.FixedEkf: a 3 x 3
 * tile room (border occupied, inside free), default EkfConfig, 16 beams; predict, one march,
 * then three budgeted steps (the second and third apply an update). Plus the API's errors. */
#include "ns_test_util.h"

#include "ns_ekf.h"
#include "ns_robot.h"

#define N 16
#define HALF_ONE (NS_FX_ONE / 2)

static ns_map_t map;
static ns_node_t node;
static uint64_t map_arena[(NS_MAP_ARENA_BYTES(NS_CFG_MAX_TILES) / 8u)];
static uint64_t node_arena[NS_NODE_STATIC_ARENA_WORDS];

/* EkfConfig() converted by netsim.cstack.robot.ekf_config_q (max_range 30 cm);
 * tests/firmware/test_ekf_defaults.py holds ns_ekf_config_default to that conversion. */
static void default_cfg(ns_ekf_config_t *c)
{
    c->odom_frac2_q = 29;
    c->odom_floor_q = 26;
    c->gyro_var_q = 7;
    c->range_var_q = 262144;
    c->max_range_q = 1966080;
    c->cell_q = 131072;
    c->surface_q = 65536;
    c->floor_xy_q = 21845;
    c->floor_th_q = 16384;
    c->follow_q = 4096; /* map_follow 1/16: the map-consider filter (decision 0930) */
    c->odom_scale_q = NS_FX_ONE; /* odom_bias_frac 0 (decision 0957) */
    c->bias_var_q = 0;           /* no gyro-bias consider parameter (decision 0956) */
    c->bias_walk_q = 0;
    c->k_max = 4;
    c->cycle_budget = 6000;
    c->cost.predict_cycles = 350;
    c->cost.march_setup_cycles = 400;
    c->cost.march_step_cycles = 25;
    c->cost.update_cycles = 420;
    c->cost.consider_predict_cycles = 250;
    c->cost.consider_update_cycles = 200;
}

/* The seed's filter with the surface offset (1.5 cells) and gyro variance (0.1 crad^2) these
 * values were recorded with (EkfConfig(map_follow=0, surface_offset_cells=1.5,
 * gyro_var_crad2=0.1)). */
static void seed_cfg(ns_ekf_config_t *c)
{
    default_cfg(c);
    c->gyro_var_q = 6554;
    c->surface_q = 196608;
    c->follow_q = 0;
}

static const int32_t ANGLES[N] = {0,        2573593,  5147185,  7720778,  10294371, 12867964,
                                  15441556, 18015149, 20588742, 23162334, 25735927, 28309520,
                                  30883112, 33456705, 36030298, 38603891};

static const int32_t RANGES[3][N] = {
    {1730174, 2147870, 2171263, 1942081, 2030174, 2621440, 1927271, 1724399, 1802378, 2621440,
     1605939, 1437717, 1502378, 1863540, 1849931, 1655399},
    {1699576, 2120637, 2148008, 1929387, 2024896, 2621440, 1956096, 1757435, 1844224, 2621440,
     1610540, 1447815, 1518904, 1893963, 1802450, 1619769},
    {1706089, 2140415, 2124361, 1916511, 2019635, 2621440, 1945573, 1755557, 1849809, 2176489,
     1615381, 1458393, 1536261, 1926118, 1794179, 1619345},
};

static void room(ns_map_t *m)
{
    uint32_t cx;
    uint32_t cy;
    assert_int_equal(ns_map_init(m, 3, 3, map_arena, sizeof map_arena), NS_OK);
    for (cy = 0; cy < 24; cy++) {
        for (cx = 0; cx < 24; cx++) {
            int border = cx == 0 || cy == 0 || cx == 23 || cy == 23;
            m->coarse[(cy / 8) * 3 + cx / 8][(cy % 8) * 8 + cx % 8] = border ? 0x20 : 0x01;
        }
    }
}

static void assert_p(const ns_ekf_t *e, const int32_t want[3][3])
{
    int i;
    int j;
    for (i = 0; i < 3; i++) {
        for (j = 0; j < 3; j++) {
            assert_int_equal(e->p[i][j], want[i][j]);
        }
    }
}

static void test_predict_march_steps_recorded(void **state)
{
    static const int32_t p_pred[3][3] = {{262176, 9, -108}, {9, 262149, 344}, {-108, 344, 72090}};
    static const int32_t p_final[3][3] = {
        {95814, -706, 10833}, {-706, 118092, -6043}, {10833, -6043, 90570}};
    static const uint32_t applied_want[3] = {0, 1, 1};
    static const int64_t credit_want[3] = {300, 130, 10};
    static const uint64_t cycles_want[3] = {6050, 12220, 18340};
    ns_ekf_config_t cfg;
    ns_ekf_t e;
    ns_ekf_expected_t ex;
    uint8_t usable = 0;
    uint8_t hits[N];
    int k;
    (void)state;
    room(&map);
    seed_cfg(&cfg); /* the seed's filter, whose results these are */
    memset(hits, 1, sizeof hits);
    /* FixedEkf(EkfConfig(map_follow=0), 24.0, 20.0, 0.3, sd_xy_cm=2.0) */
    assert_int_equal(ns_ekf_init(&e, &cfg, 1572864, 1310720, 1966080, 262144, 65536), NS_OK);
    assert_int_equal(ns_ekf_predict(&e, 32768, 39322, 65536), NS_OK);
    assert_int_equal(e.x_q, 1607245);
    assert_int_equal(e.y_q, 1321544);
    assert_int_equal(e.th_q, 2031616);
    assert_p(&e, p_pred);
    assert_int_equal(ns_ekf_expected(&e, ANGLES[3], &map, &ex, &usable), NS_OK);
    assert_int_equal(usable, 1);
    assert_int_equal(ex.range_q, 1896206);
    assert_int_equal(ex.h[0], 0);
    assert_int_equal(ex.h[1], -65761);
    assert_int_equal(ex.h[2], -1572);
    assert_int_equal(ex.steps, 14);
    for (k = 0; k < 3; k++) {
        uint32_t applied = 99;
        assert_int_equal(ns_ekf_step(&e, 32768, 39322, 65536, RANGES[k], hits, ANGLES, N, &map,
                                     &applied),
                         NS_OK);
        assert_int_equal(applied, applied_want[k]);
        assert_true(e.credit == credit_want[k]);
        assert_true(e.cycles_used == cycles_want[k]);
    }
    assert_int_equal(e.x_q, 1674655);
    assert_int_equal(e.y_q, 1321900);
    assert_int_equal(e.th_q, 2228806);
    assert_p(&e, p_final);
    assert_int_equal(e.updates_applied, 2);
    assert_int_equal(e.updates_rejected, 0);
}

static void test_api_errors(void **state)
{
    ns_ekf_config_t cfg;
    ns_ekf_t e;
    ns_ekf_expected_t ex;
    uint8_t flag = 0;
    uint32_t applied = 0;
    int32_t r[NS_CFG_MAX_BEAMS + 1] = {0};
    uint8_t h[NS_CFG_MAX_BEAMS + 1] = {0};
    int bad;
    (void)state;
    default_cfg(&cfg);
    assert_int_equal(ns_ekf_init(NULL, &cfg, 0, 0, 0, 1, 1), NS_ERR_ARG);
    assert_int_equal(ns_ekf_init(&e, NULL, 0, 0, 0, 1, 1), NS_ERR_ARG);
    cfg.k_max = NS_CFG_EKF_MAX_UPDATES + 1;
    assert_int_equal(ns_ekf_init(&e, &cfg, 0, 0, 0, 1, 1), NS_ERR_ARG);
    default_cfg(&cfg);
    cfg.cycle_budget = -1;
    assert_int_equal(ns_ekf_init(&e, &cfg, 0, 0, 0, 1, 1), NS_ERR_ARG);
    default_cfg(&cfg);
    cfg.cell_q = 0;
    assert_int_equal(ns_ekf_init(&e, &cfg, 0, 0, 0, 1, 1), NS_ERR_ARG);
    /* decisions 0956, 0957: a scale outside 1/2 .. 1, a negative bias variance or walk */
    for (bad = 0; bad < 4; bad++) {
        default_cfg(&cfg);
        cfg.odom_scale_q = bad == 0 ? NS_FX_ONE + 1 : (bad == 1 ? HALF_ONE - 1 : NS_FX_ONE);
        cfg.bias_var_q = bad == 2 ? -1 : 0;
        cfg.bias_walk_q = bad == 3 ? -1 : 0;
        assert_int_equal(ns_ekf_init(&e, &cfg, 0, 0, 0, 1, 1), NS_ERR_ARG);
    }
    /* decision 0982: heading_consider is a flag */
    default_cfg(&cfg);
    cfg.heading_consider = 2;
    assert_int_equal(ns_ekf_init(&e, &cfg, 0, 0, 0, 1, 1), NS_ERR_ARG);
    cfg.heading_consider = 1;
    assert_int_equal(ns_ekf_init(&e, &cfg, 0, 0, 0, 1, 1), NS_OK);
    default_cfg(&cfg);
    assert_int_equal(ns_ekf_init(&e, &cfg, 0, 0, 0, 1, 1), NS_OK);
    assert_int_equal(ns_ekf_predict(NULL, 0, 0, 0), NS_ERR_ARG);
    assert_int_equal(ns_ekf_step(&e, 0, 0, 0, r, h, r, NS_CFG_MAX_BEAMS + 1, NULL, &applied),
                     NS_ERR_ARG);
    assert_int_equal(ns_ekf_step(&e, 0, 0, 0, NULL, h, r, 1, NULL, &applied), NS_ERR_ARG);
    assert_int_equal(ns_ekf_step(&e, 0, 0, 0, r, h, r, 1, NULL, NULL), NS_ERR_ARG);
    assert_true(e.cycles_used == 0); /* refused: nothing changed */
    assert_int_equal(ns_ekf_expected(&e, 0, NULL, &ex, &flag), NS_ERR_ARG);
    assert_int_equal(ns_ekf_update_one(&e, 0, NULL, &flag), NS_ERR_ARG);
    /* A zero innovation variance: FixedEkf raises; C reports it and changes no estimate. */
    cfg.range_var_q = 0;
    assert_int_equal(ns_ekf_init(&e, &cfg, 5, 6, 7, 0, 0), NS_OK);
    ex.range_q = 0;
    ex.h[0] = ex.h[1] = ex.h[2] = 0;
    assert_int_equal(ns_ekf_update_one(&e, NS_FX_ONE, &ex, &flag), NS_ERR_ARG);
    assert_int_equal(e.x_q, 5);
}

static void test_robot_errors_and_tick(void **state)
{
    static ns_robot_t robot;
    static uint64_t tfc_arena[(9u * 24u) / 8u]; /* the 3 x 3 map's search arrays */
    ns_robot_config_t rc;
    ns_ekf_config_t cfg;
    ns_tfc_config_t tc;
    ns_node_config_t nc;
    int32_t cm[N];
    int32_t mm[N];
    ns_tfc_real_t m[N]; /* Q16.16 metres */
    uint8_t hits[N];
    uint8_t out[NS_CFG_MAX_FRAME_BYTES];
    size_t len = 0;
    ns_tfc_real_t v = 1;
    ns_tfc_real_t w = 1;
    int k;
    (void)state;
    memset(&rc, 0, sizeof rc);
    rc.n_beams = N;
    rc.max_range_mm = 300;
    rc.envelope_cm = 5;
    rc.calibration_ticks = 1;
    rc.nbr_max_age_ms = 2000;
    for (k = 0; k < N; k++) {
        rc.ekf_angles_crad_q[k] = ANGLES[k];
        rc.sense_angles_crad_q[k] = ANGLES[k];
        rc.tfc_angles_rad[k] = ns_fx_div_int(ANGLES[k], 100u); /* crad -> rad, Q16.16 */
        cm[k] = 20 * NS_FX_ONE;
        mm[k] = 200;
        m[k] = 13107; /* 0.2 m */
        hits[k] = (uint8_t)(k & 1);
    }
    default_cfg(&cfg);
    assert_int_equal(ns_tfc_config_default(&tc), NS_OK);
    assert_int_equal(ns_node_config_default(&nc, 4, 3, 3), NS_OK);
    assert_int_equal(ns_node_init(&node, &nc, node_arena, sizeof node_arena), NS_OK);
    assert_int_equal(ns_robot_init(&robot, &rc, &cfg, &tc, NULL, tfc_arena, sizeof tfc_arena, 0,
                                   0, 0, 1, 1),
                     NS_ERR_ARG);
    assert_int_equal(ns_robot_init(&robot, &rc, &cfg, NULL, &node, tfc_arena, sizeof tfc_arena, 0,
                                   0, 0, 1, 1),
                     NS_ERR_ARG);
    /* The controller's arena must cover the node's 3 x 3 map (ns_robot_arena_bytes). */
    assert_int_equal(ns_robot_arena_bytes(3, 3), sizeof tfc_arena);
    assert_int_equal(ns_robot_init(&robot, &rc, &cfg, &tc, &node, NULL, sizeof tfc_arena, 0, 0,
                                   0, 1, 1),
                     NS_ERR_ARG);
    assert_int_equal(ns_robot_init(&robot, &rc, &cfg, &tc, &node, tfc_arena,
                                   sizeof tfc_arena - 8u, 0, 0, 0, 1, 1),
                     NS_ERR_ARG);
    rc.n_beams = 0;
    assert_int_equal(ns_robot_init(&robot, &rc, &cfg, &tc, &node, tfc_arena, sizeof tfc_arena, 0,
                                   0, 0, 1, 1),
                     NS_ERR_ARG);
    rc.n_beams = N;
    assert_int_equal(ns_robot_init(&robot, &rc, &cfg, &tc, &node, tfc_arena, sizeof tfc_arena,
                                   1572864, 1310720, 0, 1, 1),
                     NS_OK);
    assert_int_equal(ns_robot_tick(&robot, 0, 0, 0, 0, cm, NULL, m, hits, NULL, out, sizeof out,
                                   &len, &v, &w),
                     NS_ERR_ARG);
    assert_int_equal(ns_robot_tick(&robot, 0, 0, 0, 0, cm, mm, NULL, hits, NULL, out, sizeof out,
                                   &len, &v, &w),
                     NS_ERR_ARG);
    assert_int_equal(
        ns_robot_tick(&robot, 0, 0, 0, 0, cm, mm, m, hits, NULL, out, 10, &len, &v, &w),
        NS_ERR_SHORT);
    assert_int_equal(robot.tick, 0);
    assert_int_equal(ns_robot_tick(&robot, 0, 0, 0, 0, cm, mm, m, hits, NULL, out, sizeof out,
                                   &len, &v, &w),
                     NS_OK);
    assert_true(v == 0 && w == 0); /* calibrating: holding still */
    assert_true(len > 0);
    assert_int_equal(robot.tick, 1);
    assert_int_equal(robot.n_beams_out, N);
    assert_int_equal(robot.header_pose.x_cm, 24);
    assert_int_equal(robot.header_pose.y_cm, 20);
    assert_int_equal(ns_robot_on_packet(NULL, out, len, 0), NS_ERR_ARG);
    assert_int_equal(ns_robot_on_packet(&robot, out, len - 1, 0) == NS_OK, 0);
    assert_int_equal(ns_robot_on_packet(&robot, out, len, 0), NS_OK); /* own: not a neighbour */
    assert_int_equal(ns_robot_tick(&robot, 50, 0, 0, 0, cm, mm, m, hits, NULL, out, sizeof out,
                                   &len, &v, &w),
                     NS_OK);
    assert_int_equal(robot.n_neighbours, 0);
}

/* ns_ekf_config_default is EkfConfig() as Python converts it (default_cfg's recorded values). */
static void test_config_default(void **state)
{
    ns_ekf_config_t want;
    ns_ekf_config_t got;
    (void)state;
    memset(&want, 0, sizeof want);
    default_cfg(&want);
    assert_int_equal(ns_ekf_config_default(&got, want.max_range_q), NS_OK);
    assert_memory_equal(&got, &want, sizeof want);
    assert_int_equal(ns_ekf_config_default(NULL, 1), NS_ERR_ARG);
    assert_int_equal(ns_ekf_config_default(&got, 0), NS_ERR_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_predict_march_steps_recorded),
        cmocka_unit_test(test_api_errors),
        cmocka_unit_test(test_robot_errors_and_tick),
        cmocka_unit_test(test_config_default),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
