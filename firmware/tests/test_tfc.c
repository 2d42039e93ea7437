/* Unit tests of ns_tfc: the frontier search on small hand-made maps, done-after-plans, the
 * safety envelope, separation and cohesion, the neighbour table, and argument checks. The
 * bit-identity with protocol/tfc.py is tests/firmware/test_tfc_differential.py's job. The
 * controller is Q16.16 (ns_tfc_real_t is int32_t): expected reals go through Q(). */
#include <math.h>

#include "ns_test_util.h"

#include "ns_crc.h"
#include "ns_fixed.h"
#include "ns_nbr.h"
#include "ns_tfc.h"
#include "ns_tfc_plan.h"
#include "ns_map_internal.h"

static ns_node_t node;
static uint64_t arena[NS_NODE_STATIC_ARENA_WORDS];
static ns_tfc_t tfc;
static uint64_t tfc_arena[NS_TFC_STATIC_ARENA_WORDS];
static ns_nbr_table_t table;
static int32_t path_xy[2 * 64];

/* A real as Q16.16 (fixed.from_float; test code only) and a command within tol LSB of a real. */
#define Q(v) ((int32_t)lround((v) * 65536.0))
static int near(int32_t got, double want, int32_t tol)
{
    int32_t d = got - Q(want);
    return d <= tol && d >= -tol;
}

/* A fresh node of tx x ty tiles. */
static void fresh_node(uint16_t tx, uint16_t ty)
{
    ns_node_config_t cfg;
    assert_int_equal(ns_node_config_default(&cfg, 1, tx, ty), NS_OK);
    assert_int_equal(ns_node_init(&node, &cfg, arena, sizeof arena), NS_OK);
}

/* Carve every coarse cell with x < cols free: one max-range beam along each fine row. */
static void sweep_free(int32_t cols, int32_t fine_rows)
{
    ns_beam_t beams[NS_CFG_MAX_BEAMS];
    uint8_t out[NS_LIMITS_MAX_FRAME_BYTES];
    ns_pose_t pose = {0, 0, 0};
    size_t len;
    int32_t y = 0;
    while (y < fine_rows) {
        size_t n = 0;
        for (; y < fine_rows && n < NS_CFG_MAX_BEAMS; y++, n++) {
            beams[n].x0 = 0;
            beams[n].y0 = y;
            beams[n].x1 = 2 * cols - 1;
            beams[n].y1 = y;
            beams[n].hit = 0;
        }
        assert_int_equal(ns_node_tick(&node, 0, &pose, beams, n, out, sizeof out, &len), NS_OK);
    }
}

static int8_t cell(uint32_t cx, uint32_t cy)
{
    int8_t c = 99;
    assert_int_equal(ns_map_cell_class(&node.map, cx, cy, &c), NS_OK);
    return c;
}

static void fresh_tfc(void)
{
    ns_tfc_config_t cfg;
    assert_int_equal(ns_tfc_config_default(&cfg), NS_OK);
    assert_int_equal(ns_tfc_init(&tfc, &cfg, tfc_arena, sizeof tfc_arena), NS_OK);
}

static void test_cell_class_accessor(void **state)
{
    int8_t c;
    (void)state;
    fresh_node(3, 1);
    assert_int_equal(cell(0, 0), 0);
    sweep_free(5, 16);
    assert_int_equal(cell(0, 0), -1);
    assert_int_equal(cell(4, 7), -1);
    assert_int_equal(cell(5, 3), 0);
    assert_int_equal(ns_map_cell_class(&node.map, 24, 0, &c), NS_ERR_ARG);
    assert_int_equal(ns_map_cell_class(&node.map, 0, 8, &c), NS_ERR_ARG);
    assert_int_equal(ns_map_cell_class(NULL, 0, 0, &c), NS_ERR_ARG);
    assert_int_equal(ns_map_cell_class(&node.map, 0, 0, NULL), NS_ERR_ARG);
}

