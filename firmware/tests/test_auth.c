/* Authenticated frames in C: seal/open round trip, each rejection reason, the replay state,
 * and a node that rejects before any merge (its map unchanged, the reason counted). */
#include "ns_test_util.h"

#include "ns_auth.h"
#include "ns_codec.h"
#include "ns_crc.h"

static ns_node_t tx, rx, before;
static uint64_t arena_tx[NS_NODE_STATIC_ARENA_WORDS];
static uint64_t arena_rx[NS_NODE_STATIC_ARENA_WORDS];
static uint64_t arena_before[NS_NODE_STATIC_ARENA_WORDS];
static ns_auth_config_t cfg;
static ns_auth_replay_t rp;
static const uint16_t ROSTER[] = {7, 1, 3, 2}; /* any order: stored sorted */
#define N_ROSTER (sizeof ROSTER / sizeof ROSTER[0])

static void setup_key(void)
{
    uint8_t key[NS_AUTH_KEY_BYTES];
    size_t i;
    for (i = 0; i < sizeof key; i++) {
        key[i] = (uint8_t)i; /* the documented test key 00..0f */
    }
    assert_int_equal(ns_auth_config_init(&cfg, key, ROSTER, N_ROSTER), NS_OK);
    assert_int_equal(ns_auth_replay_init(&rp, &cfg), NS_OK);
}

/* The replay state's next acceptable counter for roster id `id`. */
static uint64_t next_of(uint16_t id)
{
    uint32_t slot = 0;
    assert_int_equal(ns_auth_roster_slot(&cfg, id, &slot), NS_OK);
    return rp.next[slot];
}

/* A plain frame with records from robot `id` after a few ticks of random beams. */
static size_t plain_frame(uint8_t id, uint8_t *out, size_t cap)
{
    ns_node_config_t nc;
    ns_pose_t pose = {10, 20, 3};
    ns_beam_t beams[16];
    uint32_t s = 5u + id;
    size_t len = 0;
    int k;
    assert_int_equal(ns_node_config_default(&nc, id, 5, 4), NS_OK);
    nc.budget_bytes = (uint16_t)(110 - NS_AUTH_TRAILER_BYTES);
    assert_int_equal(ns_node_init(&tx, &nc, arena_tx, sizeof arena_tx), NS_OK);
    for (k = 0; k < 3; k++) {
        nst_beams(&s, beams, 16, 80, 64);
        assert_int_equal(ns_node_tick(&tx, 0, &pose, beams, 16, out, cap, &len), NS_OK);
    }
    assert_true(len > NS_PACKET_OVERHEAD_BYTES);
    return len;
}

static void init_rx(void)
{
    ns_node_config_t nc;
    assert_int_equal(ns_node_config_default(&nc, 2, 5, 4), NS_OK);
    assert_int_equal(ns_node_init(&rx, &nc, arena_rx, sizeof arena_rx), NS_OK);
}

static void fix_crc(uint8_t *f, size_t len)
{
    uint16_t crc = 0;
    assert_int_equal(ns_crc16(f, len - 2u, &crc), NS_OK);
    f[len - 2u] = (uint8_t)crc;
    f[len - 1u] = (uint8_t)(crc >> 8);
}

static void test_seal_open_round_trip(void **state)
{
    uint8_t plain[NS_LIMITS_MAX_FRAME_BYTES], sealed[NS_LIMITS_MAX_FRAME_BYTES];
    uint8_t back[NS_LIMITS_MAX_FRAME_BYTES];
    size_t n, m = 0, k = 0;
    uint16_t who = 0;
    uint64_t ctr = 0, c;
    (void)state;
    setup_key();
    n = plain_frame(3, plain, sizeof plain);
    assert_int_equal(ns_auth_counter(5, 9, &c), NS_OK);
    assert_int_equal(ns_auth_seal(&cfg, c, plain, n, sealed, sizeof sealed, &m), NS_OK);
    assert_int_equal(m, n + NS_AUTH_TRAILER_BYTES);
    assert_true(m <= 110);
    assert_int_equal(sealed[0] & 0x0F, NS_AUTH_FLAG);
    assert_int_equal(ns_decode_check(sealed, m, NULL), NS_ERR_BAD_FLAGS); /* plain decoder */
    assert_int_equal(ns_auth_open(&cfg, &rp, sealed, m, back, sizeof back, &k, &who, &ctr),
                     NS_OK);
    assert_int_equal(k, n);
    assert_memory_equal(back, plain, n);
    assert_int_equal(who, 3);
    assert_true(ctr == ((uint64_t)5 << NS_AUTH_COUNTER_FRAME_BITS | 9u));
}

