#include "ns_test_util.h"

#include "ns_codec.h"
#include "ns_crc.h"

static uint8_t frame[NS_LIMITS_MAX_FRAME_BYTES];

static ns_header_t header(void)
{
    ns_header_t h;
    memset(&h, 0, sizeof h);
    h.version = NS_PROTOCOL_VERSION;
    h.sender_id = 4;
    h.seq = 0xBEEF;
    h.pose_x_cm = -300;
    h.pose_y_cm = 12;
    h.pose_heading = 200;
    return h;
}

/* A frame with one record of random cells over `cover`; returns its length. */
static size_t one_record_frame(uint32_t *s, uint64_t cover, uint8_t alphabet)
{
    ns_writer_t w;
    ns_header_t h = header();
    uint8_t cells[64];
    size_t len = 0;
    unsigned i;
    for (i = 0; i < 64u; i++) {
        cells[i] = (uint8_t)(nst_rand(s) % alphabet);
    }
    assert_int_equal(ns_encode_begin(&w, frame, sizeof frame, &h), NS_OK);
    assert_int_equal(ns_encode_record(&w, 3, NS_VERSION_MAX_VALUE, 0, 0, 0, cells, cover), NS_OK);
    assert_int_equal(ns_encode_finish(&w, &len), NS_OK);
    return len;
}

static void test_roundtrip_every_encoding(void **state)
{
    uint32_t s = 1;
    int k;
    (void)state;
    for (k = 0; k < 300; k++) {
        uint64_t cover = (k % 3 == 0) ? NS_MASK_ALL
                                      : (((uint64_t)nst_rand(&s) << 40) ^ nst_rand(&s)) | 1u;
        size_t len = one_record_frame(&s, cover, (uint8_t)(1 + k % 7));
        ns_header_t h;
        ns_reader_t rd;
        ns_record_t rec;
        assert_int_equal(ns_decode_open(frame, len, &h, &rd), NS_OK);
        assert_int_equal(h.seq, 0xBEEF);
        assert_int_equal(h.pose_x_cm, -300);
        assert_int_equal(h.record_count, 1);
        assert_int_equal(ns_decode_next(&rd, &rec), NS_OK);
        assert_true(rec.cover == (cover == NS_MASK_ALL ? NS_MASK_ALL : cover));
        assert_int_equal(rec.enc == NS_ENC_RLE, cover != NS_MASK_ALL);
        assert_int_equal(ns_decode_close(&rd), NS_OK);
    }
}

/* Every prefix of a valid frame, re-trailered with a correct CRC, is rejected with "short"
 * (or accepted when it ends exactly on a record boundary with the right count: never here,
 * since the count says one record) and never read past: ASan checks the reads. */
static void test_truncations_are_short(void **state)
{
    uint32_t s = 9;
    size_t len = one_record_frame(&s, NS_MASK_ALL, 200);
    static uint8_t cut[NS_LIMITS_MAX_FRAME_BYTES];
    size_t n;
    (void)state;
    for (n = NS_HEADER_BYTES; n + NS_CRC_BYTES < len; n++) {
        uint16_t crc = 0;
        memcpy(cut, frame, n);
        assert_int_equal(ns_crc16(cut, n, &crc), NS_OK);
        cut[n] = (uint8_t)(crc & 0xFFu);
        cut[n + 1] = (uint8_t)(crc >> 8);
        assert_int_equal(ns_decode_check(cut, n + 2, NULL), NS_ERR_SHORT);
    }
}