/* The planner reads cell classes from its own table (decision 0943): for every byte, a cell of
 * that byte is a frontier beside an unknown cell exactly when nsi_cell_class says free, and a
 * free cell beside it is a frontier exactly when it says unknown. The table holds one class
 * per byte, so these two fix it for all 256 bytes. Both cells sit on a tile edge (the E
 * neighbour in the next tile), inside a tile, and at the map border (no E neighbour). */
static void test_cell_class_table(void **state)
{
    const uint8_t free_b = 0x01u; /* one free count, no occupied evidence */
    const uint32_t w = 2u * NS_TILE_SIDE;
    const uint32_t h = NS_TILE_SIDE;
    static const uint32_t xs[3] = {3u, 7u, 15u};
    unsigned b;
    int k;
    (void)state;
    fresh_node(2, 1);
    assert_int_equal(nsi_cell_class(free_b), 2u);
    for (k = 0; k < 3; k++) {
        uint32_t x = xs[k];
        uint8_t *c = &node.map.coarse[x >> 3][(2u << 3) | (x & 7u)];
        /* East of x: in this tile, in the next one, or off the map (x = 15). */
        uint8_t *e = x + 1u < w ? &node.map.coarse[(x + 1u) >> 3][(2u << 3) | ((x + 1u) & 7u)]
                                : NULL;
        for (b = 0; b < 256u; b++) {
            *c = (uint8_t)b;
            if (e != NULL) {
                *e = 0u;
            }
            /* W, N and S are unknown (a fresh map): E's presence does not matter. */
            assert_int_equal(ns_tfc_is_frontier(&node.map, w, h, x, 2u),
                             nsi_cell_class((uint8_t)b) == 2u);
            *c = free_b;
            if (e != NULL) {
                *e = (uint8_t)b;
            }
            /* The other neighbours (W, N, S) are unknown too unless set: make them free. */
            node.map.coarse[(x - 1u) >> 3][(2u << 3) | ((x - 1u) & 7u)] = free_b;
            node.map.coarse[x >> 3][(1u << 3) | (x & 7u)] = free_b;
            node.map.coarse[x >> 3][(3u << 3) | (x & 7u)] = free_b;
            assert_int_equal(ns_tfc_is_frontier(&node.map, w, h, x, 2u),
                             e != NULL && nsi_cell_class((uint8_t)b) == 0u);
            node.map.coarse[(x - 1u) >> 3][(2u << 3) | ((x - 1u) & 7u)] = 0u;
            node.map.coarse[x >> 3][(1u << 3) | (x & 7u)] = 0u;
            node.map.coarse[x >> 3][(3u << 3) | (x & 7u)] = 0u;
        }
        *c = 0u;
        if (e != NULL) {
            *e = 0u;
        }
    }
}

/* A free block of columns 0..5 in a 24 x 8 map: its frontier is column 5 (the map border is
 * not unknown), so the nearest from (0, 4) is (5, 4), straight east. */
static void test_frontier_search_corridor(void **state)
{
    size_t n = 0;
    int i;
    (void)state;
    fresh_node(3, 1);
    sweep_free(6, 16);
    fresh_tfc();
    assert_int_equal(ns_tfc_plan(&tfc, &node, 0, 4), NS_OK);
    assert_int_equal(tfc.searches, 1);
    assert_true(tfc.has_target);
    assert_int_equal(tfc.target_cx, 5);
    assert_int_equal(tfc.target_cy, 4);
    assert_int_equal(ns_tfc_path(&tfc, path_xy, 64, &n), NS_OK);
    assert_int_equal(n, 5);
    for (i = 0; i < 5; i++) {
        assert_int_equal(path_xy[2 * i], i + 1);
        assert_int_equal(path_xy[2 * i + 1], 4);
    }
    /* A start off the map counts a search and finds nothing. */
    assert_int_equal(ns_tfc_plan(&tfc, &node, -1, 4), NS_OK);
    assert_int_equal(tfc.searches, 2);
    assert_false(tfc.has_target);
    assert_int_equal(tfc.path_len, 0);
    /* A bound of 3 cells stops the search before the frontier: no target, not exhausted. */
    tfc.cfg.bfs_max_cells = 3;
    assert_int_equal(ns_tfc_plan(&tfc, &node, 0, 4), NS_OK);
    assert_false(tfc.has_target);
    assert_int_equal(tfc.empty_plans, 0);
    /* A frontier next to the start: the path is that one cell; the E neighbour comes first. */
    tfc.cfg.bfs_max_cells = 20000;
    assert_int_equal(ns_tfc_plan(&tfc, &node, 4, 0), NS_OK);
    assert_int_equal(tfc.target_cx, 5);
    assert_int_equal(tfc.target_cy, 0);
    assert_int_equal(ns_tfc_path(&tfc, path_xy, 0, &n), NS_ERR_SHORT);
    assert_int_equal(n, 1);
}

