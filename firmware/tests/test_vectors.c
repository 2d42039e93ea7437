/* Replays every case of protocol/vectors/ JSON files against the C core: the same bytes from the
 * same fields, the same fields from the bytes, the same rejections with the same code, the
 * same CRCs and the same joins. */
#include "ns_test_util.h"

#include "ns_auth.h"
#include "ns_crc.h"
#include "ns_merge.h"
#include "ns_vectors.h"

static void test_every_vector_is_replayed(void **state)
{
    size_t i;
    (void)state;
    for (i = 0; i < nsv_not_in_firmware_count; i++) {
        print_message("vector file not replayed, feature not in the firmware: %s\n",
                      nsv_not_in_firmware[i]);
    }
    for (i = 0; i < nsv_unhandled_count; i++) {
        print_error("vector not replayed by the C tests: %s\n", nsv_unhandled[i]);
    }
    assert_int_equal(nsv_unhandled_count, 0);
    assert_true(nsv_crc_count > 0 && nsv_valid_count > 0 && nsv_invalid_count > 0 &&
                nsv_merge_count > 0 && nsv_auth_count > 0);
}

static void test_crc_vectors(void **state)
{
    size_t i;
    (void)state;
    for (i = 0; i < nsv_crc_count; i++) {
        uint16_t crc = 0;
        assert_int_equal(ns_crc16(nsv_crc[i].data, nsv_crc[i].len, &crc), NS_OK);
        if (crc != nsv_crc[i].crc) {
            fail_msg("%s: crc 0x%04x, want 0x%04x", nsv_crc[i].name, crc, nsv_crc[i].crc);
        }
    }
}

static void test_valid_vectors_encode_and_decode(void **state)
{
    static uint8_t out[NS_LIMITS_MAX_FRAME_BYTES];
    size_t i;
    (void)state;
    for (i = 0; i < nsv_valid_count; i++) {
        const nsv_valid_t *v = &nsv_valid[i];
        ns_header_t h;
        ns_writer_t w;
        ns_reader_t rd;
        size_t len = 0;
        size_t k;
        memset(&h, 0, sizeof h);
        h.flags = v->flags;
        h.version = NS_PROTOCOL_VERSION;
        h.sender_id = v->sender_id;
        h.seq = v->seq;
        h.pose_x_cm = v->x_cm;
        h.pose_y_cm = v->y_cm;
        h.pose_heading = v->heading;
        assert_int_equal(ns_encode_begin(&w, out, sizeof out, &h), NS_OK);
        for (k = 0; k < v->n_records; k++) {
            const nsv_record_t *r = &v->records[k];
            assert_int_equal(ns_encode_record(&w, r->tile_id, r->version, r->fine, r->quadrant,
                                              r->refined, r->block, r->mask),
                             NS_OK);
        }
        if (v->n_digest > 0u) {
            assert_int_equal(ns_encode_digest(&w, v->digest, v->n_digest), NS_OK);
        }
        assert_int_equal(ns_encode_finish(&w, &len), NS_OK);
        if (len != v->frame_len || memcmp(out, v->frame, len) != 0) {
            fail_msg("%s: encoded bytes differ from the vector", v->name);
        }
        /* And back: the decoder yields the vector's fields. */
        memset(&h, 0xAA, sizeof h);
        assert_int_equal(ns_decode_open(v->frame, v->frame_len, &h, &rd), NS_OK);
        assert_int_equal(h.sender_id, v->sender_id);
        assert_int_equal(h.seq, v->seq);
        assert_int_equal(h.pose_x_cm, v->x_cm);
        assert_int_equal(h.pose_y_cm, v->y_cm);
        assert_int_equal(h.pose_heading, v->heading);
        assert_int_equal(h.record_count, v->n_records);
        for (k = 0; k < v->n_records; k++) {
            ns_record_t rec;
            const nsv_record_t *r = &v->records[k];
            unsigned c;
            assert_int_equal(ns_decode_next(&rd, &rec), NS_OK);
            assert_int_equal(rec.tile_id, r->tile_id);
            assert_int_equal(rec.version, r->version);
            assert_int_equal(rec.fine, r->fine);
            assert_int_equal(rec.quadrant, r->quadrant);
            assert_int_equal(rec.refined, r->refined);
            assert_true(rec.cover == r->mask);
            for (c = 0; c < 64u; c++) {
                if (((r->mask >> c) & 1u) != 0u) {
                    assert_int_equal(rec.cells[c], r->block[c]);
                }
            }
        }
        assert_int_equal(ns_decode_close(&rd), NS_OK);
        assert_int_equal(rd.digest_count, v->n_digest);
        assert_int_equal(h.flags, v->n_digest > 0u ? NS_DIGEST_FLAG : 0);
        for (k = 0; k < v->n_digest; k++) {
            ns_digest_entry_t e;
            assert_int_equal(ns_decode_digest_entry(&rd, (unsigned)k, &e), NS_OK);
            assert_int_equal(e.level, v->digest[k].level);
            assert_int_equal(e.index, v->digest[k].index);
            assert_true(e.hash == v->digest[k].hash);
        }
        assert_int_equal(ns_decode_check(v->frame, v->frame_len, NULL), NS_OK);
    }
}