static void test_header_checks_in_order(void **state)
{
    uint8_t f[13] = {0x20, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    uint16_t crc = 0;
    (void)state;
    assert_int_equal(ns_decode_check(f, 12, NULL), NS_ERR_SHORT);
    assert_int_equal(ns_decode_check(f, 13, NULL), NS_ERR_CRC);
    assert_int_equal(ns_decode_check(frame, NS_LIMITS_MAX_FRAME_BYTES + 1, NULL),
                     NS_ERR_OVERSIZE);
    f[0] = 0x14; /* version 1 and a flag: the version is checked first */
    assert_int_equal(ns_crc16(f, 11, &crc), NS_OK);
    f[11] = (uint8_t)crc;
    f[12] = (uint8_t)(crc >> 8);
    assert_int_equal(ns_decode_check(f, 13, NULL), NS_ERR_BAD_VERSION);
    f[0] = 0x24; /* version 2, flag bit 2 */
    assert_int_equal(ns_crc16(f, 11, &crc), NS_OK);
    f[11] = (uint8_t)crc;
    f[12] = (uint8_t)(crc >> 8);
    assert_int_equal(ns_decode_check(f, 13, NULL), NS_ERR_BAD_FLAGS);
    f[0] = 0x22; /* DIGEST without a section: the count byte is missing */
    assert_int_equal(ns_crc16(f, 11, &crc), NS_OK);
    f[11] = (uint8_t)crc;
    f[12] = (uint8_t)(crc >> 8);
    assert_int_equal(ns_decode_check(f, 13, NULL), NS_ERR_SHORT);
}

static void test_encoder_refuses_bad_fields(void **state)
{
    ns_writer_t w;
    ns_header_t h = header();
    uint8_t cells[64];
    uint8_t small[30];
    (void)state;
    memset(cells, 0x11, sizeof cells); /* rank 128 */
    assert_int_equal(ns_encode_begin(&w, frame, sizeof frame, &h), NS_OK);
    assert_int_equal(ns_encode_record(&w, 0, 127, 0, 0, 0, cells, NS_MASK_ALL), NS_ERR_ARG);
    assert_int_equal(ns_encode_record(&w, 0, 200, 1, 0, 0, cells, NS_MASK_ALL), NS_ERR_ARG);
    assert_int_equal(ns_encode_record(&w, 0, 200, 0, 2, 0, cells, NS_MASK_ALL), NS_ERR_ARG);
    assert_int_equal(ns_encode_record(&w, 0, 200, 0, 0, 0, cells, 0), NS_ERR_ARG);
    assert_int_equal(ns_encode_record(&w, 0, 7682, 0, 0, 0, cells, NS_MASK_ALL), NS_ERR_ARG);
    assert_int_equal(ns_encode_record(NULL, 0, 200, 0, 0, 0, cells, NS_MASK_ALL), NS_ERR_ARG);
    h.sender_id = NS_SENDER_ID_RESERVED;
    assert_int_equal(ns_encode_begin(&w, frame, sizeof frame, &h), NS_ERR_ARG);
    h.sender_id = 1;
    assert_int_equal(ns_encode_begin(&w, small, 12, &h), NS_ERR_SHORT);
    assert_int_equal(ns_encode_begin(&w, small, sizeof small, &h), NS_OK);
    /* A FULL record (64 + 5 bytes) does not fit 30 bytes; the writer is left unchanged. */
    memset(cells, 0, 32);
    {
        unsigned i;
        for (i = 0; i < 64u; i++) {
            cells[i] = (uint8_t)i;
        }
    }
    assert_int_equal(ns_encode_record(&w, 0, 7000, 0, 0, 0, cells, NS_MASK_ALL), NS_ERR_SHORT);
    assert_int_equal(w.pos, NS_HEADER_BYTES);
}

static void test_null_and_misuse(void **state)
{
    ns_header_t h;
    ns_reader_t rd;
    ns_record_t rec;
    (void)state;
    assert_int_equal(ns_decode_open(NULL, 5, &h, &rd), NS_ERR_ARG);
    assert_int_equal(ns_decode_open(frame, 12, NULL, &rd), NS_ERR_ARG);
    assert_int_equal(ns_decode_check(NULL, 0, NULL), NS_ERR_SHORT);
    memset(&rd, 0, sizeof rd);
    assert_int_equal(ns_decode_next(&rd, &rec), NS_ERR_ARG);
    assert_int_equal(ns_decode_next(NULL, &rec), NS_ERR_ARG);
}

/* The record walk reports one past the largest tile id, so that a caller checks a map's own
 * range after the codec's checks (a codec error comes first), before it knows which map. */
static void test_walk_reports_the_tile_end_after_the_codec(void **state)
{
    uint32_t s = 5;
    size_t len = one_record_frame(&s, NS_MASK_ALL, 3); /* tile 3 */
    ns_header_t h;
    ns_reader_t rd;
    ns_record_t rec;
    uint32_t tile_end = 7u;
    uint16_t crc = 0;
    (void)state;
    assert_int_equal(ns_decode_walk(frame, len, &h, &rd, &rec, &tile_end), NS_OK);
    assert_int_equal(tile_end, 4u); /* in a 4-tile map, out of a 3-tile one */
    assert_int_equal(rd.left, 0);
    assert_int_equal(rec.tile_id, 3);
    /* Cut the record short (CRC made good again): "short", and no tile end. */
    assert_int_equal(ns_crc16(frame, len - NS_CRC_BYTES - 1u, &crc), NS_OK);
    frame[len - NS_CRC_BYTES - 1u] = (uint8_t)(crc & 0xFFu);
    frame[len - NS_CRC_BYTES] = (uint8_t)(crc >> 8);
    tile_end = 7u;
    assert_int_equal(ns_decode_walk(frame, len - 1u, &h, &rd, &rec, &tile_end), NS_ERR_SHORT);
    assert_int_equal(tile_end, 0u);
    assert_int_equal(ns_decode_walk(frame, len, &h, &rd, NULL, &tile_end), NS_ERR_ARG);
    assert_int_equal(ns_decode_walk(frame, len, &h, &rd, &rec, NULL), NS_ERR_ARG);
}

/* A frame without records has tile end 0: in range of any map, however small. */
static void test_walk_of_a_frame_without_records_has_tile_end_zero(void **state)
{
    ns_writer_t w;
    ns_header_t h = header();
    ns_reader_t rd;
    ns_record_t rec;
    size_t len = 0;
    uint32_t tile_end = 7u;
    (void)state;
    assert_int_equal(ns_encode_begin(&w, frame, sizeof frame, &h), NS_OK);
    assert_int_equal(ns_encode_finish(&w, &len), NS_OK);
    assert_int_equal(ns_decode_walk(frame, len, &h, &rd, &rec, &tile_end), NS_OK);
    assert_int_equal(tile_end, 0u);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_roundtrip_every_encoding),
        cmocka_unit_test(test_truncations_are_short),
        cmocka_unit_test(test_header_checks_in_order),
        cmocka_unit_test(test_encoder_refuses_bad_fields),
        cmocka_unit_test(test_null_and_misuse),
        cmocka_unit_test(test_walk_reports_the_tile_end_after_the_codec),
        cmocka_unit_test(test_walk_of_a_frame_without_records_has_tile_end_zero),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
