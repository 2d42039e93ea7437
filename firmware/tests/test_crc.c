#include "ns_test_util.h"

#include "ns_crc.h"

static void test_check_value(void **state)
{
    static const uint8_t digits[] = "123456789";
    uint16_t crc = 0;
    (void)state;
    assert_int_equal(ns_crc16(digits, 9, &crc), NS_OK);
    assert_int_equal(crc, NS_CRC_CHECK);
}

static void test_incremental_equals_whole(void **state)
{
    uint8_t buf[300];
    uint32_t s = 7;
    size_t i;
    uint16_t whole = 0;
    uint16_t part = NS_CRC_INIT;
    (void)state;
    for (i = 0; i < sizeof buf; i++) {
        buf[i] = (uint8_t)nst_rand(&s);
    }
    assert_int_equal(ns_crc16(buf, sizeof buf, &whole), NS_OK);
    assert_int_equal(ns_crc16_update(&part, buf, 100), NS_OK);
    assert_int_equal(ns_crc16_update(&part, buf + 100, 200), NS_OK);
    assert_int_equal(part, whole);
}

static void test_null_arguments(void **state)
{
    uint16_t crc = 0;
    (void)state;
    assert_int_equal(ns_crc16(NULL, 0, &crc), NS_OK);
    assert_int_equal(crc, NS_CRC_INIT);
    assert_int_equal(ns_crc16(NULL, 1, &crc), NS_ERR_ARG);
    assert_int_equal(ns_crc16((const uint8_t *)"a", 1, NULL), NS_ERR_ARG);
    assert_int_equal(ns_crc16_update(NULL, (const uint8_t *)"a", 1), NS_ERR_ARG);
}

static void test_crc32_check_value(void **state)
{
    static const uint8_t digits[] = "123456789";
    uint32_t crc = 0;
    (void)state;
    assert_int_equal(ns_crc32(digits, 9, &crc), NS_OK);
    assert_int_equal(crc, NS_CRC32_CHECK);
    assert_int_equal(ns_crc32(NULL, 0, &crc), NS_OK);
    assert_int_equal(crc, 0u); /* zlib.crc32(b"") == 0 */
}

static void test_crc32_known_values(void **state)
{
    /* zlib.crc32 of b"a", of 256 zero bytes and of bytes(range(256)). */
    uint8_t buf[256];
    uint32_t crc = 0;
    unsigned i;
    (void)state;
    assert_int_equal(ns_crc32((const uint8_t *)"a", 1, &crc), NS_OK);
    assert_int_equal(crc, 0xE8B7BE43u);
    memset(buf, 0, sizeof buf);
    assert_int_equal(ns_crc32(buf, sizeof buf, &crc), NS_OK);
    assert_int_equal(crc, 0x0D968558u);
    for (i = 0; i < 256u; i++) {
        buf[i] = (uint8_t)i;
    }
    assert_int_equal(ns_crc32(buf, sizeof buf, &crc), NS_OK);
    assert_int_equal(crc, 0x29058C73u);
}

static void test_crc32_incremental_equals_whole(void **state)
{
    uint8_t buf[300];
    uint32_t s = 11;
    size_t i;
    uint32_t whole = 0;
    uint32_t reg = NS_CRC32_START;
    (void)state;
    for (i = 0; i < sizeof buf; i++) {
        buf[i] = (uint8_t)nst_rand(&s);
    }
    assert_int_equal(ns_crc32(buf, sizeof buf, &whole), NS_OK);
    assert_int_equal(ns_crc32_update(&reg, buf, 1), NS_OK);
    assert_int_equal(ns_crc32_update(&reg, buf + 1, 150), NS_OK);
    assert_int_equal(ns_crc32_update(&reg, buf + 151, 149), NS_OK);
    assert_int_equal(reg ^ 0xFFFFFFFFu, whole);
    assert_int_equal(ns_crc32(NULL, 1, &whole), NS_ERR_ARG);
    assert_int_equal(ns_crc32(buf, 1, NULL), NS_ERR_ARG);
    assert_int_equal(ns_crc32_update(NULL, buf, 1), NS_ERR_ARG);
}

/* The CRC-32 register a bit at a time: the definition every table path must equal. */
static uint32_t crc32_bitwise(uint32_t c, const uint8_t *buf, size_t len)
{
    size_t i;
    for (i = 0; i < len; i++) {
        unsigned k;
        c ^= buf[i];
        for (k = 0; k < 8u; k++) {
            c = (c >> 1) ^ ((c & 1u) ? 0xEDB88320u : 0u);
        }
    }
    return c;
}

/* Every table entry the eight-byte step reads (NS_CFG_CRC32_SLICE8, decision 1010; the byte
 * loop otherwise): each byte value at each of the eight positions, from two registers, then
 * random buffers of every length to 300 at every alignment, fed whole and in pieces. */
static void crc32_every_entry_and_length(void)
{
    uint8_t buf[320];
    uint32_t s = 11;
    unsigned pos;
    unsigned v;
    size_t len;
    for (pos = 0; pos < 8u; pos++) {
        for (v = 0; v < 256u; v++) {
            uint8_t block[8] = {0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u};
            uint32_t reg0 = 0u;
            uint32_t reg1 = NS_CRC32_START;
            block[pos] = (uint8_t)v;
            assert_int_equal(ns_crc32_update(&reg0, block, 8), NS_OK);
            assert_int_equal(ns_crc32_update(&reg1, block, 8), NS_OK);
            assert_int_equal(reg0, crc32_bitwise(0u, block, 8));
            assert_int_equal(reg1, crc32_bitwise(NS_CRC32_START, block, 8));
        }
    }
    for (len = 0; len < sizeof buf; len++) {
        buf[len] = (uint8_t)nst_rand(&s);
    }
    for (len = 0; len <= 300u; len++) {
        unsigned off;
        for (off = 0; off < 8u; off++) {
            uint32_t whole = NS_CRC32_START;
            uint32_t part = NS_CRC32_START;
            size_t cut = len / 3u;
            assert_int_equal(ns_crc32_update(&whole, buf + off, len), NS_OK);
            assert_int_equal(whole, crc32_bitwise(NS_CRC32_START, buf + off, len));
            assert_int_equal(ns_crc32_update(&part, buf + off, cut), NS_OK);
            assert_int_equal(ns_crc32_update(&part, buf + off + cut, len - cut), NS_OK);
            assert_int_equal(part, whole);
        }
    }
}

/* The byte loop first, then (in a build with NS_CFG_CRC32_SLICE8) the eight-byte step. */
static void test_crc32_every_entry_and_length(void **state)
{
    (void)state;
    crc32_every_entry_and_length();
#if NS_CFG_CRC32_SLICE8
    ns_crc32_tables_init();
    ns_crc32_tables_init(); /* idempotent */
    crc32_every_entry_and_length();
#endif
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_check_value),
        cmocka_unit_test(test_incremental_equals_whole),
        cmocka_unit_test(test_null_arguments),
        cmocka_unit_test(test_crc32_check_value),
        cmocka_unit_test(test_crc32_known_values),
        cmocka_unit_test(test_crc32_incremental_equals_whole),
        cmocka_unit_test(test_crc32_every_entry_and_length),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
