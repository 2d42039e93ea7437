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

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_check_value),
        cmocka_unit_test(test_incremental_equals_whole),
        cmocka_unit_test(test_null_arguments),
        cmocka_unit_test(test_crc32_check_value),
        cmocka_unit_test(test_crc32_known_values),
        cmocka_unit_test(test_crc32_incremental_equals_whole),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
