/* ns_digest: the 0810 hash tree and its cache, the Trickle timer, the receive rules, the
 * digest section check, and the node's digest packing. The tree is checked against a
 * from-scratch reference built here from the public map API. */
#include "ns_test_util.h"

#include "ns_crc.h"
#include "ns_internal.h"
#include "ns_digest.h"
#include "ns_merge.h"

/* 45 tiles: two full level-1 nodes and a partial third, root at level 2. */
#define TX 9u
#define TY 5u
#define NT (TX * TY)

static ns_digest_config_t config(uint32_t imin, uint32_t imax, uint8_t k)
{
    ns_digest_config_t c;
    c.imin_ticks = imin;
    c.imax_ticks = imax;
    c.k = k;
    c.answer_blocks_per_tick = 1;
    c.entries_per_tick = 8;
    return c;
}

static uint32_t crc32_of(const uint8_t *buf, size_t len)
{
    uint32_t c = 0;
    assert_int_equal(ns_crc32(buf, len, &c), NS_OK);
    return c;
}

/* h(0, t) from the public API: flag byte, then the blocks in key order. */
static uint32_t ref_tile(const ns_map_t *m, uint32_t t)
{
    uint8_t buf[1 + 4 * NS_BLOCK_CELLS];
    uint8_t refined = 0;
    uint8_t stored = 0;
    uint16_t rank = 0;
    unsigned q;
    uint32_t h;
    assert_int_equal(ns_map_rank(m, t, &rank), NS_OK);
    assert_int_equal(ns_map_tile_state(m, t, &refined, &stored), NS_OK);
    if (rank == 0u) {
        return 0;
    }
    buf[0] = (uint8_t)(refined | (stored << 1));
    for (q = 0; q < (stored ? 4u : 1u); q++) {
        uint64_t mask;
        uint32_t since;
        assert_int_equal(ns_map_block(m, t, (uint8_t)q, buf + 1 + q * NS_BLOCK_CELLS, &mask,
                                      &since), NS_OK);
    }
    h = crc32_of(buf, 1u + (stored ? 4u : 1u) * NS_BLOCK_CELLS);
    return h ? h : 1u;
}

/* Every level of the tree from scratch into levels[L][i]; returns R. */
static unsigned ref_tree(const ns_map_t *m, uint32_t levels[5][NS_CFG_MAX_TILES], uint32_t *sizes)
{
    unsigned root = 1;
    unsigned level;
    uint32_t i;
    while ((1u << (4u * root)) < m->n_tiles) {
        root++;
    }
    sizes[0] = m->n_tiles;
    for (i = 0; i < m->n_tiles; i++) {
        levels[0][i] = ref_tile(m, i);
    }
    for (level = 1; level <= root; level++) {
        sizes[level] = (sizes[level - 1] + 15u) / 16u;
        for (i = 0; i < sizes[level]; i++) {
            uint8_t buf[64];
            uint32_t any = 0;
            unsigned j;
            for (j = 0; j < 16u; j++) {
                uint32_t c = i * 16u + j;
                uint32_t h = c < sizes[level - 1] ? levels[level - 1][c] : 0u;
                any |= h;
                buf[4 * j] = (uint8_t)h;
                buf[4 * j + 1] = (uint8_t)(h >> 8);
                buf[4 * j + 2] = (uint8_t)(h >> 16);
                buf[4 * j + 3] = (uint8_t)(h >> 24);
            }
            levels[level][i] = any ? (crc32_of(buf, 64) ? crc32_of(buf, 64) : 1u) : 0u;
        }
    }
    return root;
}

static uint32_t levels[5][NS_CFG_MAX_TILES];

static void assert_tree_matches(const ns_digest_t *d, const ns_map_t *m)
{
    uint32_t sizes[5] = {0, 0, 0, 0, 0};
    unsigned root = ref_tree(m, levels, sizes);
    unsigned level;
    assert_int_equal(d->root_level, root);
    for (level = 0; level <= root; level++) {
        uint32_t i;
        assert_int_equal(d->level_nodes[level], sizes[level]);
        for (i = 0; i < sizes[level]; i++) {
            uint32_t h = 0;
            assert_int_equal(ns_digest_hash(d, m, level, i, &h), NS_OK);
            assert_int_equal(h, levels[level][i]);
        }
        assert_false(ns_digest_contains(d, level, sizes[level]));
    }
    assert_false(ns_digest_contains(d, root + 1u, 0));
}

