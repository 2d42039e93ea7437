#include "ns_test_util.h"

#include "ns_map.h"
#include "ns_merge.h"

static ns_map_t map;
static uint64_t arena[(NS_MAP_ARENA_BYTES(NS_CFG_MAX_TILES) / 8u)];

static void test_init_bounds(void **state)
{
    (void)state;
    assert_int_equal(ns_map_init(NULL, 1, 1, arena, sizeof arena), NS_ERR_ARG);
    assert_int_equal(ns_map_init(&map, 0, 1, arena, sizeof arena), NS_ERR_ARG);
    assert_int_equal(ns_map_init(&map, 1, 0, arena, sizeof arena), NS_ERR_ARG);
    assert_int_equal(ns_map_init(&map, NS_CFG_MAX_TILES, 2, arena, sizeof arena), NS_ERR_ARG);
    assert_int_equal(ns_map_init(&map, 25, 25, arena, sizeof arena), NS_OK);
    assert_int_equal(map.n_tiles, 625);
    /* The arena: sized by the tile count, NULL or one byte short refused. */
    assert_int_equal(ns_map_arena_bytes(0), 0);
    assert_int_equal(ns_map_arena_bytes(NS_CFG_MAX_TILES + 1u), 0);
    assert_int_equal(ns_map_arena_bytes(15), NS_MAP_ARENA_BYTES(15));
    /* 15 tiles: 120 + 60 -> 64 + 30 -> 32 + 960 + 15 -> 16 + 4 bitsets of 2 -> 8 each; the
     * changed set adds its list (30 -> 32) and a fifth bitset (8); the tile-hash cache its keys
     * and hashes (60 -> 64 each), a bit per 16 tiles (1 -> 8) and its reader's word (8) */
    assert_int_equal(ns_map_arena_bytes(15), 120 + 64 + 32 + 960 + 16 + 4 * 8 +
                                                 (NS_CFG_CHANGED_SET ? 32 + 8 : 0) +
                                                 (NS_CFG_TILE_HASH_CACHE ? 2 * 64 + 8 + 8 : 0));
    assert_int_equal(ns_map_init(&map, 5, 3, NULL, sizeof arena), NS_ERR_ARG);
    assert_int_equal(ns_map_init(&map, 5, 3, arena, ns_map_arena_bytes(15) - 1u), NS_ERR_ARG);
    assert_int_equal(ns_map_init(&map, 5, 3, arena, ns_map_arena_bytes(15)), NS_OK);
    assert_int_equal(map.arena_bytes, ns_map_arena_bytes(15));
}

/* Evidence enters the map only through its API: a merged coarse record here. */
static void put_coarse(uint32_t t, unsigned i, uint8_t v)
{
    ns_record_t rec;
    memset(&rec, 0, sizeof rec);
    rec.tile_id = (uint16_t)t;
    rec.version = 30;
    rec.cover = (uint64_t)1u << i;
    rec.cells[i] = v;
    assert_int_equal(ns_merge_record(&map, &rec), NS_OK);
}

