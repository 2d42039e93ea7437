#include "ns_test_util.h"

#include "ns_atop.h"

static ns_map_t map;
static ns_mapper_t mapper;
static uint64_t map_arena[NS_MAP_ARENA_BYTES(16) / 8u];
static uint64_t mapper_arena[NS_MAPPER_ARENA_BYTES(16) / 8u];

static uint8_t cell(uint32_t cx, uint32_t cy)
{
    uint8_t v[64];
    uint32_t t = (cy >> 3) * map.tiles_x + (cx >> 3);
    assert_int_equal(ns_map_coarse_view(&map, t, v), NS_OK);
    return v[(cy & 7u) * 8u + (cx & 7u)];
}

static void reset(void)
{
    assert_int_equal(ns_map_init(&map, 4, 4, map_arena, sizeof map_arena), NS_OK);
    assert_int_equal(ns_mapper_init(&mapper, 16, mapper_arena, sizeof mapper_arena), NS_OK);
}

static void test_hit_carves_and_diffuses(void **state)
{
    /* Fine (2,2) -> (20,2): coarse (1,1) .. (10,1). */
    ns_beam_t b = {2, 2, 20, 2, 1};
    uint32_t x;
    (void)state;
    reset();
    assert_int_equal(ns_mapper_tick(&map, &mapper, NS_MAPPER_ATOP, &b, 1), NS_OK);
    for (x = 1; x < 10; x++) {
        assert_int_equal(cell(x, 1), 0x01); /* carved; (9, 1) is on the sensor's side: no lobe */
    }
    assert_int_equal(cell(10, 1), 0x20); /* core +2 */
    assert_int_equal(cell(11, 1), 0x10); /* lobes +1, beside and behind only */
    assert_int_equal(cell(10, 0), 0x10);
    assert_int_equal(cell(11, 2), 0x10);
    assert_int_equal(cell(9, 0), 0x00);
    assert_int_equal(cell(9, 2), 0x00);
    assert_int_equal(cell(12, 1), 0x00);
}

static void test_saturated_free_cell_takes_no_occupied_evidence(void **state)
{
    /* Carve coarse (10, 1) fifteen times with max-range beams, then hit it: it stays free. */
    ns_beam_t carve = {2, 2, 21, 2, 0};
    ns_beam_t hit = {2, 2, 20, 2, 1};
    unsigned k;
    (void)state;
    reset();
    for (k = 0; k < 15u; k++) {
        assert_int_equal(ns_mapper_tick(&map, &mapper, NS_MAPPER_ATOP, &carve, 1), NS_OK);
    }
    assert_int_equal(cell(10, 1), 0x0F);
    assert_int_equal(ns_mapper_tick(&map, &mapper, NS_MAPPER_ATOP, &hit, 1), NS_OK);
    assert_int_equal(cell(10, 1), 0x0F);
    assert_int_equal(cell(11, 1), 0x10); /* an unseen lobe cell still takes its +1 */
    /* The plain Bresenham baseline has no such rule. */
    assert_int_equal(ns_mapper_tick(&map, &mapper, NS_MAPPER_BRESENHAM, &hit, 1), NS_OK);
    assert_int_equal(cell(10, 1), 0x1F);
}

static void test_max_range_beam_leaves_no_endpoint(void **state)
{
    ns_beam_t b = {2, 2, 20, 2, 0};
    (void)state;
    reset();
    assert_int_equal(ns_mapper_tick(&map, &mapper, NS_MAPPER_ATOP, &b, 1), NS_OK);
    assert_int_equal(cell(10, 1), 0x01);
    assert_int_equal(cell(11, 1), 0x00);
}

static void test_protection_keeps_thin_obstacles(void **state)
{
    ns_beam_t hit = {2, 2, 20, 2, 1};
    ns_beam_t through = {2, 2, 30, 2, 0};
    int k;
    (void)state;
    reset();
    for (k = 0; k < 2; k++) { /* occ of (10,1) reaches 4 = protect_occ */
        assert_int_equal(ns_mapper_tick(&map, &mapper, NS_MAPPER_ATOP, &hit, 1), NS_OK);
    }
    assert_int_equal(cell(10, 1) >> 4, 4);
    assert_int_equal(ns_mapper_tick(&map, &mapper, NS_MAPPER_ATOP, &through, 1), NS_OK);
    assert_int_equal(cell(10, 1) & 15, 0); /* no free evidence on the protected cell */
    assert_int_equal(cell(11, 1) & 15, 1);
    /* The Bresenham baseline has no protection. */
    assert_int_equal(ns_mapper_tick(&map, &mapper, NS_MAPPER_BRESENHAM, &through, 1), NS_OK);
    assert_int_equal(cell(10, 1) & 15, 1);
}

static void test_outside_the_map_is_skipped(void **state)
{
    ns_beam_t b = {-50, -50, 200, 300, 1};
    (void)state;
    reset();
    assert_int_equal(ns_mapper_tick(&map, &mapper, NS_MAPPER_ATOP, &b, 1), NS_OK);
    b.x0 = 1L << 21;
    assert_int_equal(ns_mapper_tick(&map, &mapper, NS_MAPPER_ATOP, &b, 1), NS_ERR_ARG);
    assert_int_equal(ns_mapper_tick(&map, &mapper, (ns_mapper_kind_t)7, &b, 0), NS_ERR_ARG);
    assert_int_equal(ns_mapper_tick(&map, &mapper, NS_MAPPER_ATOP, NULL, 0), NS_OK);
}

static void test_edgy_tile_refines_after_persist_ticks(void **state)
{
    /* A wall along coarse x = 5 inside tile 0 seen from the left: occupied cells with free
     * neighbours in 8 rows (edge >= refine_edge_cells). */
    ns_beam_t beams[8];
    uint8_t refined;
    int k;
    int y;
    (void)state;
    reset();
    for (y = 0; y < 8; y++) {
        beams[y].x0 = 0;
        beams[y].y0 = 2 * y;
        beams[y].x1 = 10;
        beams[y].y1 = 2 * y;
        beams[y].hit = 1;
    }
    for (k = 0; k < NS_ATOP_REFINE_PERSIST_TICKS; k++) {
        assert_int_equal(ns_map_tile_state(&map, 0, &refined, NULL), NS_OK);
        assert_int_equal(refined, 0);
        assert_int_equal(ns_mapper_tick(&map, &mapper, NS_MAPPER_ATOP, beams, 8), NS_OK);
    }
    assert_int_equal(ns_map_tile_state(&map, 0, &refined, NULL), NS_OK);
    assert_int_equal(refined, 1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_hit_carves_and_diffuses),
        cmocka_unit_test(test_saturated_free_cell_takes_no_occupied_evidence),
        cmocka_unit_test(test_max_range_beam_leaves_no_endpoint),
        cmocka_unit_test(test_protection_keeps_thin_obstacles),
        cmocka_unit_test(test_outside_the_map_is_skipped),
        cmocka_unit_test(test_edgy_tile_refines_after_persist_ticks),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