/* Join a coarse record carrying cell i = v into tile t (refined as asked). */
static void put_cell(ns_map_t *m, uint32_t t, unsigned i, uint8_t v, int refined)
{
    ns_record_t r;
    memset(&r, 0, sizeof r);
    r.tile_id = (uint16_t)t;
    r.refined = (uint8_t)refined;
    r.cover = (uint64_t)1u << i;
    r.cells[i] = v;
    r.version = 7681;
    assert_int_equal(ns_merge_record(m, &r), NS_OK);
}

static ns_map_t map_a;
static ns_map_t map_b;
static uint64_t arena_ma[(NS_MAP_ARENA_BYTES(NS_CFG_MAX_TILES) / 8u)];
static uint64_t arena_mb[(NS_MAP_ARENA_BYTES(NS_CFG_MAX_TILES) / 8u)];
static ns_digest_t dig_a;
static ns_digest_t dig_b;

static void test_known_tile_hash(void **state)
{
    ns_digest_config_t c = config(2, 128, 1);
    uint32_t h = 0;
    (void)state;
    assert_int_equal(ns_map_init(&map_a, TX, TY, arena_ma, sizeof arena_ma), NS_OK);
    assert_int_equal(ns_digest_init(&dig_a, &c, 7, NT), NS_OK);
    assert_int_equal(ns_digest_tile_hash(&map_a, 0, &h), NS_OK);
    assert_int_equal(h, 0u); /* bottom */
    put_cell(&map_a, 0, 0, 0x10, 0);
    /* zlib.crc32(b"\x00" + b"\x10" + bytes(63)) */
    assert_int_equal(ns_digest_tile_hash(&map_a, 0, &h), NS_OK);
    assert_int_equal(h, 0x83A2036Au);
    assert_int_equal(ns_digest_refresh(&dig_a, &map_a), NS_OK);
    assert_tree_matches(&dig_a, &map_a);
}

static void test_cache_follows_random_changes(void **state)
{
    ns_digest_config_t c = config(2, 128, 1);
    uint32_t s = 12345;
    unsigned step;
    (void)state;
    assert_int_equal(ns_map_init(&map_a, TX, TY, arena_ma, sizeof arena_ma), NS_OK);
    assert_int_equal(ns_digest_init(&dig_a, &c, 3, NT), NS_OK);
    assert_tree_matches(&dig_a, &map_a);
    for (step = 0; step < 300u; step++) {
        uint32_t t = nst_rand(&s) % NT;
        unsigned i = nst_rand(&s) % 64u;
        uint8_t v = (uint8_t)nst_rand(&s);
        /* Refinements (some of them evicting: more than refine_slots tiles) change stored. */
        put_cell(&map_a, t, i, v, (nst_rand(&s) % 8u) == 0u);
        if (step % 7u == 0u) {
            assert_int_equal(ns_digest_refresh(&dig_a, &map_a), NS_OK);
            assert_tree_matches(&dig_a, &map_a);
        }
    }
    assert_int_equal(ns_digest_refresh(&dig_a, &map_a), NS_OK);
    assert_tree_matches(&dig_a, &map_a);
    /* A refresh with nothing changed rehashes nothing. */
    {
        uint32_t before = dig_a.tiles_rehashed;
        assert_int_equal(ns_digest_refresh(&dig_a, &map_a), NS_OK);
        assert_int_equal(dig_a.tiles_rehashed, before);
    }
}

static void test_tree_shapes(void **state)
{
    static const uint16_t sides[][2] = {{1, 1}, {4, 4}, {17, 1}, {16, 16}, {25, 25}};
    unsigned k;
    ns_digest_config_t c = config(1, 1, 1);
    (void)state;
    for (k = 0; k < sizeof sides / sizeof sides[0]; k++) {
        uint32_t n = (uint32_t)sides[k][0] * sides[k][1];
        if (n > NS_CFG_MAX_TILES) {
            continue;
        }
        assert_int_equal(ns_map_init(&map_a, sides[k][0], sides[k][1], arena_ma, sizeof arena_ma), NS_OK);
        assert_int_equal(ns_digest_init(&dig_a, &c, 0, n), NS_OK);
        put_cell(&map_a, n - 1u, 5, 0x21, 0);
        assert_int_equal(ns_digest_refresh(&dig_a, &map_a), NS_OK);
        assert_tree_matches(&dig_a, &map_a);
    }
    /* R: 1 for up to 16 tiles, 2 up to 256, 3 above. */
    assert_int_equal(ns_digest_init(&dig_a, &c, 0, 16), NS_OK);
    assert_int_equal(dig_a.root_level, 1);
    assert_int_equal(ns_digest_init(&dig_a, &c, 0, 17), NS_OK);
    assert_int_equal(dig_a.root_level, 2);
    assert_int_equal(ns_digest_init(&dig_a, &c, 0, 257), NS_OK);
    assert_int_equal(dig_a.root_level, 3);
}

