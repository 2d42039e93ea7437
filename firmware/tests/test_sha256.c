/* SHA-256 against FIPS 180-4's examples and HMAC-SHA-256 against RFC 4231 cases 1-7. */
#include "ns_test_util.h"

#include "ns_sha256.h"

static void hex(const char *s, uint8_t *out, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++) {
        unsigned v = 0;
        int k;
        for (k = 0; k < 2; k++) {
            char c = s[2 * i + (size_t)k];
            v = v * 16u + (unsigned)(c <= '9' ? c - '0' : c - 'a' + 10);
        }
        out[i] = (uint8_t)v;
    }
}

static void check_sha(const uint8_t *msg, size_t len, const char *want_hex)
{
    uint8_t got[32], want[32];
    hex(want_hex, want, 32);
    assert_int_equal(ns_sha256(msg, len, got), NS_OK);
    assert_memory_equal(got, want, 32);
}

static void test_sha256_fips_examples(void **state)
{
    static const char two_block[] = "abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq";
    (void)state;
    check_sha((const uint8_t *)"abc", 3,
              "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
    check_sha(NULL, 0, "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
    check_sha((const uint8_t *)two_block, sizeof two_block - 1u,
              "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
}

static void test_sha256_million_a_incremental(void **state)
{
    uint8_t chunk[1000];
    uint8_t got[32], want[32];
    ns_sha256_t s;
    int i;
    (void)state;
    memset(chunk, 'a', sizeof chunk);
    assert_int_equal(ns_sha256_init(&s), NS_OK);
    for (i = 0; i < 1000; i++) {
        /* uneven pieces cross the 64-byte block boundary at every offset */
        assert_int_equal(ns_sha256_update(&s, chunk, 333), NS_OK);
        assert_int_equal(ns_sha256_update(&s, chunk, 667), NS_OK);
    }
    assert_int_equal(ns_sha256_final(&s, got), NS_OK);
    hex("cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0", want, 32);
    assert_memory_equal(got, want, 32);
    /* a spent context is refused until it is initialised again */
    assert_int_equal(ns_sha256_update(&s, chunk, 1), NS_ERR_ARG);
}

static void test_sha256_padding_lengths(void **state)
{
    /* 55, 56 and 64 bytes: the length fits, just does not fit, and a whole block. */
    uint8_t msg[64];
    uint8_t got[32], want[32];
    (void)state;
    memset(msg, 'a', sizeof msg);
    assert_int_equal(ns_sha256(msg, 55, got), NS_OK);
    hex("9f4390f8d30c2dd92ec9f095b65e2b9ae9b0a925a5258e241c9f1e910f734318", want, 32);
    assert_memory_equal(got, want, 32);
    assert_int_equal(ns_sha256(msg, 56, got), NS_OK);
    hex("b35439a4ac6f0948b6d6f9e3c6af0f5f590ce20f1bde7090ef7970686ec6738a", want, 32);
    assert_memory_equal(got, want, 32);
    assert_int_equal(ns_sha256(msg, 64, got), NS_OK);
    hex("ffe054fe7ae0cb6dc65c3af9b61d5209f439851db43d0ba5997337df154668eb", want, 32);
    assert_memory_equal(got, want, 32);
}

typedef struct {
    uint8_t key_byte; /* 0: the key is 0x01..0x19 (case 4) */
    size_t key_len;
    const char *data;
    uint8_t data_byte;
    size_t data_len;
    const char *mac;
    size_t mac_len;
} rfc4231_t;

static void test_hmac_rfc4231(void **state)
{
    static const rfc4231_t cases[] = {
        {0x0b, 20, "Hi There", 0, 8,
         "b0344c61d8db38535ca8afceaf0bf12b881dc200c9833da726e9376c2e32cff7", 32},
        {'J', 4, "what do ya want for nothing?", 0, 28,
         "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843", 32},
        {0xaa, 20, NULL, 0xdd, 50,
         "773ea91e36800e46854db8ebd09181a72959098b3ef8c122d9635514ced565fe", 32},
        {0, 25, NULL, 0xcd, 50,
         "82558a389a443c0ea4cc819899f2083a85f0faa3e578f8077a2e3ff46729665b", 32},
        {0x0c, 20, "Test With Truncation", 0, 20, "a3b6167473100ee06e0c796c2955552b", 16},
        {0xaa, 131, "Test Using Larger Than Block-Size Key - Hash Key First", 0, 54,
         "60e431591ee0b67f0d8a26aacbf5b77f8e0bc6213728c5140546040f0ee37f54", 32},
        {0xaa, 131,
         "This is a test using a larger than block-size key and a larger than block-size "
         "data. The key needs to be hashed before being used by the HMAC algorithm.",
         0, 152, "9b09ffa71b942fcb27635fbcd5b0e944bfdc63644f0713938a7f51535c3a35e2", 32},
    };
    size_t c;
    (void)state;
    for (c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        uint8_t key[131], data[160], got[32], want[32];
        size_t i;
        const rfc4231_t *t = &cases[c];
        for (i = 0; i < t->key_len; i++) {
            key[i] = t->key_byte ? t->key_byte : (uint8_t)(i + 1u);
        }
        if (c == 1) {
            memcpy(key, "Jefe", 4);
        }
        for (i = 0; i < t->data_len; i++) {
            data[i] = t->data ? (uint8_t)t->data[i] : t->data_byte;
        }
        assert_int_equal(ns_hmac_sha256(key, t->key_len, data, t->data_len, got), NS_OK);
        hex(t->mac, want, t->mac_len);
        assert_memory_equal(got, want, t->mac_len);
    }
}

static void test_null_arguments(void **state)
{
    uint8_t out[32];
    (void)state;
    assert_int_equal(ns_sha256(NULL, 1, out), NS_ERR_ARG);
    assert_int_equal(ns_sha256((const uint8_t *)"a", 1, NULL), NS_ERR_ARG);
    assert_int_equal(ns_sha256_init(NULL), NS_ERR_ARG);
    assert_int_equal(ns_hmac_sha256(NULL, 1, NULL, 0, out), NS_ERR_ARG);
    assert_int_equal(ns_hmac_sha256(NULL, 0, NULL, 0, NULL), NS_ERR_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sha256_fips_examples),
        cmocka_unit_test(test_sha256_million_a_incremental),
        cmocka_unit_test(test_sha256_padding_lengths),
        cmocka_unit_test(test_hmac_rfc4231),
        cmocka_unit_test(test_null_arguments),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