/* The search arrays live in the caller's arena (decision 0905): 24 B per tile, an arena for
 * exactly the map searches it as the static one does, a short one is refused at init or when
 * the map outgrows it, and nothing is written past the map's part. */
static void test_search_arena(void **state)
{
    static uint64_t small[(3u * 24u) / 8u + 1u]; /* the 3 x 1 map's 72 B, one guard word */
    ns_tfc_config_t cfg;
    ns_tfc_pose_t pose = {0, 0, 0};
    ns_tfc_real_t v;
    ns_tfc_real_t om;
    size_t n = 0;
    (void)state;
    assert_int_equal(ns_tfc_arena_bytes(3, 1), 72u);
    assert_int_equal(ns_tfc_arena_bytes(25, 25), 15000u);
    assert_int_equal(ns_tfc_arena_bytes(0, 5), 0u);
    assert_int_equal(NS_TFC_ARENA_BYTES(1), 24u);
    assert_int_equal(ns_tfc_config_default(&cfg), NS_OK);
    assert_int_equal(ns_tfc_init(&tfc, &cfg, NULL, 72u), NS_ERR_ARG);
    assert_int_equal(ns_tfc_init(&tfc, &cfg, small, 23u), NS_ERR_ARG);
    small[9] = UINT64_C(0x5a5a5a5a5a5a5a5a);
    assert_int_equal(ns_tfc_init(&tfc, &cfg, small, ns_tfc_arena_bytes(3, 1)), NS_OK);
    assert_int_equal(tfc.search.max_tiles, 3u);
    fresh_node(3, 1);
    sweep_free(6, 16);
    assert_int_equal(ns_tfc_plan(&tfc, &node, 0, 4), NS_OK);
    assert_int_equal(tfc.target_cx, 5);
    assert_int_equal(tfc.target_cy, 4);
    assert_int_equal(ns_tfc_path(&tfc, path_xy, 64, &n), NS_OK);
    assert_int_equal(n, 5);
    assert_true(small[9] == UINT64_C(0x5a5a5a5a5a5a5a5a)); /* the guard word is untouched */
    /* A map of 4 tiles does not fit the 3-tile arena: refused, nothing changes. */
    fresh_node(4, 1);
    assert_int_equal(ns_tfc_plan(&tfc, &node, 0, 4), NS_ERR_ARG);
    assert_int_equal(tfc.searches, 1);
    assert_int_equal(ns_tfc_command(&tfc, &node, 20, &pose, NULL, NULL, NULL, 0, NULL, 0, &v, &om),
                     NS_ERR_ARG);
    assert_int_equal(tfc.searches, 1);
}

/* A fully known 8 x 8 room has no frontier: three exhausted searches of >= 50 cells make the
 * robot stop; with min_known_cells above the room's 64 cells it never does. */