static void test_config_ranges(void **state)
{
    ns_digest_config_t c = config(2, 128, 1);
    (void)state;
    assert_int_equal(ns_digest_config_check(&c), NS_OK);
    c.imax_ticks = 96; /* not imin * 2^d */
    assert_int_equal(ns_digest_config_check(&c), NS_ERR_ARG);
    c.imax_ticks = 1; /* below imin */
    assert_int_equal(ns_digest_config_check(&c), NS_ERR_ARG);
    c = config(3, 3u << 16, 255);
    assert_int_equal(ns_digest_config_check(&c), NS_OK); /* d = 16 */
    c = config(3, 3u << 17, 1);
    assert_int_equal(ns_digest_config_check(&c), NS_ERR_ARG); /* d = 17 */
    c = config(0, 0, 1);
    assert_int_equal(ns_digest_config_check(&c), NS_ERR_ARG);
    c = config(1, 1, 0);
    assert_int_equal(ns_digest_config_check(&c), NS_ERR_ARG);
    c = config(1, 1, 1);
    c.answer_blocks_per_tick = 0;
    assert_int_equal(ns_digest_config_check(&c), NS_ERR_ARG);
    c = config(1, 1, 1);
    c.entries_per_tick = 0;
    assert_int_equal(ns_digest_config_check(&c), NS_ERR_ARG);
    assert_int_equal(ns_digest_config_check(NULL), NS_ERR_ARG);
    c = config(1, 1, 1);
    assert_int_equal(ns_digest_init(&dig_a, &c, 0, 0), NS_ERR_ARG);
    assert_int_equal(ns_digest_init(&dig_a, &c, 0, NS_CFG_MAX_TILES + 1u), NS_ERR_ARG);
}

static void test_trickle_jitter_and_doubling(void **state)
{
    ns_digest_config_t c = config(4, 32, 1);
    uint32_t n;
    uint32_t prev_i = 0;
    unsigned fired = 0;
    (void)state;
    /* zlib.crc32((7).to_bytes(2, "little") + (m).to_bytes(4, "little")) for m = 0, 1 */
    assert_int_equal(ns_trickle_jitter(7, 0), 0xACC7911Bu);
    assert_int_equal(ns_trickle_jitter(7, 1), 0x147BF67Eu);
    assert_int_equal(ns_digest_init(&dig_a, &c, 7, NT), NS_OK);
    assert_int_equal(dig_a.trickle.interval_ticks, 4);
    assert_int_equal(dig_a.trickle.interval_number, 1);
    /* t = I/2 + J mod (I - I/2) = 2 + 0xACC7911B mod 2 = 3 */
    assert_int_equal(dig_a.trickle.fire_offset, 3);
    for (n = 0; n < 220u; n++) {
        int fires = 0;
        ns_trickle_t *tr = &dig_a.trickle;
        assert_int_equal(ns_trickle_begin_tick(&dig_a, n, &fires), NS_OK);
        assert_true(tr->interval_ticks >= prev_i); /* no inconsistency: only doubles */
        assert_true(tr->interval_ticks <= 32u);
        assert_true(tr->fire_offset >= tr->interval_ticks / 2u);
        assert_true(tr->fire_offset < tr->interval_ticks);
        assert_true(n - tr->start_tick < tr->interval_ticks);
        if (fires) {
            assert_int_equal(n, tr->start_tick + tr->fire_offset);
            fired++;
        }
        prev_i = tr->interval_ticks;
    }
    assert_int_equal(prev_i, 32u);
    /* intervals of 4, 8, 16 ticks, then six of 32 from tick 28 to 220: one fire each */
    assert_int_equal(fired, 9u);
}

