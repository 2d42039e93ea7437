/* The port's protocol-task logic (port/common/ns_port_robot.c) as port/esp_idf runs it: two
 * robots exchange the frames their ticks broadcast, plain and authenticated; the boot epoch
 * rule; the counter in sealed frames; frames withheld without an epoch; replays and malformed
 * frames refused with the robot unchanged. */
#include "ns_test_util.h"

#include "ns_port_robot.h"

#define N 16

static const int32_t ANGLES[N] = {0,        2573593,  5147185,  7720778,  10294371, 12867964,
                                  15441556, 18015149, 20588742, 23162334, 25735927, 28309520,
                                  30883112, 33456705, 36030298, 38603891};

static ns_node_t node_a;
static ns_node_t node_b;
/* The nodes' per-tile map arrays (decision 0885), sized for the default tile limit. */
static uint64_t arena_a[NS_NODE_STATIC_ARENA_WORDS];
static uint64_t arena_b[NS_NODE_STATIC_ARENA_WORDS];
static ns_port_robot_t port_a;
static ns_port_robot_t port_b;
static ns_port_sensors_t sens;
static ns_auth_config_t auth;

static void ekf_cfg(ns_ekf_config_t *c)
{
    assert_int_equal(ns_ekf_config_default(c, 30 * NS_FX_ONE), NS_OK);
}

static void robot_cfg(ns_robot_config_t *rc)
{
    int k;
    memset(rc, 0, sizeof *rc);
    rc->n_beams = N;
    rc->max_range_mm = 300;
    rc->envelope_cm = 5;
    rc->calibration_ticks = 1;
    rc->nbr_max_age_ms = 2000;
    for (k = 0; k < N; k++) {
        rc->ekf_angles_crad_q[k] = ANGLES[k];
        rc->sense_angles_crad_q[k] = ANGLES[k];
        rc->tfc_angles_rad[k] = (ANGLES[k] + 50) / 100; /* Q16.16 crad -> Q16.16 rad */
        sens.ranges_cm_q[k] = 20 * NS_FX_ONE;
        sens.ranges_mm[k] = 200;
        sens.ranges_m[k] = 20 * NS_FX_ONE / 100; /* 0.2 m, Q16.16 */
        sens.hits[k] = (uint8_t)(k & 1);
    }
}

/* Robots 1 at (40 cm, 40 cm) and 2 at (80 cm, 40 cm) on 5 x 5 tile maps; auth NULL: plain. */
static void setup_pair(const ns_auth_config_t *a, uint32_t epoch_a, uint32_t epoch_b)
{
    ns_node_config_t nc;
    ns_robot_config_t rc;
    ns_ekf_config_t ec;
    ns_tfc_config_t tc;
    robot_cfg(&rc);
    ekf_cfg(&ec);
    assert_int_equal(ns_tfc_config_default(&tc), NS_OK);
    assert_int_equal(ns_node_config_default(&nc, 1, 5, 5), NS_OK);
    assert_int_equal(ns_node_init(&node_a, &nc, arena_a, sizeof arena_a), NS_OK);
    nc.robot_id = 2;
    assert_int_equal(ns_node_init(&node_b, &nc, arena_b, sizeof arena_b), NS_OK);
    assert_int_equal(ns_port_robot_init(&port_a, &node_a, &rc, &ec, &tc, a, epoch_a,
                                        40 * NS_FX_ONE, 40 * NS_FX_ONE, 0, 1, 1),
                     NS_OK);
    assert_int_equal(ns_port_robot_init(&port_b, &node_b, &rc, &ec, &tc, a, epoch_b,
                                        80 * NS_FX_ONE, 40 * NS_FX_ONE, 0, 1, 1),
                     NS_OK);
}

static void make_auth(void)
{
    uint8_t key[NS_AUTH_KEY_BYTES];
    const uint16_t ids[2] = {2, 1};
    size_t k;
    for (k = 0; k < sizeof key; k++) {
        key[k] = (uint8_t)(17u * k + 3u);
    }
    assert_int_equal(ns_auth_config_init(&auth, key, ids, 2), NS_OK);
}