static void test_done_after_plans(void **state)
{
    ns_tfc_real_t v = 1;
    ns_tfc_real_t om = 1;
    ns_tfc_pose_t pose = {Q(0.07), Q(0.07), 0};
    uint32_t t;
    (void)state;
    fresh_node(1, 1);
    sweep_free(8, 16);
    assert_int_equal(cell(7, 7), -1);
    fresh_tfc();
    tfc.cfg.replan_every_ticks = 1;
    for (t = 0; t < 2; t++) {
        assert_int_equal(ns_tfc_command(&tfc, &node, t, &pose, NULL, NULL, NULL, 0, NULL, 0,
                                        &v, &om),
                         NS_OK);
        assert_false(tfc.done);
        assert_int_equal(tfc.empty_plans, t + 1);
    }
    assert_int_equal(ns_tfc_command(&tfc, &node, 2, &pose, NULL, NULL, NULL, 0, NULL, 0, &v, &om),
                     NS_OK);
    assert_true(tfc.done);
    assert_true(v == 0 && om == 0);
    assert_int_equal(tfc.searches, 3);
    /* Done is final: no more searches. */
    assert_int_equal(ns_tfc_command(&tfc, &node, 3, &pose, NULL, NULL, NULL, 0, NULL, 0, &v, &om),
                     NS_OK);
    assert_int_equal(tfc.searches, 3);

    fresh_tfc();
    tfc.cfg.replan_every_ticks = 1;
    tfc.cfg.min_known_cells = 65;
    for (t = 0; t < 6; t++) {
        assert_int_equal(ns_tfc_command(&tfc, &node, t, &pose, NULL, NULL, NULL, 0, NULL, 0,
                                        &v, &om),
                         NS_OK);
    }
    assert_false(tfc.done);
    assert_int_equal(tfc.empty_plans, 0);
}

/* On an unknown map the robot goes ahead (no path): speed falls linearly from safety_slow_m to
 * safety_stop_m of the nearest return within 60 degrees of ahead. */
static void test_safety_envelope(void **state)
{
    ns_tfc_pose_t pose = {Q(0.5), Q(0.5), 0};
    ns_tfc_real_t r;
    uint8_t hit = 1;
    ns_tfc_real_t a = 0;
    ns_tfc_real_t v;
    ns_tfc_real_t om;
    ns_tfc_real_t behind = NS_FX_PI;
    (void)state;
    fresh_node(8, 8);
    fresh_tfc();
    r = Q(0.2);
    assert_int_equal(ns_tfc_command(&tfc, &node, 0, &pose, &r, &hit, &a, 1, NULL, 0, &v, &om),
                     NS_OK);
    assert_true(v == Q(0.08) && om == 0);
    r = Q(0.11); /* outside the repulsion range, inside the envelope */
    assert_int_equal(ns_tfc_command(&tfc, &node, 1, &pose, &r, &hit, &a, 1, NULL, 0, &v, &om),
                     NS_OK);
    assert_true(near(v, 0.08 * (0.11 - 0.045) / (0.12 - 0.045), 2));
    r = Q(0.04);
    assert_int_equal(ns_tfc_command(&tfc, &node, 2, &pose, &r, &hit, &a, 1, NULL, 0, &v, &om),
                     NS_OK);
    assert_true(v == 0);
    hit = 0; /* a beam that did not return does not count */
    assert_int_equal(ns_tfc_command(&tfc, &node, 3, &pose, &r, &hit, &a, 1, NULL, 0, &v, &om),
                     NS_OK);
    assert_true(v == Q(0.08));
    hit = 1; /* a close return behind pushes forward and does not slow the robot */
    assert_int_equal(ns_tfc_command(&tfc, &node, 4, &pose, &r, &hit, &behind, 1, NULL, 0, &v,
                                    &om),
                     NS_OK);
    assert_true(v == Q(0.08) && om == 0);
}