static void test_trickle_suppression_and_reset(void **state)
{
    ns_digest_config_t c = config(2, 64, 2);
    uint32_t n;
    int fires = 0;
    (void)state;
    assert_int_equal(ns_digest_init(&dig_a, &c, 1, NT), NS_OK);
    assert_int_equal(ns_map_init(&map_a, TX, TY, arena_ma, sizeof arena_ma), NS_OK);
    assert_int_equal(ns_digest_refresh(&dig_a, &map_a), NS_OK);
    /* Decision 1002: only the robot that last differed can suppress; robot 9 differs once. */
    assert_int_equal(dig_a.trickle.differ_from, 1u);
    assert_int_equal(ns_digest_hear(&dig_a, &map_a, 1, 0, 0xDEADBEEFu, 9), NS_OK);
    assert_int_equal(dig_a.trickle.differ_from, 9u);
    for (n = 0; n < 40u; n++) {
        assert_int_equal(ns_trickle_begin_tick(&dig_a, n, &fires), NS_OK);
    }
    assert_true(dig_a.trickle.interval_ticks > 2u);
    /* k consistent root entries heard this interval: it does not fire. */
    for (;; n++) {
        assert_int_equal(ns_trickle_begin_tick(&dig_a, n, &fires), NS_OK);
        if (dig_a.trickle.start_tick == n) {
            break; /* a fresh interval */
        }
    }
    /* 1002: a consistent root from a robot that did not differ last says nothing about it. */
    assert_int_equal(ns_digest_hear(&dig_a, &map_a, dig_a.root_level, 0, 0, 8), NS_OK);
    assert_int_equal(dig_a.trickle.counter, 0u);
    assert_int_equal(ns_digest_hear(&dig_a, &map_a, dig_a.root_level, 0, 0, 9), NS_OK);
    assert_int_equal(ns_digest_hear(&dig_a, &map_a, dig_a.root_level, 0, 0, 9), NS_OK);
    assert_int_equal(dig_a.trickle.counter, 2u);
    {
        uint32_t end = dig_a.trickle.start_tick + dig_a.trickle.interval_ticks;
        for (n = n + 1u; n < end; n++) {
            assert_int_equal(ns_trickle_begin_tick(&dig_a, n, &fires), NS_OK);
            assert_false(fires);
        }
    }
    /* An entry that differs sets the reset; the next tick restarts at imin. */
    assert_int_equal(ns_digest_hear(&dig_a, &map_a, 1, 0, 0xDEADBEEFu, 9), NS_OK);
    assert_int_equal(dig_a.trickle.reset_pending, 1);
    assert_int_equal(ns_trickle_begin_tick(&dig_a, n, &fires), NS_OK);
    assert_int_equal(dig_a.trickle.interval_ticks, 2u);
    assert_int_equal(dig_a.trickle.start_tick, n);
    assert_int_equal(dig_a.trickle.reset_pending, 0);
}