static void test_each_rejection_leaves_the_map_unchanged(void **state)
{
    uint8_t plain[NS_LIMITS_MAX_FRAME_BYTES], sealed[NS_LIMITS_MAX_FRAME_BYTES];
    uint8_t bad[NS_LIMITS_MAX_FRAME_BYTES];
    uint8_t other_key[NS_AUTH_KEY_BYTES] = {0};
    ns_auth_config_t wrong;
    size_t n, m = 0, m9 = 0;
    uint64_t c = 100;
    (void)state;
    setup_key();
    init_rx();
    n = plain_frame(1, plain, sizeof plain);
    assert_int_equal(ns_auth_seal(&cfg, c, plain, n, sealed, sizeof sealed, &m), NS_OK);
    nst_copy_node(&before, arena_before, &rx);

    /* bad tag: one tag bit flipped, CRC fixed up */
    memcpy(bad, sealed, m);
    bad[m - 3u] ^= 0x01u;
    fix_crc(bad, m);
    assert_int_equal(ns_auth_on_packet(&rx, &cfg, &rp, bad, m, 0), NS_ERR_BAD_TAG);
    /* bad tag: sealed under another key */
    assert_int_equal(ns_auth_config_init(&wrong, other_key, ROSTER, N_ROSTER), NS_OK);
    assert_int_equal(ns_auth_seal(&wrong, c, plain, n, bad, sizeof bad, &m9), NS_OK);
    assert_int_equal(ns_auth_on_packet(&rx, &cfg, &rp, bad, m9, 0), NS_ERR_BAD_TAG);
    /* unknown sender: sender 9 is not in the roster (tag is right for the edited header) */
    memcpy(bad, plain, n);
    bad[1] = 9;
    fix_crc(bad, n);
    assert_int_equal(ns_auth_seal(&cfg, c, bad, n, bad, sizeof bad, &m9), NS_OK);
    assert_int_equal(ns_auth_on_packet(&rx, &cfg, &rp, bad, m9, 0), NS_ERR_UNKNOWN_SENDER);
    /* truncated trailer: a 26-byte frame with AUTH set */
    memcpy(bad, sealed, NS_AUTH_MIN_FRAME_BYTES - 1u);
    bad[NS_HEADER_RECORD_COUNT_OFFSET] = 0; /* record_count 0 */
    fix_crc(bad, NS_AUTH_MIN_FRAME_BYTES - 1u);
    assert_int_equal(ns_auth_on_packet(&rx, &cfg, &rp, bad, NS_AUTH_MIN_FRAME_BYTES - 1u, 0),
                     NS_ERR_SHORT);
    /* a plain frame at an authenticating node */
    assert_int_equal(ns_auth_on_packet(&rx, &cfg, &rp, plain, n, 0), NS_ERR_UNAUTHENTICATED);
    assert_true(nst_same_state(&rx, &before));
    assert_int_equal(rx.rejected[-NS_ERR_BAD_TAG], 2);
    assert_int_equal(rx.rejected[-NS_ERR_UNKNOWN_SENDER], 1);
    assert_int_equal(rx.rejected[-NS_ERR_SHORT], 1);
    assert_int_equal(rx.rejected[-NS_ERR_UNAUTHENTICATED], 1);
    assert_true(next_of(1) == 0u);

    /* the genuine frame is accepted once, then its replay is rejected */
    assert_int_equal(ns_auth_on_packet(&rx, &cfg, &rp, sealed, m, 0), NS_OK);
    assert_false(nst_same_state(&rx, &before));
    assert_true(next_of(1) == c + 1u);
    nst_copy_node(&before, arena_before, &rx);
    assert_int_equal(ns_auth_on_packet(&rx, &cfg, &rp, sealed, m, 0), NS_ERR_REPLAY);
    assert_int_equal(ns_auth_seal(&cfg, c - 1u, plain, n, bad, sizeof bad, &m9), NS_OK);
    assert_int_equal(ns_auth_on_packet(&rx, &cfg, &rp, bad, m9, 0), NS_ERR_REPLAY);
    assert_int_equal(rx.rejected[-NS_ERR_REPLAY], 2);
    assert_true(nst_same_state(&rx, &before));
    /* a later counter passes */
    assert_int_equal(ns_auth_seal(&cfg, c + 7u, plain, n, bad, sizeof bad, &m9), NS_OK);
    assert_int_equal(ns_auth_on_packet(&rx, &cfg, &rp, bad, m9, 0), NS_OK);
    assert_true(next_of(1) == c + 8u);
}