static void test_epoch_rule(void **state)
{
    uint32_t next = 99;
    (void)state;
    assert_int_equal(ns_port_epoch_next(0, 0, &next), NS_OK);
    assert_int_equal(next, 0); /* first boot: nothing stored */
    assert_int_equal(ns_port_epoch_next(41, 1, &next), NS_OK);
    assert_int_equal(next, 42);
    assert_int_equal(ns_port_epoch_next((1u << 24) - 2u, 1, &next), NS_OK);
    assert_int_equal(next, (1u << 24) - 1u); /* the last epoch the counter holds */
    next = 5;
    assert_int_equal(ns_port_epoch_next((1u << 24) - 1u, 1, &next), NS_ERR_RANGE);
    assert_int_equal(ns_port_epoch_next(UINT32_MAX, 1, &next), NS_ERR_RANGE);
    assert_int_equal(next, 5);
    assert_int_equal(ns_port_epoch_next(0, 1, NULL), NS_ERR_ARG);
}

static void test_plain_exchange(void **state)
{
    uint8_t out[NS_PORT_RADIO_MTU];
    uint8_t bad[NS_PORT_RADIO_MTU];
    size_t len = 0;
    ns_tfc_real_t v = 1;
    ns_tfc_real_t w = 1;
    (void)state;
    setup_pair(NULL, NS_PORT_NO_EPOCH, NS_PORT_NO_EPOCH);
    assert_int_equal(ns_port_tick(&port_a, 0, &sens, out, sizeof out - 1, &len, &v, &w),
                     NS_ERR_ARG); /* cap below the radio MTU */
    assert_int_equal(ns_port_tick(&port_a, 0, &sens, out, sizeof out, &len, &v, &w), NS_OK);
    assert_true(len > 0 && len <= node_a.cfg.budget_bytes);
    assert_true(v == 0 && w == 0); /* calibrating */
    assert_int_equal(port_a.robot.tick, 1);
    assert_int_equal(port_a.tx_withheld, 0);
    /* A corrupted copy is refused and plants no neighbour. */
    memcpy(bad, out, len);
    bad[len / 2] ^= 0x40u;
    assert_int_not_equal(ns_port_receive(&port_b, bad, len, 10), NS_OK);
    assert_int_equal(port_b.robot.table.n, 0);
    assert_int_equal(port_b.robot.frames_accepted, 0);
    assert_int_equal(ns_port_receive(&port_b, out, len, 10), NS_OK);
    assert_int_equal(port_b.robot.frames_accepted, 1);
    assert_int_equal(port_b.robot.table.n, 1);
    assert_int_equal(port_b.robot.table.entry[0].id, 1);
    assert_int_equal(port_b.robot.table.entry[0].x_cm, 40);
    assert_int_equal(ns_port_receive(NULL, out, len, 10), NS_ERR_ARG);
    /* B's next tick sees A as a neighbour. */
    assert_int_equal(ns_port_tick(&port_b, 50, &sens, out, sizeof out, &len, &v, &w), NS_OK);
    assert_int_equal(port_b.robot.n_neighbours, 1);
}

static void test_auth_exchange(void **state)
{
    uint8_t out[NS_PORT_RADIO_MTU];
    uint8_t out2[NS_PORT_RADIO_MTU];
    uint8_t plain[NS_PORT_RADIO_MTU];
    size_t len = 0;
    size_t len2 = 0;
    size_t plain_len = 0;
    uint16_t sender = 0;
    uint64_t counter = 0;
    ns_tfc_real_t v = 0;
    ns_tfc_real_t w = 0;
    (void)state;
    make_auth();
    setup_pair(&auth, 7, 3);
    assert_int_equal(ns_port_tick(&port_a, 0, &sens, out, sizeof out, &len, &v, &w), NS_OK);
    assert_true(len > NS_AUTH_TRAILER_BYTES && len <= NS_PORT_RADIO_MTU);
    assert_int_equal(port_a.frames_sealed, 1);
    /* The counter is epoch << 24 | frames sealed before this one. */
    assert_int_equal(ns_auth_open(&auth, &port_b.replay, out, len, plain, sizeof plain,
                                  &plain_len, &sender, &counter),
                     NS_OK);
    assert_int_equal(sender, 1);
    assert_true(counter == ((uint64_t)7 << 24));
    assert_int_equal(plain_len + NS_AUTH_TRAILER_BYTES, len);
    assert_int_equal(ns_port_tick(&port_a, 50, &sens, out2, sizeof out2, &len2, &v, &w), NS_OK);
    assert_int_equal(ns_auth_open(&auth, &port_b.replay, out2, len2, plain, sizeof plain,
                                  &plain_len, &sender, &counter),
                     NS_OK);
    assert_true(counter == (((uint64_t)7 << 24) | 1u));
    /* B merges the newer frame, then refuses the older one and a copy as replays. */
    assert_int_equal(ns_port_receive(&port_b, out2, len2, 60), NS_OK);
    assert_int_equal(port_b.robot.table.n, 1);
    assert_int_equal(ns_port_receive(&port_b, out, len, 61), NS_ERR_REPLAY);
    assert_int_equal(ns_port_receive(&port_b, out2, len2, 62), NS_ERR_REPLAY);
    assert_int_equal(port_b.auth_rejected, 2);
    assert_int_equal(port_b.robot.frames_accepted, 1);
    /* A plain frame to a keyed robot is refused by the envelope. */
    assert_int_equal(ns_port_receive(&port_b, plain, plain_len, 63), NS_ERR_UNAUTHENTICATED);
    assert_int_equal(port_b.auth_rejected, 3);
    assert_int_equal(port_b.robot.frames_accepted, 1);
}