/* The receive rules of 0810 between two maps that differ in one tile. */
static void test_receive_rules(void **state)
{
    ns_digest_config_t c = config(2, 128, 1);
    uint32_t root_a = 0;
    uint32_t h = 0;
    int32_t e;
    uint32_t level;
    uint32_t index;
    (void)state;
    assert_int_equal(ns_map_init(&map_a, TX, TY, arena_ma, sizeof arena_ma), NS_OK);
    assert_int_equal(ns_map_init(&map_b, TX, TY, arena_mb, sizeof arena_mb), NS_OK);
    assert_int_equal(ns_digest_init(&dig_a, &c, 1, NT), NS_OK);
    assert_int_equal(ns_digest_init(&dig_b, &c, 2, NT), NS_OK);
    put_cell(&map_a, 3, 1, 0x11, 0);
    put_cell(&map_b, 3, 1, 0x11, 0);
    put_cell(&map_a, 20, 9, 0x02, 0); /* a has tile 20, b does not */
    put_cell(&map_b, 40, 2, 0x30, 0); /* b has tile 40, a does not */
    assert_int_equal(ns_digest_refresh(&dig_a, &map_a), NS_OK);
    assert_int_equal(ns_digest_refresh(&dig_b, &map_b), NS_OK);
    assert_int_equal(ns_digest_hash(&dig_a, &map_a, dig_a.root_level, 0, &root_a), NS_OK);
    /* b hears a's root: it differs, so b wants the root's children that b holds: (1,0) for
     * tile 3 and (1,2) for tile 40; (1,1) (a's tile 20 only) is 0 at b and not wanted. */
    assert_int_equal(ns_digest_hear(&dig_b, &map_b, dig_a.root_level, 0, root_a, 9), NS_OK);
    assert_int_equal(dig_b.trickle.reset_pending, 1);
    assert_int_equal(dig_b.n_pending_entries, 2u);
    e = ns_digest_next_entry(&dig_b, 0);
    ns_digest_node_of(&dig_b, (uint32_t)e, &level, &index);
    assert_int_equal(level, 1);
    assert_int_equal(index, 0);
    e = ns_digest_next_entry(&dig_b, (uint32_t)e + 1u);
    ns_digest_node_of(&dig_b, (uint32_t)e, &level, &index);
    assert_int_equal(level, 1);
    assert_int_equal(index, 2);
    assert_int_equal(ns_digest_next_entry(&dig_b, (uint32_t)e + 1u), -1);
    /* a hears b's (1, 1) = 0: a differs and holds tile 20 there, so it wants (0, 20). */
    assert_int_equal(ns_digest_hash(&dig_b, &map_b, 1, 1, &h), NS_OK);
    assert_int_equal(h, 0u);
    assert_int_equal(ns_digest_hear(&dig_a, &map_a, 1, 1, h, 9), NS_OK);
    e = ns_digest_next_entry(&dig_a, 0);
    ns_digest_node_of(&dig_a, (uint32_t)e, &level, &index);
    assert_int_equal(level, 0);
    assert_int_equal(index, 20);
    /* b hears a's (0, 20): b has nothing there: (0, 20) joins b's entries, no answers. */
    assert_int_equal(ns_digest_hash(&dig_a, &map_a, 0, 20, &h), NS_OK);
    assert_int_equal(ns_digest_hear(&dig_b, &map_b, 0, 20, h, 9), NS_OK);
    assert_int_equal(dig_b.n_pending_answers, 0u);
    assert_true(dig_b.n_pending_entries == 3u);
    /* a hears b's (0, 20) = 0: a answers with tile 20's block and sends (0, 20) again. */
    assert_int_equal(ns_digest_hear(&dig_a, &map_a, 0, 20, 0, 9), NS_OK);
    assert_int_equal(dig_a.n_pending_answers, 1u);
    assert_int_equal(ns_digest_next_answer(&dig_a, 0), 80);
    /* a hears b's (1, 2) (tile 40 only at b), a has 0 there: (1, 2) joins a's entries. */
    assert_int_equal(ns_digest_hash(&dig_b, &map_b, 1, 2, &h), NS_OK);
    assert_int_equal(ns_digest_hear(&dig_a, &map_a, 1, 2, h, 9), NS_OK);
    assert_int_equal(ns_digest_next_entry(&dig_a, dig_a.level_base[1] + 2u),
                     (int32_t)(dig_a.level_base[1] + 2u));
    /* Equal root: counted, nothing pending added. */
    {
        uint32_t before = dig_a.n_pending_entries;
        uint32_t c0 = dig_a.trickle.counter;
        assert_int_equal(ns_digest_hear(&dig_a, &map_a, dig_a.root_level, 0, root_a, 9), NS_OK);
        assert_int_equal(dig_a.trickle.counter, c0 + 1u);
        assert_int_equal(dig_a.n_pending_entries, before);
    }
    /* A repeated request costs nothing more (sets). */
    assert_int_equal(ns_digest_hear(&dig_a, &map_a, 0, 20, 0, 9), NS_OK);
    assert_int_equal(dig_a.n_pending_answers, 1u);
    /* Outside the tree. */
    assert_int_equal(ns_digest_hear(&dig_a, &map_a, 0, NT, 0, 9), NS_ERR_ARG);
    assert_int_equal(ns_digest_hear(&dig_a, &map_a, dig_a.root_level + 1u, 0, 0, 9), NS_ERR_ARG);
}

/* A node under digest: the root fires on Trickle's schedule and goes out as a DIGEST section;
 * a second node that hears it and differs answers with blocks until both maps agree. */
static ns_node_t node_a;
static ns_node_t node_b;
static uint64_t arena_a[NS_NODE_STATIC_ARENA_WORDS];
static uint64_t arena_b[NS_NODE_STATIC_ARENA_WORDS];

static void tick(ns_node_t *n, uint8_t *out, size_t *len, const ns_beam_t *beams, size_t nb)
{
    ns_pose_t pose = {0, 0, 0};
    assert_int_equal(ns_node_tick(n, 0, &pose, beams, nb, out, NS_CFG_MAX_FRAME_BYTES, len),
                     NS_OK);
}