static void test_replay_state_persists(void **state)
{
    static const uint16_t ids[] = {60000, 4, 300};
    uint8_t key[NS_AUTH_KEY_BYTES] = {0};
    uint8_t buf[NS_AUTH_REPLAY_BYTES];
    ns_auth_config_t c3, other;
    ns_auth_replay_t back;
    size_t len = 0;
    (void)state;
    assert_int_equal(ns_auth_config_init(&c3, key, ids, 3), NS_OK);
    assert_int_equal(ns_auth_replay_init(&rp, &c3), NS_OK);
    assert_int_equal(ns_auth_replay_accept(&rp, 4, 77), NS_OK);
    assert_int_equal(ns_auth_replay_accept(&rp, 4, 50), NS_OK); /* never goes down */
    assert_int_equal(ns_auth_replay_accept(&rp, 60000, NS_AUTH_COUNTER_MAX), NS_OK);
    assert_int_equal(ns_auth_replay_accept(&rp, 5, 1), NS_ERR_ARG); /* not in the roster */
    assert_int_equal(ns_auth_replay_export(&rp, buf, 3 * NS_AUTH_REPLAY_ENTRY_BYTES - 1u, &len),
                     NS_ERR_SHORT);
    assert_int_equal(ns_auth_replay_export(&rp, buf, sizeof buf, &len), NS_OK);
    assert_int_equal(len, 3 * NS_AUTH_REPLAY_ENTRY_BYTES);
    /* ascending ids: 4, 300, 60000; each u16 id then u48 next */
    assert_int_equal(buf[0], 4);
    assert_int_equal(buf[1], 0);
    assert_int_equal(buf[2], 78);
    assert_int_equal(buf[8], 300 & 0xFF);
    assert_int_equal(buf[9], 300 >> 8);
    assert_int_equal(ns_auth_replay_import(&back, &c3, buf, len), NS_OK);
    assert_true(back.next[0] == 78u);
    assert_true(back.next[2] == NS_AUTH_COUNTER_MAX); /* saturated: still rejects all */
    assert_int_equal(ns_auth_replay_import(&back, &c3, buf, len - 1u), NS_ERR_ARG);
    /* a state saved under another roster is refused */
    assert_int_equal(ns_auth_config_init(&other, key, ids, 2), NS_OK);
    assert_int_equal(ns_auth_replay_import(&back, &other, buf, 2 * NS_AUTH_REPLAY_ENTRY_BYTES),
                     NS_ERR_ARG);
    /* duplicates and the reserved id are refused; a roster of the build's size fits */
    {
        static uint16_t many[NS_CFG_AUTH_MAX_ROSTER + 1];
        uint16_t dup[2] = {9, 9};
        size_t i;
        for (i = 0; i <= NS_CFG_AUTH_MAX_ROSTER; i++) {
            many[i] = (uint16_t)(1000u + 3u * i);
        }
        assert_int_equal(ns_auth_config_init(&other, key, dup, 2), NS_ERR_ARG);
        assert_int_equal(ns_auth_config_init(&other, key, many, NS_CFG_AUTH_MAX_ROSTER), NS_OK);
        assert_int_equal(ns_auth_config_init(&other, key, many, NS_CFG_AUTH_MAX_ROSTER + 1u),
                         NS_ERR_ARG);
    }
}