static void test_separation_and_cohesion(void **state)
{
    ns_tfc_pose_t pose = {Q(0.5), Q(0.5), 0};
    ns_tfc_point_t nb;
    ns_tfc_real_t v;
    ns_tfc_real_t om;
    const double pi = 3.141592653589793;
    (void)state;
    fresh_node(8, 8);
    fresh_tfc();
    /* Far to the north (beyond 0.6 of the radio range): pulled at 45 degrees. */
    nb.x_m = Q(0.5);
    nb.y_m = Q(1.4);
    assert_int_equal(ns_tfc_command(&tfc, &node, 0, &pose, NULL, NULL, NULL, 0, &nb, 1, &v, &om),
                     NS_OK);
    assert_true(near(om, 2.5 * pi / 4.0, 4));
    assert_true(near(v, 0.08 * cos(pi / 4.0), 2));
    /* Close enough (0.3 m): no cohesion, straight on. */
    nb.y_m = Q(0.8);
    assert_int_equal(ns_tfc_command(&tfc, &node, 1, &pose, NULL, NULL, NULL, 0, &nb, 1, &v, &om),
                     NS_OK);
    assert_true(v == Q(0.08) && om == 0);
    /* 5 cm ahead: separation (0.58) beats the forward drive (0.5): turn away at full rate. */
    nb.x_m = Q(0.55);
    nb.y_m = Q(0.5);
    assert_int_equal(ns_tfc_command(&tfc, &node, 2, &pose, NULL, NULL, NULL, 0, &nb, 1, &v, &om),
                     NS_OK);
    assert_true(om == Q(2.0) && v == 0); /* error +pi: fixed.wrap_angle keeps PI in [-PI, PI] */
    /* k_neighbours = 0 turns cohesion off. */
    tfc.cfg.k_neighbours = 0;
    nb.x_m = Q(0.5);
    nb.y_m = Q(1.4);
    assert_int_equal(ns_tfc_command(&tfc, &node, 3, &pose, NULL, NULL, NULL, 0, &nb, 1, &v, &om),
                     NS_OK);
    assert_true(v == Q(0.08) && om == 0);
}