static void test_node_digest_repairs_a_lost_delta(void **state)
{
    ns_node_config_t c;
    uint8_t fa[NS_CFG_MAX_FRAME_BYTES];
    uint8_t fb[NS_CFG_MAX_FRAME_BYTES];
    size_t la = 0;
    size_t lb = 0;
    ns_beam_t beams[8];
    uint32_t s = 99;
    unsigned k;
    int saw_digest = 0;
    (void)state;
    assert_int_equal(ns_node_config_default(&c, 1, TX, TY), NS_OK);
    c.dissemination = NS_DISSEM_DIGEST;
    c.digest = config(2, 16, 1);
    assert_int_equal(ns_node_init(&node_a, &c, arena_a, sizeof arena_a), NS_OK);
    c.robot_id = 2;
    assert_int_equal(ns_node_init(&node_b, &c, arena_b, sizeof arena_b), NS_OK);
    /* a maps; its deltas are lost (never delivered). */
    nst_beams(&s, beams, 8, (int32_t)(TX * 16u), (int32_t)(TY * 16u));
    for (k = 0; k < 30u; k++) {
        tick(&node_a, fa, &la, k == 0u ? beams : NULL, k == 0u ? 8u : 0u);
    }
    assert_false(nst_same_state(&node_a, &node_b));
    /* From now on every frame is delivered. */
    for (k = 0; k < 400u && !nst_same_state(&node_a, &node_b); k++) {
        tick(&node_a, fa, &la, NULL, 0);
        tick(&node_b, fb, &lb, NULL, 0);
        assert_true(la <= c.budget_bytes);
        saw_digest |= (fa[0] & NS_DIGEST_FLAG) != 0u || (fb[0] & NS_DIGEST_FLAG) != 0u;
        assert_int_equal(ns_node_on_packet(&node_b, fa, la, 0), NS_OK);
        assert_int_equal(ns_node_on_packet(&node_a, fb, lb, 0), NS_OK);
    }
    assert_true(saw_digest);
    assert_true(nst_same_state(&node_a, &node_b));
    assert_true(node_a.answer_records_sent > 0u);
    assert_true(node_a.digest_entries_sent > 0u);
    /* a's entries of the first 30 ticks were lost with its deltas. */
    assert_true(node_b.digest_entries_received > 0u);
    assert_true(node_b.digest_entries_received < node_a.digest_entries_sent);
}

static void test_node_refuses_entry_outside_tree(void **state)
{
    ns_node_config_t c;
    uint8_t f[NS_CFG_MAX_FRAME_BYTES];
    size_t len = 0;
    uint8_t copy[NS_CFG_MAX_FRAME_BYTES];
    unsigned k;
    (void)state;
    assert_int_equal(ns_node_config_default(&c, 1, TX, TY), NS_OK);
    c.dissemination = NS_DISSEM_DIGEST;
    c.digest = config(1, 1, 1); /* fires every tick */
    assert_int_equal(ns_node_init(&node_a, &c, arena_a, sizeof arena_a), NS_OK);
    c.robot_id = 2;
    assert_int_equal(ns_node_init(&node_b, &c, arena_b, sizeof arena_b), NS_OK);
    for (k = 0; k < 3u; k++) {
        tick(&node_a, f, &len, NULL, 0);
        if ((f[0] & NS_DIGEST_FLAG) != 0u) {
            break;
        }
    }
    assert_true((f[0] & NS_DIGEST_FLAG) != 0u);
    /* The section's last entry is the root (R = 2, index 0): make it (3, 0), outside the
     * 45-tile tree but a valid wire level, and fix the CRC. */
    memcpy(copy, f, len);
    assert_int_equal(copy[len - 2 - 7], 2);
    copy[len - 2 - 7] = 3;
    {
        uint16_t crc = 0;
        assert_int_equal(ns_crc16(copy, len - 2, &crc), NS_OK);
        copy[len - 2] = (uint8_t)crc;
        copy[len - 1] = (uint8_t)(crc >> 8);
    }
    assert_int_equal(ns_node_on_packet(&node_b, copy, len, 0), NS_ERR_RANGE);
    assert_int_equal(node_b.rejected[-NS_ERR_RANGE], 1u);
    assert_int_equal(node_b.digest_entries_received, 0u);
    assert_int_equal(node_b.digest.trickle.reset_pending, 0);
    assert_int_equal(ns_node_on_packet(&node_b, f, len, 0), NS_OK);
    assert_int_equal(node_b.digest_entries_received, 1u);
}

/* Decision 0865: a differing tile entry of a tile we hold makes it hot (arrival order, the
 * oldest dropped when the list is full); an equal one removes it but keeps its answers; the
 * hot answers are served cyclically; a tile with no pending answer leaves at the prune; a
 * frame from its asker ends its turn (0947). */