static void test_refine_stores_smallest_ids_and_never_lowers_rank(void **state)
{
    uint32_t t;
    uint16_t before[40];
    uint8_t refined, stored;
    (void)state;
    assert_int_equal(ns_map_init(&map, 8, 5, arena, sizeof arena), NS_OK);
    for (t = 0; t < 40; t++) {
        put_coarse(t, t % 64, 0x31); /* some evidence in every tile */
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
    {
        uint16_t r;
        assert_int_equal(ns_map_rank(&map, 30, &r), NS_OK);
        assert_int_equal(r, 4 * 4 + 1); /* in R, not stored: 4 * coarse sum + 1 */
        assert_int_equal(ns_map_rank(&map, 3, &r), NS_OK);
        assert_int_equal(r, 4 * 4 + 1); /* stored: the four fine copies, + 1 */
    }
}

static void test_coarse_view_is_down_of_fine(void **state)
{
    uint8_t view[64];
    uint8_t fine[256];
    ns_record_t rec;
    (void)state;
    assert_int_equal(ns_map_init(&map, 2, 2, arena, sizeof arena), NS_OK);
    put_coarse(1, 9, 0x21);
    assert_int_equal(ns_map_refine(&map, 1), NS_OK);
    assert_int_equal(ns_map_coarse_view(&map, 1, view), NS_OK);
    assert_int_equal(view[9], 0x21);
    assert_int_equal(ns_map_fine_cells(&map, 1, fine), NS_OK);
    assert_int_equal(fine[2 * 16 + 2], 0x21); /* up(): all four fine cells */
    assert_int_equal(fine[3 * 16 + 3], 0x21);
    /* Raise one of the four fine cells under coarse cell 9 (x 1, y 1): fine (2..3, 2..3),
     * block cell (3, 2) of quadrant 0. */
    memset(&rec, 0, sizeof rec);
    rec.tile_id = 1;
    rec.version = 100;
    rec.fine = 1;
    rec.refined = 1;
    rec.cover = (uint64_t)1u << (3 * 8 + 2);
    rec.cells[3 * 8 + 2] = 0x05;
    assert_int_equal(ns_merge_record(&map, &rec), NS_OK);
    assert_int_equal(ns_map_fine_cells(&map, 1, fine), NS_OK);
    assert_int_equal(fine[3 * 16 + 2], 0x25);
    assert_int_equal(fine[2 * 16 + 2], 0x21);
    assert_int_equal(ns_map_coarse_view(&map, 1, view), NS_OK);
    assert_int_equal(view[9], 0x25);
    assert_int_equal(ns_map_coarse_view(&map, 4, view), NS_ERR_ARG);
}

#if NS_CFG_CHANGED_SET
/* Take everything and check it is exactly want[0 .. n_want-1] (ascending). */
static void expect_changed(const uint16_t *want, size_t n_want)
{
    uint16_t got[1024];
    size_t n = 12345;
    size_t i;
    assert_int_equal(ns_map_take_changed(&map, got, sizeof got / sizeof got[0], &n), NS_OK);
    assert_int_equal(n, n_want);
    for (i = 0; i < n; i++) {
        assert_int_equal(got[i], want[i]);
    }
    assert_int_equal(map.n_changed, 0);
}

/* The changed set (decision 0910): every tile whose coarse view rose, once, ascending; a
 * write that changes nothing, or a refinement (the view stays), adds nothing; a short take
 * leaves the largest ids for the next one; both the sorted-list path (few tiles) and the
 * bitset walk (many) give the same order. */
static void test_changed_set(void **state)
{
    uint16_t want[625] = {0};
    uint16_t got[8];
    size_t n;
    uint32_t t;
    ns_record_t rec;
    (void)state;
    assert_int_equal(ns_map_init(&map, 25, 25, arena, sizeof arena), NS_OK);
    expect_changed(want, 0);
    assert_int_equal(ns_map_take_changed(NULL, got, 8, &n), NS_ERR_ARG);
    assert_int_equal(ns_map_take_changed(&map, NULL, 8, &n), NS_ERR_ARG);
    assert_int_equal(ns_map_take_changed(&map, got, 8, NULL), NS_ERR_ARG);
    assert_int_equal(ns_map_take_changed(&map, NULL, 0, &n), NS_OK);
    /* A few tiles, in a scrambled order, one of them twice. */
    put_coarse(600, 3, 0x11);
    put_coarse(5, 0, 0x01);
    put_coarse(42, 63, 0x20);
    put_coarse(600, 4, 0x11);
    want[0] = 5;
    want[1] = 42;
    want[2] = 600;
    expect_changed(want, 3);
    /* The same evidence again: nothing rises, nothing is noted. */
    put_coarse(5, 0, 0x01);
    expect_changed(want, 0);
    /* Refining keeps the view (fine = up(coarse)): not a change; a fine record that raises
     * a fine cell raises the coarse cell above it: a change. */
    assert_int_equal(ns_map_refine(&map, 42), NS_OK);
    expect_changed(want, 0);
    memset(&rec, 0, sizeof rec);
    rec.tile_id = 42;
    rec.version = 100;
    rec.fine = 1;
    rec.refined = 1;
    rec.quadrant = 0;
    rec.cover = 1u;
    rec.cells[0] = 0x03;
    assert_int_equal(ns_merge_record(&map, &rec), NS_OK);
    want[0] = 42;
    expect_changed(want, 1);
    /* A fine cell that rises under an already larger coarse cell: the view stays. */
    rec.cover = (uint64_t)1u << 1;
    rec.cells[1] = 0x01; /* fine (1, 0) under coarse cell 0 = 0x03 join ... = 0x03 */
    assert_int_equal(ns_merge_record(&map, &rec), NS_OK);
    expect_changed(want, 0);
    /* Many tiles (the bitset walk), every third one, written from the top down. */
    for (t = 625; t-- > 0;) {
        if (t % 3u == 1u) {
            put_coarse(t, 7, 0x40);
        }
    }
    for (t = 0, n = 0; t < 625; t++) {
        if (t % 3u == 1u) {
            want[n++] = (uint16_t)t;
        }
    }
    assert_int_equal(map.n_changed, 208);
    /* A short take: the 8 smallest, then the rest. */
    assert_int_equal(ns_map_take_changed(&map, got, 8, &n), NS_OK);
    assert_int_equal(n, 8);
    for (t = 0; t < 8; t++) {
        assert_int_equal(got[t], want[t]);
    }
    assert_int_equal(map.n_changed, 200);
    expect_changed(want + 8, 200);
}
#endif

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_init_bounds),
        cmocka_unit_test(test_refine_stores_smallest_ids_and_never_lowers_rank),
        cmocka_unit_test(test_coarse_view_is_down_of_fine),
#if NS_CFG_CHANGED_SET
        cmocka_unit_test(test_changed_set),
#endif
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