static void test_arguments(void **state)
{
    ns_tfc_config_t cfg;
    ns_tfc_pose_t pose = {Q(0.5), Q(0.5), 0};
    ns_tfc_pose_t bad = pose;
    ns_tfc_real_t r = Q(0.1);
    uint8_t hit = 2;
    ns_tfc_real_t a = 0;
    ns_tfc_real_t v;
    ns_tfc_real_t om;
    size_t n;
    ns_tfc_point_t nb = {0, 0};
    (void)state;
    fresh_node(25, 25);
    assert_int_equal(ns_tfc_config_default(NULL), NS_ERR_ARG);
    assert_int_equal(ns_tfc_config_default(&cfg), NS_OK);
    assert_int_equal(ns_tfc_init(NULL, &cfg, tfc_arena, sizeof tfc_arena), NS_ERR_ARG);
    assert_int_equal(ns_tfc_init(&tfc, NULL, tfc_arena, sizeof tfc_arena), NS_ERR_ARG);
    cfg.safety_stop_m = cfg.safety_slow_m;
    assert_int_equal(ns_tfc_init(&tfc, &cfg, tfc_arena, sizeof tfc_arena), NS_ERR_ARG);
    assert_int_equal(ns_tfc_config_default(&cfg), NS_OK);
    cfg.v_max_m_s = 0;
    assert_int_equal(ns_tfc_init(&tfc, &cfg, tfc_arena, sizeof tfc_arena), NS_ERR_ARG);
    assert_int_equal(ns_tfc_config_default(&cfg), NS_OK);
    cfg.k_neighbours = 255;
    assert_int_equal(ns_tfc_init(&tfc, &cfg, tfc_arena, sizeof tfc_arena), NS_ERR_ARG);
    fresh_tfc();
    assert_int_equal(ns_tfc_command(NULL, &node, 0, &pose, NULL, NULL, NULL, 0, NULL, 0, &v, &om),
                     NS_ERR_ARG);
    assert_int_equal(ns_tfc_command(&tfc, NULL, 0, &pose, NULL, NULL, NULL, 0, NULL, 0, &v, &om),
                     NS_ERR_ARG);
    assert_int_equal(ns_tfc_command(&tfc, &node, 0, NULL, NULL, NULL, NULL, 0, NULL, 0, &v, &om),
                     NS_ERR_ARG);
    assert_int_equal(ns_tfc_command(&tfc, &node, 0, &pose, NULL, NULL, NULL, 1, NULL, 0, &v, &om),
                     NS_ERR_ARG);
    assert_int_equal(ns_tfc_command(&tfc, &node, 0, &pose, NULL, NULL, NULL, 0, NULL, 1, &v, &om),
                     NS_ERR_ARG);
    assert_int_equal(ns_tfc_command(&tfc, &node, 0, &pose, NULL, NULL, NULL, 0, NULL, 0, NULL, &om),
                     NS_ERR_ARG);
    assert_int_equal(ns_tfc_command(&tfc, &node, 0, &pose, &r, &hit, &a, 1, NULL, 0, &v, &om),
                     NS_ERR_ARG); /* hit flag 2 */
    hit = 1;
    assert_int_equal(ns_tfc_command(&tfc, &node, 0, &pose, &r, &hit, &a, NS_CFG_MAX_BEAMS + 1,
                                    NULL, 0, &v, &om),
                     NS_ERR_ARG);
    assert_int_equal(ns_tfc_command(&tfc, &node, 0, &pose, NULL, NULL, NULL, 0, &nb,
                                    NS_CFG_TFC_MAX_NEIGHBOURS + 1, &v, &om),
                     NS_ERR_ARG);
    bad.x_m = NS_TFC_COORD_LIMIT_Q;
    assert_int_equal(ns_tfc_command(&tfc, &node, 0, &bad, NULL, NULL, NULL, 0, NULL, 0, &v, &om),
                     NS_ERR_ARG);
    bad.x_m = -NS_TFC_COORD_LIMIT_Q;
    assert_int_equal(ns_tfc_command(&tfc, &node, 0, &bad, NULL, NULL, NULL, 0, NULL, 0, &v, &om),
                     NS_ERR_ARG);
    r = -1;
    assert_int_equal(ns_tfc_command(&tfc, &node, 0, &pose, &r, &hit, &a, 1, NULL, 0, &v, &om),
                     NS_ERR_ARG);
    nb.x_m = INT32_MAX;
    assert_int_equal(ns_tfc_command(&tfc, &node, 0, &pose, NULL, NULL, NULL, 0, &nb, 1, &v, &om),
                     NS_ERR_ARG);
    assert_int_equal(tfc.searches, 0); /* refused calls change nothing */
    /* queue_cells beyond the ring (one expansion needs 4 more entries). */
    assert_int_equal(ns_tfc_config_default(&cfg), NS_OK);
    cfg.queue_cells = NS_CFG_TFC_QUEUE_CELLS - 3u;
    assert_int_equal(ns_tfc_init(&tfc, &cfg, tfc_arena, sizeof tfc_arena), NS_ERR_ARG);
    cfg.queue_cells = NS_CFG_TFC_QUEUE_CELLS - 4u;
    assert_int_equal(ns_tfc_init(&tfc, &cfg, tfc_arena, sizeof tfc_arena), NS_OK);
    cfg.cell_budget = 0;
    assert_int_equal(ns_tfc_init(&tfc, &cfg, tfc_arena, sizeof tfc_arena), NS_ERR_ARG);
    assert_int_equal(ns_tfc_plan(NULL, &node, 0, 0), NS_ERR_ARG);
    assert_int_equal(ns_tfc_path(NULL, path_xy, 1, &n), NS_ERR_ARG);
    assert_int_equal(ns_tfc_path(&tfc, NULL, 1, &n), NS_ERR_ARG);
    assert_int_equal(ns_tfc_path(&tfc, path_xy, 1, NULL), NS_ERR_ARG);
    assert_int_equal(ns_tfc_hypot(3, 4, NULL), NS_ERR_ARG);
    assert_int_equal(ns_tfc_atan2(3, 4, NULL), NS_ERR_ARG);
    assert_true(ns_tfc_search_bytes() > 0u);
    assert_int_equal(ns_tfc_scratch_bytes(NULL), NS_ERR_ARG);
    assert_int_equal(ns_tfc_scratch_bytes(&n), NS_OK);
    assert_true(n > 0u);
}

/* The corridor of test_frontier_search_corridor searched with a budget of 1 unit a tick: the
 * search spreads over ticks (the robot meanwhile has no path: it goes ahead), ends with the
 * target and path of the whole search after the same work, and a queue of 5 cells ends a
 * pass early (not exhausted, so no empty plan counts). */
