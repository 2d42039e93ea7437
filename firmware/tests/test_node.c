#include "ns_test_util.h"

#include "ns_port_host.h"

static ns_node_t nodes[3];
static ns_host_port_t ports[3];

static void test_config_bounds(void **state)
{
    ns_node_config_t cfg;
    (void)state;
    assert_int_equal(ns_node_config_default(&cfg, 1, 25, 25), NS_OK);
    assert_int_equal(ns_node_init(&nodes[0], &cfg), NS_OK);
    cfg.robot_id = NS_SENDER_ID_RESERVED;
    assert_int_equal(ns_node_init(&nodes[0], &cfg), NS_ERR_ARG);
    cfg.robot_id = NS_SENDER_ID_MAX;
    assert_int_equal(ns_node_init(&nodes[0], &cfg), NS_OK);
    cfg.robot_id = 1;
    cfg.budget_bytes = NS_LIMITS_BUDGET_MIN_BYTES - 1;
    assert_int_equal(ns_node_init(&nodes[0], &cfg), NS_ERR_ARG);
    cfg.budget_bytes = 110;
    cfg.tiles_x = 26;
    assert_int_equal(ns_node_init(&nodes[0], &cfg), NS_ERR_ARG);
    cfg.tiles_x = 25;
    cfg.mapper = 5;
    assert_int_equal(ns_node_init(&nodes[0], &cfg), NS_ERR_ARG);
    cfg.mapper = NS_MAPPER_ATOP;
    cfg.refresh_every_ticks = 0;
    assert_int_equal(ns_node_init(&nodes[0], &cfg), NS_ERR_ARG);
    assert_int_equal(ns_node_init(NULL, &cfg), NS_ERR_ARG);
    assert_int_equal(ns_node_on_packet(NULL, NULL, 0, 0), NS_ERR_ARG);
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
    assert_int_equal(ns_node_init(&nodes[0], &cfg), NS_OK);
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
        assert_int_equal(ns_node_init(&nodes[i], &cfg), NS_OK);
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
        cmocka_unit_test(test_every_tick_sends_one_frame_within_budget),
        cmocka_unit_test(test_three_robots_converge_through_the_host_port),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