static void test_invalid_vectors_rejected_with_same_code(void **state)
{
    size_t i;
    (void)state;
    for (i = 0; i < nsv_invalid_count; i++) {
        const nsv_invalid_t *v = &nsv_invalid[i];
        ns_err_t err = ns_decode_check(v->frame, v->len, NULL);
        if ((int)err != v->code) {
            fail_msg("%s: C says %d, the vector says %d (%s)", v->name, (int)err, v->code,
                     v->error);
        }
    }
}

static void test_merge_vectors(void **state)
{
    static ns_map_t map;
    static uint64_t arena[NS_MAP_ARENA_BYTES(1) / 8u];
    size_t i;
    (void)state;
    for (i = 0; i < nsv_merge_count; i++) {
        const nsv_merge_t *v = &nsv_merge[i];
        ns_record_t rec;
        uint8_t view[64];
        int order;
        for (order = 0; order < 2; order++) { /* a then b, and b then a */
            assert_int_equal(ns_map_init(&map, 1, 1, arena, sizeof arena), NS_OK);
            memset(&rec, 0, sizeof rec);
            rec.cover = NS_MASK_ALL;
            memcpy(rec.cells, order == 0 ? v->a : v->b, 64);
            assert_int_equal(ns_merge_record(&map, &rec), NS_OK);
            memcpy(rec.cells, order == 0 ? v->b : v->a, 64);
            assert_int_equal(ns_merge_record(&map, &rec), NS_OK);
            assert_int_equal(ns_map_coarse_view(&map, 0, view), NS_OK);
            if (memcmp(view, v->join, 64) != 0) {
                fail_msg("%s: join differs (order %d)", v->name, order);
            }
        }
    }
}

static void test_auth_vectors(void **state)
{
    static uint8_t plain[NS_LIMITS_MAX_FRAME_BYTES];
    size_t i;
    (void)state;
    for (i = 0; i < nsv_auth_count; i++) {
        const nsv_auth_t *v = &nsv_auth[i];
        ns_auth_config_t cfg;
        ns_auth_replay_t rp;
        size_t k;
        size_t plain_len = 0;
        uint16_t sender = 0;
        uint64_t counter = 0;
        ns_err_t err;
        assert_int_equal(ns_auth_config_init(&cfg, v->key, v->roster, v->n_roster), NS_OK);
        assert_int_equal(ns_auth_replay_init(&rp, &cfg), NS_OK);
        for (k = 0; k < v->n_replay; k++) {
            assert_int_equal(ns_auth_replay_accept(&rp, v->replay[k].sender, v->replay[k].counter),
                             NS_OK);
        }
        err = ns_auth_open(&cfg, &rp, v->frame, v->len, plain, sizeof plain, &plain_len, &sender,
                           &counter);
        if ((int)err != v->code) {
            fail_msg("%s: C says %d, the vector says %d", v->name, (int)err, v->code);
        }
        if (err == NS_OK) {
            assert_int_equal(plain_len, v->plain_len);
            assert_memory_equal(plain, v->plain, plain_len);
            assert_true(counter == v->counter);
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_every_vector_is_replayed),
        cmocka_unit_test(test_crc_vectors),
        cmocka_unit_test(test_valid_vectors_encode_and_decode),
        cmocka_unit_test(test_invalid_vectors_rejected_with_same_code),
        cmocka_unit_test(test_merge_vectors),
        cmocka_unit_test(test_auth_vectors),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