static void test_budgeted_search(void **state)
{
    ns_tfc_pose_t pose = {Q(0.01), Q(0.09), 0}; /* cell (0, 4) */
    ns_tfc_real_t v;
    ns_tfc_real_t om;
    uint64_t whole;
    uint32_t t = 0;
    size_t n = 0;
    (void)state;
    fresh_node(3, 1);
    sweep_free(6, 16);
    fresh_tfc();
    assert_int_equal(ns_tfc_plan(&tfc, &node, 0, 4), NS_OK);
    whole = tfc.search_cells;
    assert_true(whole > 5u);
    fresh_tfc();
    tfc.cfg.cell_budget = 1;
    tfc.cfg.replan_every_ticks = 1000000;
    do {
        assert_int_equal(ns_tfc_command(&tfc, &node, t, &pose, NULL, NULL, NULL, 0, NULL, 0,
                                        &v, &om),
                         NS_OK);
        assert_true(tfc.search_cells <= (uint64_t)t + 1u); /* never more than the budget */
        if (tfc.search.active) {
            assert_false(tfc.has_target);
        }
        t++;
    } while (tfc.search.active && t < 1000u);
    assert_false(tfc.search.active);
    assert_int_equal(tfc.searches, 1);
    assert_int_equal(tfc.search_cells, whole);
    assert_true(tfc.has_target);
    assert_int_equal(tfc.target_cx, 5);
    assert_int_equal(tfc.target_cy, 4);
    assert_int_equal(ns_tfc_path(&tfc, path_xy, 64, &n), NS_OK);
    assert_true(n >= 1u && n <= 5u); /* the cells the robot already reached were dropped */
    /* A 5-cell queue on the known 8 x 8 room: the passes end full, not exhausted. */
    fresh_node(1, 1);
    sweep_free(8, 16);
    fresh_tfc();
    tfc.cfg.queue_cells = 5;
    assert_int_equal(ns_tfc_plan(&tfc, &node, 3, 3), NS_OK);
    assert_false(tfc.has_target);
    assert_int_equal(tfc.empty_plans, 0);
    tfc.cfg.queue_cells = 1024;
    assert_int_equal(ns_tfc_plan(&tfc, &node, 3, 3), NS_OK);
    assert_int_equal(tfc.empty_plans, 1);
}

static void test_neighbour_table(void **state)
{
    ns_nbr_pos_t out[4];
    size_t n = 0;
    /* v2 header: control, sender 9 (u16), seq, x 16, y -16, heading 7, count 0, CRC */
    uint8_t frame[13] = {0x20, 9, 0, 0, 0, 0x10, 0x00, 0xF0, 0xFF, 7, 0, 0, 0};
    uint16_t crc;
    (void)state;
    assert_int_equal(ns_nbr_init(&table, 3, 0), NS_ERR_ARG);
    assert_int_equal(ns_nbr_init(&table, 3, 100), NS_OK);
    assert_int_equal(ns_nbr_note(&table, 5, 10, 20, 1, 1000), NS_OK);
    assert_int_equal(ns_nbr_note(&table, 2, -1, -2, 1, 1050), NS_OK);
    assert_int_equal(ns_nbr_note(&table, 3, 7, 7, 7, 1050), NS_OK); /* our own: ignored */
    assert_int_equal(ns_nbr_positions(&table, 1100, out, 4, &n), NS_OK);
    assert_int_equal(n, 2);
    assert_int_equal(out[0].id, 2); /* id order */
    assert_int_equal(out[1].id, 5);
    assert_int_equal(out[1].x_cm, 10);
    assert_int_equal(ns_nbr_positions(&table, 1101, out, 4, &n), NS_OK); /* 5 aged out */
    assert_int_equal(n, 1);
    assert_int_equal(ns_nbr_positions(&table, 1100, out, 1, &n), NS_ERR_SHORT);
    assert_int_equal(n, 2);
    assert_int_equal(ns_crc16(frame, 11, &crc), NS_OK);
    frame[11] = (uint8_t)(crc & 0xFFu);
    frame[12] = (uint8_t)(crc >> 8);
    assert_int_equal(ns_nbr_note_frame(&table, frame, 13, 2000), NS_OK);
    assert_int_equal(ns_nbr_positions(&table, 2000, out, 4, &n), NS_OK);
    assert_int_equal(n, 1);
    assert_int_equal(out[0].id, 9);
    assert_int_equal(out[0].x_cm, 16);
    assert_int_equal(out[0].y_cm, -16);
    frame[5] ^= 1u;
    assert_int_equal(ns_nbr_note_frame(&table, frame, 13, 2000), NS_ERR_CRC);
    assert_int_equal(ns_nbr_note_frame(&table, frame, 12, 2000), NS_ERR_SHORT);
    assert_int_equal(ns_nbr_note_frame(&table, NULL, 13, 2000), NS_ERR_ARG);
    assert_int_equal(ns_nbr_note_frame(NULL, frame, 13, 2000), NS_ERR_ARG);
    assert_int_equal(ns_nbr_positions(&table, 0, NULL, 1, &n), NS_ERR_ARG);
}

