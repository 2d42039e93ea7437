#include "ns_test_util.h"

#include "ns_port_host.h"

static ns_node_t nodes[3];
static uint64_t arenas[3][NS_NODE_STATIC_ARENA_WORDS];
static ns_host_port_t ports[3];

static void test_config_bounds(void **state)
{
    ns_node_config_t cfg;
    (void)state;
    assert_int_equal(ns_node_config_default(&cfg, 1, 25, 25), NS_OK);
    assert_int_equal(ns_node_init(&nodes[0], &cfg, arenas[0], sizeof arenas[0]), NS_OK);
    cfg.robot_id = NS_SENDER_ID_RESERVED;
    assert_int_equal(ns_node_init(&nodes[0], &cfg, arenas[0], sizeof arenas[0]), NS_ERR_ARG);
    cfg.robot_id = NS_SENDER_ID_MAX;
    assert_int_equal(ns_node_init(&nodes[0], &cfg, arenas[0], sizeof arenas[0]), NS_OK);
    cfg.robot_id = 1;
    cfg.budget_bytes = NS_LIMITS_BUDGET_MIN_BYTES - 1;
    assert_int_equal(ns_node_init(&nodes[0], &cfg, arenas[0], sizeof arenas[0]), NS_ERR_ARG);
    cfg.budget_bytes = 110;
    cfg.tiles_x = 26;
    assert_int_equal(ns_node_init(&nodes[0], &cfg, arenas[0], sizeof arenas[0]), NS_ERR_ARG);
    cfg.tiles_x = 25;
    cfg.mapper = 5;
    assert_int_equal(ns_node_init(&nodes[0], &cfg, arenas[0], sizeof arenas[0]), NS_ERR_ARG);
    cfg.mapper = NS_MAPPER_ATOP;
    cfg.refresh_every_ticks = 0;
    assert_int_equal(ns_node_init(&nodes[0], &cfg, arenas[0], sizeof arenas[0]), NS_ERR_ARG);
    assert_int_equal(ns_node_init(NULL, &cfg, arenas[0], sizeof arenas[0]), NS_ERR_ARG);
    assert_int_equal(ns_node_on_packet(NULL, NULL, 0, 0), NS_ERR_ARG);
}

/* A node whose arena is exactly what its map needs (the simulator's per-robot sizing): a
 * short or missing arena is refused, and ticks and merges stay inside it (guard words after it
 * keep their pattern; ASan would also see a write beyond a heap arena). */
static void test_arena_sized_by_the_map(void **state)
{
    enum { TX = 5, TY = 3, GUARD_WORDS = 64 };
    static uint64_t buf[2][NS_NODE_ARENA_BYTES(TX * TY) / 8u + GUARD_WORDS];
    const size_t words = NS_NODE_ARENA_BYTES(TX * TY) / 8u;
    ns_node_config_t cfg;
    uint8_t out[NS_LIMITS_MAX_FRAME_BYTES];
    size_t len = 0;
    ns_pose_t pose = {40, 30, 0};
    ns_beam_t beams[16];
    uint32_t s = 3;
    size_t i;
    int k;
    (void)state;
    assert_int_equal(ns_node_arena_bytes(TX, TY), NS_NODE_ARENA_BYTES(TX * TY));
    assert_int_equal(ns_node_arena_bytes(TX, TY),
                     ns_map_arena_bytes(TX * TY) + ns_mapper_arena_bytes(TX * TY));
    assert_int_equal(ns_node_arena_bytes(0, 1), 0);
    assert_int_equal(ns_node_arena_bytes(NS_CFG_MAX_TILES, 2), 0);
    assert_true(ns_node_arena_bytes(TX, TY) < sizeof arenas[0]);
    for (i = 0; i < sizeof buf / sizeof buf[0][0]; i++) {
        buf[i / (sizeof buf[0] / 8u)][i % (sizeof buf[0] / 8u)] = 0xA5A5A5A5A5A5A5A5u;
    }
    assert_int_equal(ns_node_config_default(&cfg, 1, TX, TY), NS_OK);
    assert_int_equal(ns_node_init(&nodes[0], &cfg, NULL, 8u * words), NS_ERR_ARG);
    assert_int_equal(ns_node_init(&nodes[0], &cfg, buf[0], 8u * words - 1u), NS_ERR_ARG);
    assert_int_equal(ns_node_init(&nodes[0], &cfg, buf[0], 8u * words), NS_OK);
    assert_int_equal(ns_node_config_default(&cfg, 2, TX, TY), NS_OK);
    assert_int_equal(ns_node_init(&nodes[1], &cfg, buf[1], 8u * words), NS_OK);
    for (k = 0; k < 200; k++) {
        nst_beams(&s, beams, 16, TX * 16, TY * 16);
        assert_int_equal(ns_node_tick(&nodes[k & 1], 0, &pose, beams, 16, out, sizeof out, &len),
                         NS_OK);
        assert_int_equal(ns_node_on_packet(&nodes[(k & 1) ^ 1], out, len, 0), NS_OK);
    }
    assert_true(nodes[0].map.n_stored > 0u); /* refinement ran: every per-tile array was used */
    for (i = 0; i < GUARD_WORDS; i++) {
        assert_true(buf[0][words + i] == 0xA5A5A5A5A5A5A5A5u);
        assert_true(buf[1][words + i] == 0xA5A5A5A5A5A5A5A5u);
    }
    /* A mapper initialised for another tile count is refused, not overrun. */
    {
        static ns_map_t small_map;
        static uint64_t small_arena[NS_MAP_ARENA_BYTES(4) / 8u];
        assert_int_equal(ns_map_init(&small_map, 2, 2, small_arena, sizeof small_arena), NS_OK);
        assert_int_equal(ns_mapper_tick(&small_map, &nodes[0].mapper, NS_MAPPER_ATOP, beams, 16),
                         NS_ERR_ARG);
    }
}

