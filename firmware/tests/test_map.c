#include "ns_test_util.h"

#include "ns_map.h"

static ns_map_t map;

static void test_init_bounds(void **state)
{
    (void)state;
    assert_int_equal(ns_map_init(NULL, 1, 1), NS_ERR_RANGE);
    assert_int_equal(ns_map_init(&map, 0, 1), NS_ERR_RANGE);
    assert_int_equal(ns_map_init(&map, 1, 0), NS_ERR_RANGE);
    assert_int_equal(ns_map_init(&map, NS_CFG_MAX_TILES, 2), NS_ERR_RANGE);
    assert_int_equal(ns_map_init(&map, 25, 25), NS_OK);
    assert_int_equal(map.n_tiles, 625);
}

static void test_refine_stores_smallest_ids_and_never_lowers_rank(void **state)
{
    uint32_t t;
    uint16_t before[40];
    uint8_t refined, stored;
    (void)state;
    assert_int_equal(ns_map_init(&map, 8, 5), NS_OK);
    for (t = 0; t < 40; t++) {
        map.coarse[t][t % 64] = 0x31; /* some evidence in every tile */
        map.nonbottom[t >> 3] = (uint8_t)(map.nonbottom[t >> 3] | (1u << (t & 7u)));
    }
    /* Refine 39, 38, ..., 0: each new smaller id evicts the largest stored tile. */
    for (t = 40; t-- > 0;) {
        uint32_t u;
        for (u = 0; u < 40; u++) {
            assert_int_equal(ns_map_rank(&map, u, &before[u]), NS_OK);
        }
        assert_int_equal(ns_map_refine(&map, t), NS_OK);
        for (u = 0; u < 40; u++) {
            uint16_t r;
            assert_int_equal(ns_map_rank(&map, u, &r), NS_OK);
            assert_true(r >= before[u]);
        }
    }
    for (t = 0; t < 40; t++) {
        assert_int_equal(ns_map_tile_state(&map, t, &refined, &stored), NS_OK);
        assert_int_equal(refined, 1);
        assert_int_equal(stored, t < NS_CFG_REFINE_SLOTS);
    }
    /* A refined tile outside the stored set: rank 4 * coarse sum + 1. */
    {
        uint16_t r;
        assert_int_equal(ns_map_rank(&map, 30, &r), NS_OK);
        assert_int_equal(r, 4 * 4 + 1);
        assert_int_equal(ns_map_rank(&map, 3, &r), NS_OK);
        assert_int_equal(r, 4 * 4 + 1); /* stored: the four fine copies, + 1 */
    }
}

static void test_coarse_view_is_down_of_fine(void **state)
{
    uint8_t view[64];
    (void)state;
    assert_int_equal(ns_map_init(&map, 2, 2), NS_OK);
    map.coarse[1][9] = 0x21;
    assert_int_equal(ns_map_refine(&map, 1), NS_OK);
    assert_int_equal(ns_map_coarse_view(&map, 1, view), NS_OK);
    assert_int_equal(view[9], 0x21);
    /* Raise one of the four fine cells under coarse cell 9 (x 1, y 1): fine (2..3, 2..3). */
    map.fine[map.tile_slot[1]][3 * 16 + 2] = 0x05;
    assert_int_equal(ns_map_coarse_view(&map, 1, view), NS_OK);
    assert_int_equal(view[9], 0x25);
    assert_int_equal(ns_map_coarse_view(&map, 4, view), NS_ERR_RANGE);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_init_bounds),
        cmocka_unit_test(test_refine_stores_smallest_ids_and_never_lowers_rank),
        cmocka_unit_test(test_coarse_view_is_down_of_fine),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