static void test_hot_list(void **state)
{
    ns_digest_config_t c = config(2, 128, 1);
    uint32_t t;
    uint32_t h = 0;
    (void)state;
    assert_int_equal(ns_map_init(&map_a, TX, TY, arena_ma, sizeof arena_ma), NS_OK);
    assert_int_equal(ns_digest_init(&dig_a, &c, 7, NT), NS_OK);
    assert_int_equal(dig_a.last_hot, -1);
    for (t = 0; t < 12u; t++) {
        put_cell(&map_a, t, 0, (uint8_t)(0x10u + t), 0);
    }
    assert_int_equal(ns_digest_refresh(&dig_a, &map_a), NS_OK);
    for (t = 0; t < 10u; t++) {
        assert_int_equal(ns_digest_hear(&dig_a, &map_a, 0, t, 0x12345u, 9), NS_OK);
    }
    assert_int_equal(NS_DIGEST_HOT_TILES, 8);
    assert_int_equal(ns_digest_n_hot(&dig_a), 8);
    for (t = 0; t < 8u; t++) {
        assert_int_equal(dig_a.hot[t], t + 2u); /* 0 and 1 fell off, still pending */
    }
    assert_int_equal(dig_a.n_pending_answers, 10u);
    assert_int_equal(ns_digest_hash(&dig_a, &map_a, 0, 3, &h), NS_OK);
    assert_int_equal(ns_digest_hear(&dig_a, &map_a, 0, 3, h, 9), NS_OK); /* agrees on tile 3 */
    assert_int_equal(ns_digest_n_hot(&dig_a), 7);
    assert_int_equal(ns_digest_is_hot(&dig_a, 3), 0);
    assert_int_equal(ns_digest_is_hot(&dig_a, 4), 1);
    assert_int_equal(ns_digest_next_answer(&dig_a, 12), 12); /* its answer stays */
    assert_int_equal(ns_digest_hot_answers(&dig_a), 7u);
    assert_int_equal(ns_digest_next_hot_answer(&dig_a, -1), 8);
    assert_int_equal(ns_digest_next_hot_answer(&dig_a, 8), 16);
    assert_int_equal(ns_digest_next_hot_answer(&dig_a, 36), 8); /* cyclic */
    ns_digest_drop_answer(&dig_a, 36);                             /* tile 9 */
    ns_digest_prune_hot(&dig_a);
    assert_int_equal(ns_digest_n_hot(&dig_a), 6);
    assert_int_equal(dig_a.hot[5], 8);
    /* Decision 0947: a hot tile stays hot while it is sent, until a frame from the robot that
     * asked for it is accepted; then it leaves (its answers stay pending) unless that frame
     * asks again. Tiles 2 and 4 asked for by robot 5, the others by robot 9. */
    assert_int_equal(ns_digest_is_hot_key(&dig_a, 8), 1);
    assert_int_equal(ns_digest_hear(&dig_a, &map_a, 0, 2, 0x12345u, 5), NS_OK);
    assert_int_equal(ns_digest_hear(&dig_a, &map_a, 0, 4, 0x12345u, 5), NS_OK);
    assert_int_equal(ns_digest_n_hot(&dig_a), 6); /* already listed: only the asker moved */
    assert_int_equal(dig_a.hot_from[0], 5);
    assert_int_equal(dig_a.hot_from[1], 5);
    assert_int_equal(dig_a.hot_from[2], 9);
    ns_digest_heard_from(&dig_a, 7); /* nobody's asker: nothing moves */
    assert_int_equal(ns_digest_n_hot(&dig_a), 6);
    ns_digest_heard_from(&dig_a, 5);
    assert_int_equal(ns_digest_n_hot(&dig_a), 4);
    assert_int_equal(ns_digest_is_hot_key(&dig_a, 8), 0);
    assert_int_equal(ns_digest_is_hot(&dig_a, 4), 0);
    assert_int_equal(dig_a.hot[0], 5);
    assert_int_equal(ns_digest_next_answer(&dig_a, 8), 8); /* still pending */
    assert_int_equal(ns_digest_hear(&dig_a, &map_a, 0, 2, 0x12345u, 5), NS_OK); /* again */
    assert_int_equal(ns_digest_n_hot(&dig_a), 5);
    assert_int_equal(dig_a.hot[4], 2); /* re-asked after leaving: appended */
    assert_int_equal(dig_a.hot_from[4], 5);
    ns_digest_heard_from(&dig_a, 9);
    assert_int_equal(ns_digest_n_hot(&dig_a), 1);
    assert_int_equal(dig_a.hot[0], 2);
}

/* A tile entry re-heard every tick re-requests every block of the tile: served cyclically
 * after the last one sent, the four quadrants of a stored tile still all go out, one a tick
 * at the default budget (ascending service sent quadrant 0 forever). */
