#include "ns_test_util.h"

#include "ns_merge.h"

static ns_node_t a, b, c;
static uint64_t arena_a[NS_NODE_STATIC_ARENA_WORDS];
static uint64_t arena_b[NS_NODE_STATIC_ARENA_WORDS];
static uint64_t arena_c[NS_NODE_STATIC_ARENA_WORDS];
static uint8_t frames[40][NS_LIMITS_MAX_FRAME_BYTES];
static size_t lens[40];

static uint64_t *arena_of(const ns_node_t *n)
{
    return n == &a ? arena_a : n == &b ? arena_b : arena_c;
}

static void make_node(ns_node_t *n, uint8_t id)
{
    ns_node_config_t cfg;
    assert_int_equal(ns_node_config_default(&cfg, id, 5, 4), NS_OK);
    cfg.budget_bytes = 300;
    assert_int_equal(ns_node_init(n, &cfg, arena_of(n), sizeof arena_a), NS_OK);
}

/* 40 frames of a robot that maps randomly (refinement and eviction included). */
static void record_frames(void)
{
    uint32_t s = 42;
    int k;
    ns_pose_t pose = {0, 0, 0};
    make_node(&a, 1);
    for (k = 0; k < 40; k++) {
        ns_beam_t beams[16];
        nst_beams(&s, beams, 16, 80, 64);
        assert_int_equal(ns_node_tick(&a, (uint32_t)k * 50u, &pose, beams, 16, frames[k],
                                      sizeof frames[k], &lens[k]),
                         NS_OK);
    }
}

static void test_any_order_and_duplicates_give_the_same_state(void **state)
{
    int k;
    uint32_t s = 3;
    (void)state;
    record_frames();
    make_node(&b, 2);
    make_node(&c, 3);
    for (k = 0; k < 40; k++) {
        assert_int_equal(ns_node_on_packet(&b, frames[k], lens[k], 0), NS_OK);
    }
    /* c: reversed, every frame twice, plus random repeats. */
    for (k = 39; k >= 0; k--) {
        assert_int_equal(ns_node_on_packet(&c, frames[k], lens[k], 0), NS_OK);
        assert_int_equal(ns_node_on_packet(&c, frames[k], lens[k], 0), NS_OK);
        {
            uint32_t j = nst_rand(&s) % 40u;
            assert_int_equal(ns_node_on_packet(&c, frames[j], lens[j], 0), NS_OK);
        }
    }
    assert_true(nst_same_state(&b, &c));
}

static void test_rejected_frame_changes_nothing(void **state)
{
    static uint8_t bad[NS_LIMITS_MAX_FRAME_BYTES];
    static ns_node_t before;
    static uint64_t before_arena[NS_NODE_STATIC_ARENA_WORDS];
    int k;
    (void)state;
    record_frames();
    make_node(&b, 2);
    for (k = 0; k < 20; k++) {
        assert_int_equal(ns_node_on_packet(&b, frames[k], lens[k], 0), NS_OK);
    }
    nst_copy_node(&before, before_arena, &b);
    for (k = 20; k < 40; k++) {
        memcpy(bad, frames[k], lens[k]);
        bad[lens[k] - 1] ^= 0x01u;
        assert_int_equal(ns_node_on_packet(&b, bad, lens[k], 0), NS_ERR_CRC);
        assert_int_equal(ns_node_on_packet(&b, frames[k], lens[k] - 1, 0), NS_ERR_CRC);
    }
    before.rejected[-NS_ERR_CRC] += 40u; /* the one thing a rejection changes */
    assert_true(nst_same_bytes(&before, &b));
    assert_int_equal(b.rejected[-NS_ERR_CRC], 40);
}

static void test_out_of_map_tile_is_range_and_applies_nothing(void **state)
{
    /* A 2 x 2 map receives frames of a 5 x 4 map: tiles >= 4 are outside it. */
    static ns_node_t small;
    static uint64_t small_arena[NS_NODE_ARENA_BYTES(4) / 8u];
    ns_node_config_t cfg;
    int k;
    int rejected = 0;
    (void)state;
    record_frames();
    assert_int_equal(ns_node_config_default(&cfg, 9, 2, 2), NS_OK);
    assert_int_equal(ns_node_init(&small, &cfg, small_arena, sizeof small_arena), NS_OK);
    for (k = 0; k < 40; k++) {
        ns_err_t err = ns_node_on_packet(&small, frames[k], lens[k], 0);
        assert_true(err == NS_OK || err == NS_ERR_RANGE);
        rejected += (err == NS_ERR_RANGE);
    }
    assert_true(rejected > 0);
    assert_int_equal(small.rejected[-NS_ERR_RANGE], rejected);
}

static void test_merge_record_null_and_range(void **state)
{
    ns_record_t rec;
    (void)state;
    make_node(&b, 2);
    memset(&rec, 0, sizeof rec);
    rec.tile_id = 20;
    rec.cover = 1;
    assert_int_equal(ns_merge_record(&b.map, &rec), NS_ERR_RANGE);
    assert_int_equal(ns_merge_record(NULL, &rec), NS_ERR_ARG);
    assert_int_equal(ns_merge_record(&b.map, NULL), NS_ERR_ARG);
    assert_int_equal(ns_merge_frame(NULL, frames[0], lens[0], NULL), NS_ERR_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_any_order_and_duplicates_give_the_same_state),
        cmocka_unit_test(test_rejected_frame_changes_nothing),
        cmocka_unit_test(test_out_of_map_tile_is_range_and_applies_nothing),
        cmocka_unit_test(test_merge_record_null_and_range),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