static void test_neighbour_table_replacement(void **state)
{
    /* More senders than NS_CFG_TFC_MAX_NEIGHBOURS: a full table replaces the entry heard
     * longest ago, ties to the largest id (NeighbourTable.note, decision 0812). */
    static ns_nbr_pos_t all[NS_CFG_TFC_MAX_NEIGHBOURS];
    size_t n = 0;
    uint32_t i;
    (void)state;
    assert_int_equal(ns_nbr_init(&table, 0, 1000000), NS_OK);
    for (i = 0; i < NS_CFG_TFC_MAX_NEIGHBOURS; i++) {
        /* ids 1000.. in descending order of arrival time: id 1000 + i heard at 10 + i / 2 */
        assert_int_equal(ns_nbr_note(&table, (uint16_t)(1000u + i), 1, 2, 3, 10u + i / 2u),
                         NS_OK);
    }
    assert_int_equal(table.n, NS_CFG_TFC_MAX_NEIGHBOURS);
    /* ids 1000 and 1001 were both heard at 10: the larger one goes first */
    assert_int_equal(ns_nbr_note(&table, 70, 5, 5, 5, 50000), NS_OK);
    assert_int_equal(ns_nbr_positions(&table, 50000, all, NS_CFG_TFC_MAX_NEIGHBOURS, &n), NS_OK);
    assert_int_equal(n, NS_CFG_TFC_MAX_NEIGHBOURS);
    assert_int_equal(all[0].id, 70);
    assert_int_equal(all[1].id, 1000);
    assert_int_equal(all[2].id, 1002);
    /* a known sender is updated in place, nothing replaced */
    assert_int_equal(ns_nbr_note(&table, 1000, 9, 9, 9, 50001), NS_OK);
    assert_int_equal(ns_nbr_positions(&table, 50001, all, NS_CFG_TFC_MAX_NEIGHBOURS, &n), NS_OK);
    assert_int_equal(all[1].id, 1000);
    assert_int_equal(all[1].x_cm, 9);
    /* next victim: 1002 and 1003 (heard at 11) -> 1003 */
    assert_int_equal(ns_nbr_note(&table, 65534, 1, 1, 1, 50002), NS_OK);
    assert_int_equal(ns_nbr_positions(&table, 50002, all, NS_CFG_TFC_MAX_NEIGHBOURS, &n), NS_OK);
    assert_int_equal(all[2].id, 1002);
    assert_int_equal(all[3].id, 1004);
    assert_int_equal(all[n - 1u].id, 65534);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_cell_class_accessor),
        cmocka_unit_test(test_cell_class_table),
        cmocka_unit_test(test_frontier_search_corridor),
        cmocka_unit_test(test_search_arena),
        cmocka_unit_test(test_done_after_plans),
        cmocka_unit_test(test_safety_envelope),
        cmocka_unit_test(test_separation_and_cohesion),
        cmocka_unit_test(test_arguments),
        cmocka_unit_test(test_budgeted_search),
        cmocka_unit_test(test_neighbour_table),
        cmocka_unit_test(test_neighbour_table_replacement),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