static void test_answers_served_cyclically(void **state)
{
    ns_node_config_t c;
    uint8_t f[NS_CFG_MAX_FRAME_BYTES];
    size_t len = 0;
    unsigned k;
    unsigned seen[4] = {0, 0, 0, 0};
    unsigned prev = 3u; /* before the first: the service starts at quadrant 0 */
    unsigned stutters = 0;
    (void)state;
    assert_int_equal(ns_node_config_default(&c, 1, TX, TY), NS_OK);
    c.dissemination = NS_DISSEM_DIGEST;
    c.digest = config(2, 128, 1);
    assert_int_equal(ns_node_init(&node_a, &c, arena_a, sizeof arena_a), NS_OK);
    put_cell(&node_a.map, 3, 0, 0x11, 1); /* refined: stored fine, four blocks */
    assert_int_equal(node_a.map.tile_slot[3] != NS_NO_SLOT, 1);
    tick(&node_a, f, &len, NULL, 0); /* the delta goes out first */
    assert_int_equal(ns_digest_refresh(&node_a.digest, &node_a.map), NS_OK);
    for (k = 0; k < 12u; k++) {
        uint8_t meta;
        unsigned q;
        assert_int_equal(ns_digest_hear(&node_a.digest, &node_a.map, 0, 3, 0x12345u, 9), NS_OK);
        tick(&node_a, f, &len, NULL, 0);
        assert_int_equal(f[NS_HEADER_BYTES - 1u], 1); /* one record: the answer */
        assert_int_equal(ns_get_u16(f + NS_HEADER_BYTES), 3);
        meta = f[NS_HEADER_BYTES + 4u];
        q = (meta >> 3) & 3u;
        seen[q]++;
        /* 12, 13, 14, 15, 12, ...; on a stutter tick (0839, never two in a row) the last
         * one sent again. */
        if (k > 0u && node_a.digest.stutter) {
            assert_int_equal(q, prev);
            stutters++;
        } else {
            assert_int_equal(q, (prev + 1u) & 3u);
        }
        prev = q;
    }
    for (k = 0; k < 4u; k++) {
        assert_true(seen[k] >= 2u); /* 12 ticks: at most 6 stutters, 6 steps round */
    }
    assert_true(stutters >= 1u); /* the jitter of robot 1 over these ticks has some */
    assert_int_equal(node_a.answer_records_sent, 12u);
}

static void test_node_config_checks(void **state)
{
    ns_node_config_t c;
    (void)state;
    assert_int_equal(ns_node_config_default(&c, 1, TX, TY), NS_OK);
    assert_int_equal(c.dissemination, NS_DISSEM_REFRESH);
    c.dissemination = NS_DISSEM_COUNT;
    assert_int_equal(ns_node_init(&node_a, &c, arena_a, sizeof arena_a), NS_ERR_ARG);
    c.dissemination = NS_DISSEM_DIGEST;
    c.digest.imax_ticks = 3;
    assert_int_equal(ns_node_init(&node_a, &c, arena_a, sizeof arena_a), NS_ERR_ARG);
    c.dissemination = NS_DISSEM_PAPER; /* other policies do not read the digest parameters */
    assert_int_equal(ns_node_init(&node_a, &c, arena_a, sizeof arena_a), NS_OK);
    c.dissemination = NS_DISSEM_DIGEST;
    c.digest.imax_ticks = 128;
    assert_int_equal(ns_node_init(&node_a, &c, arena_a, sizeof arena_a), NS_OK);
#if NS_CFG_DIGEST_MAX_ENTRIES < 255
    c.digest.entries_per_tick = (uint8_t)(NS_CFG_DIGEST_MAX_ENTRIES + 1);
    assert_int_equal(ns_node_init(&node_a, &c, arena_a, sizeof arena_a), NS_ERR_ARG); /* more than the build holds */
#endif
    /* The ids are the spec's [dissemination] order: paper, refresh, digest. */
    assert_int_equal(NS_DISSEM_PAPER, 0);
    assert_int_equal(NS_DISSEM_REFRESH, 1);
    assert_int_equal(NS_DISSEM_DIGEST, 2);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_known_tile_hash),
        cmocka_unit_test(test_cache_follows_random_changes),
        cmocka_unit_test(test_tree_shapes),
        cmocka_unit_test(test_config_ranges),
        cmocka_unit_test(test_trickle_jitter_and_doubling),
        cmocka_unit_test(test_trickle_suppression_and_reset),
        cmocka_unit_test(test_receive_rules),
        cmocka_unit_test(test_node_digest_repairs_a_lost_delta),
        cmocka_unit_test(test_node_refuses_entry_outside_tree),
        cmocka_unit_test(test_answers_served_cyclically),
        cmocka_unit_test(test_hot_list),
        cmocka_unit_test(test_node_config_checks),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