static void test_auth_withheld(void **state)
{
    uint8_t out[NS_PORT_RADIO_MTU];
    size_t len = 99;
    ns_tfc_real_t v = 0;
    ns_tfc_real_t w = 0;
    (void)state;
    make_auth();
    setup_pair(&auth, NS_PORT_NO_EPOCH, (1u << 24) - 1u);
    /* No epoch: the tick runs (map, EKF, command), nothing is sent. */
    assert_int_equal(ns_port_tick(&port_a, 0, &sens, out, sizeof out, &len, &v, &w), NS_OK);
    assert_int_equal(len, 0);
    assert_int_equal(port_a.tx_withheld, 1);
    assert_int_equal(port_a.robot.tick, 1);
    assert_int_equal(port_a.frames_sealed, 0);
    /* This boot's 2^24 frames used up: withheld too. */
    port_b.frames_sealed = (1u << 24) - 1u;
    assert_int_equal(ns_port_tick(&port_b, 0, &sens, out, sizeof out, &len, &v, &w), NS_OK);
    assert_true(len > 0); /* the last counter of the last epoch */
    assert_int_equal(ns_port_tick(&port_b, 50, &sens, out, sizeof out, &len, &v, &w), NS_OK);
    assert_int_equal(len, 0);
    assert_int_equal(port_b.tx_withheld, 1);
}

static void test_init_refusals(void **state)
{
    ns_node_config_t nc;
    ns_robot_config_t rc;
    ns_ekf_config_t ec;
    ns_tfc_config_t tc;
    (void)state;
    make_auth();
    robot_cfg(&rc);
    ekf_cfg(&ec);
    assert_int_equal(ns_tfc_config_default(&tc), NS_OK);
    assert_int_equal(ns_node_config_default(&nc, 1, 5, 5), NS_OK);
    nc.budget_bytes = (uint16_t)(NS_PORT_RADIO_MTU - NS_AUTH_TRAILER_BYTES + 1u);
    assert_int_equal(ns_node_init(&node_a, &nc, arena_a, sizeof arena_a), NS_OK);
    /* Sealed, the frame would exceed ESP-NOW v1's 250 B; plain it fits. */
    assert_int_equal(ns_port_robot_init(&port_a, &node_a, &rc, &ec, &tc, &auth, 0, 0, 0, 0, 1, 1),
                     NS_ERR_ARG);
    assert_int_equal(ns_port_robot_init(&port_a, &node_a, &rc, &ec, &tc, NULL, 0, 0, 0, 0, 1, 1),
                     NS_OK);
    assert_int_equal(ns_port_robot_init(&port_a, &node_a, &rc, &ec, &tc, &auth, 1u << 24, 0, 0,
                                        0, 1, 1),
                     NS_ERR_ARG); /* an epoch wider than 24 bits */
    assert_int_equal(ns_port_robot_init(NULL, &node_a, &rc, &ec, &tc, NULL, 0, 0, 0, 0, 1, 1),
                     NS_ERR_ARG);
    assert_int_equal(ns_port_robot_init(&port_a, NULL, &rc, &ec, &tc, NULL, 0, 0, 0, 0, 1, 1),
                     NS_ERR_ARG);
    rc.n_beams = 0; /* ns_robot_init's own checks */
    assert_int_equal(ns_port_robot_init(&port_a, &node_a, &rc, &ec, &tc, NULL, 0, 0, 0, 0, 1, 1),
                     NS_ERR_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_epoch_rule),
        cmocka_unit_test(test_plain_exchange),
        cmocka_unit_test(test_auth_exchange),
        cmocka_unit_test(test_auth_withheld),
        cmocka_unit_test(test_init_refusals),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