static void test_every_tick_sends_one_frame_within_budget(void **state)
{
    ns_node_config_t cfg;
    uint8_t out[NS_LIMITS_MAX_FRAME_BYTES];
    size_t len = 0;
    ns_pose_t pose = {-5, 7, 255};
    ns_beam_t beams[16];
    uint32_t s = 11;
    int k;
    (void)state;
    assert_int_equal(ns_node_config_default(&cfg, 1, 25, 25), NS_OK);
    assert_int_equal(ns_node_init(&nodes[0], &cfg, arenas[0], sizeof arenas[0]), NS_OK);
    assert_int_equal(ns_node_tick(&nodes[0], 0, &pose, NULL, 0, out, sizeof out, &len), NS_OK);
    assert_int_equal(len, NS_HEADER_BYTES + NS_CRC_BYTES); /* a pose beacon */
    for (k = 1; k < 100; k++) {
        ns_header_t h;
        nst_beams(&s, beams, 16, 400, 400);
        assert_int_equal(ns_node_tick(&nodes[0], 0, &pose, beams, 16, out, sizeof out, &len),
                         NS_OK);
        assert_true(len <= cfg.budget_bytes);
        assert_int_equal(ns_decode_check(out, len, &h), NS_OK);
        assert_int_equal(h.seq, k);
        assert_int_equal(h.pose_x_cm, -5);
    }
    assert_int_equal(ns_node_tick(&nodes[0], 0, &pose, beams, 16, out, 100, &len), NS_ERR_SHORT);
    pose.x_cm = 40000;
    assert_int_equal(ns_node_tick(&nodes[0], 0, &pose, beams, 16, out, sizeof out, &len),
                     NS_ERR_ARG);
}