static void test_argument_bounds(void **state)
{
    uint8_t plain[NS_LIMITS_MAX_FRAME_BYTES], out[NS_LIMITS_MAX_FRAME_BYTES];
    uint16_t ids[1] = {NS_SENDER_ID_RESERVED};
    uint64_t c = 0;
    size_t n, m = 0;
    (void)state;
    setup_key();
    assert_int_equal(ns_auth_counter(1u << 24, 0, &c), NS_ERR_ARG);
    assert_int_equal(ns_auth_counter(0, 1u << 24, &c), NS_ERR_ARG);
    assert_int_equal(ns_auth_config_init(&cfg, plain, ids, 1), NS_ERR_ARG);
    setup_key();
    n = plain_frame(2, plain, sizeof plain);
    assert_int_equal(ns_auth_seal(&cfg, NS_AUTH_COUNTER_MAX + 1u, plain, n, out, sizeof out, &m),
                     NS_ERR_ARG);
    assert_int_equal(ns_auth_seal(&cfg, 1, plain, n, out, n, &m), NS_ERR_SHORT);
    plain[0] |= 1u;
    assert_int_equal(ns_auth_seal(&cfg, 1, plain, n, out, sizeof out, &m), NS_ERR_ARG);
}

static void test_plausibility_clip(void **state)
{
    uint8_t plain[NS_LIMITS_MAX_FRAME_BYTES], out[NS_LIMITS_MAX_FRAME_BYTES];
    ns_header_t h;
    ns_reader_t rd;
    ns_record_t rec;
    size_t n, m = 0, i;
    (void)state;
    n = plain_frame(2, plain, sizeof plain);
    assert_int_equal(ns_plaus_clip_frame(plain, n, 3, 15, out, sizeof out, &m), NS_OK);
    assert_true(m <= n);
    assert_int_equal(ns_decode_open(out, m, &h, &rd), NS_OK);
    assert_true(h.record_count > 0);
    while (rd.left > 0u) {
        assert_int_equal(ns_decode_next(&rd, &rec), NS_OK);
        for (i = 0; i < NS_BLOCK_CELLS; i++) {
            assert_true(rec.cells[i] >> 4 <= 3);
        }
    }
    {
        /* a saturated FULL-cover record (MAJ 0xF7) clips to 0x37 in every cell */
        ns_header_t hh = {0, NS_PROTOCOL_VERSION, 4, 1, 0, 0, 0, 0};
        ns_writer_t w;
        uint8_t cells[NS_BLOCK_CELLS];
        size_t k;
        for (k = 0; k < NS_BLOCK_CELLS; k++) {
            cells[k] = k == 5u ? 0xFEu : 0xF7u;
        }
        assert_int_equal(ns_encode_begin(&w, plain, sizeof plain, &hh), NS_OK);
        assert_int_equal(ns_encode_record(&w, 3, 2000, 0, 0, 0, cells, NS_MASK_ALL), NS_OK);
        assert_int_equal(ns_encode_finish(&w, &n), NS_OK);
        assert_int_equal(ns_plaus_clip_frame(plain, n, 3, 15, out, sizeof out, &m), NS_OK);
        assert_int_equal(ns_decode_open(out, m, &h, &rd), NS_OK);
        assert_int_equal(ns_decode_next(&rd, &rec), NS_OK);
        assert_int_equal(rec.cells[0], 0x37);
        assert_int_equal(rec.cells[5], 0x3E);
        assert_int_equal(rec.version, 2000);
        n = plain_frame(2, plain, sizeof plain);
    }
    /* caps of 15 change nothing: the same canonical bytes */
    assert_int_equal(ns_plaus_clip_frame(plain, n, 15, 15, out, sizeof out, &m), NS_OK);
    assert_int_equal(m, n);
    assert_memory_equal(out, plain, n);
    plain[n - 1u] ^= 1u;
    assert_int_equal(ns_plaus_clip_frame(plain, n, 3, 15, out, sizeof out, &m), NS_ERR_CRC);
    assert_int_equal(ns_plaus_clip_frame(plain, n, 16, 15, out, sizeof out, &m), NS_ERR_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_seal_open_round_trip),
        cmocka_unit_test(test_each_rejection_leaves_the_map_unchanged),
        cmocka_unit_test(test_replay_state_persists),
        cmocka_unit_test(test_argument_bounds),
        cmocka_unit_test(test_plausibility_clip),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