/* The settle switch: a node that does not observe ignores its beams but still sends and merges. */
static void test_not_observing_keeps_sending_and_merging(void **state)
{
    ns_node_config_t cfg;
    uint8_t out[NS_LIMITS_MAX_FRAME_BYTES];
    size_t len = 0;
    ns_pose_t pose = {10, 10, 0};
    ns_beam_t beams[16];
    uint32_t s = 5;
    int k;
    (void)state;
    assert_int_equal(ns_node_config_default(&cfg, 1, 25, 25), NS_OK);
    assert_int_equal(ns_node_init(&nodes[0], &cfg, arenas[0], sizeof arenas[0]), NS_OK);
    assert_int_equal(nodes[0].observing, 1);
    cfg.robot_id = 2;
    assert_int_equal(ns_node_init(&nodes[1], &cfg, arenas[1], sizeof arenas[1]), NS_OK);
    cfg.robot_id = 3;
    assert_int_equal(ns_node_init(&nodes[2], &cfg, arenas[2], sizeof arenas[2]), NS_OK); /* an empty map to compare with */
    assert_int_equal(ns_node_set_observing(NULL, 0), NS_ERR_ARG);
    assert_int_equal(ns_node_set_observing(&nodes[1], 0), NS_OK);
    for (k = 0; k < 40; k++) {
        nst_beams(&s, beams, 16, 400, 400);
        /* robot 2 sees beams but must not map them: it stays empty and sends pose beacons */
        assert_int_equal(ns_node_tick(&nodes[1], 0, &pose, beams, 16, out, sizeof out, &len),
                         NS_OK);
        assert_int_equal(len, NS_HEADER_BYTES + NS_CRC_BYTES);
        assert_true(nst_same_state(&nodes[1], &nodes[2]));
    }
    for (k = 0; k < 40; k++) {
        size_t sent = 0;
        nst_beams(&s, beams, 16, 400, 400);
        assert_int_equal(ns_node_tick(&nodes[0], 0, &pose, beams, 16, out, sizeof out, &len),
                         NS_OK);
        /* robot 2 still merges (robot 3, which never ticks, merges the same frames) */
        assert_int_equal(ns_node_on_packet(&nodes[1], out, len, 0), NS_OK);
        assert_int_equal(ns_node_on_packet(&nodes[2], out, len, 0), NS_OK);
        nst_beams(&s, beams, 16, 400, 400);
        assert_int_equal(ns_node_tick(&nodes[1], 0, &pose, beams, 16, out, sizeof out, &sent),
                         NS_OK);
        assert_true(nst_same_state(&nodes[1], &nodes[2])); /* its own beams changed nothing */
        if (k == 0) {
            assert_true(sent > NS_HEADER_BYTES + NS_CRC_BYTES); /* and it sends what it merged */
        }
    }
    assert_int_equal(ns_node_set_observing(&nodes[1], 7), NS_OK);
    assert_int_equal(nodes[1].observing, 1);
}

/* Broadcast: each port's send hook delivers to the other nodes. */
static void deliver(void *user, const uint8_t *buf, size_t len)
{
    size_t from = (size_t)(uintptr_t)user;
    size_t i;
    for (i = 0; i < 3; i++) {
        if (i != from) {
            assert_int_equal(ns_host_receive(&ports[i], &nodes[i], buf, len), NS_OK);
        }
    }
}

static void test_three_robots_converge_through_the_host_port(void **state)
{
    ns_beam_t beams[16];
    uint32_t s = 5;
    ns_pose_t pose = {0, 0, 0};
    size_t i;
    int k;
    (void)state;
    for (i = 0; i < 3; i++) {
        ns_node_config_t cfg;
        assert_int_equal(ns_node_config_default(&cfg, (uint8_t)i, 6, 6), NS_OK);
        assert_int_equal(ns_node_init(&nodes[i], &cfg, arenas[i], sizeof arenas[i]), NS_OK);
        assert_int_equal(ns_host_port_init(&ports[i], deliver, (void *)(uintptr_t)i), NS_OK);
    }
    for (k = 0; k < 60; k++) { /* mapping */
        for (i = 0; i < 3; i++) {
            nst_beams(&s, beams, 16, 96, 96);
            assert_int_equal(ns_host_tick(&ports[i], &nodes[i], &pose, beams, 16), NS_OK);
            assert_int_equal(ns_host_advance(&ports[i], 50), NS_OK);
        }
    }
    for (k = 0; k < 3000; k++) { /* quiet: deltas drain, refresh repairs nothing lost */
        for (i = 0; i < 3; i++) {
            assert_int_equal(ns_host_tick(&ports[i], &nodes[i], &pose, NULL, 0), NS_OK);
        }
    }
    assert_true(nst_same_state(&nodes[0], &nodes[1]));
    assert_true(nst_same_state(&nodes[1], &nodes[2]));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_config_bounds),
        cmocka_unit_test(test_arena_sized_by_the_map),
        cmocka_unit_test(test_every_tick_sends_one_frame_within_budget),
        cmocka_unit_test(test_not_observing_keeps_sending_and_merging),
        cmocka_unit_test(test_three_robots_converge_through_the_host_port),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
