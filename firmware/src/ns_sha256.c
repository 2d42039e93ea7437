#include "ns_sha256.h"

/* FIPS 180-4 section 4.2.2: the first 32 bits of the fractional parts of the cube roots of
 * the first 64 primes. */
static const uint32_t K[64] = {
    0x428a2f98u, 0x71374491u, 0xb5c0fbcfu, 0xe9b5dba5u, 0x3956c25bu, 0x59f111f1u, 0x923f82a4u,
    0xab1c5ed5u, 0xd807aa98u, 0x12835b01u, 0x243185beu, 0x550c7dc3u, 0x72be5d74u, 0x80deb1feu,
    0x9bdc06a7u, 0xc19bf174u, 0xe49b69c1u, 0xefbe4786u, 0x0fc19dc6u, 0x240ca1ccu, 0x2de92c6fu,
    0x4a7484aau, 0x5cb0a9dcu, 0x76f988dau, 0x983e5152u, 0xa831c66du, 0xb00327c8u, 0xbf597fc7u,
    0xc6e00bf3u, 0xd5a79147u, 0x06ca6351u, 0x14292967u, 0x27b70a85u, 0x2e1b2138u, 0x4d2c6dfcu,
    0x53380d13u, 0x650a7354u, 0x766a0abbu, 0x81c2c92eu, 0x92722c85u, 0xa2bfe8a1u, 0xa81a664bu,
    0xc24b8b70u, 0xc76c51a3u, 0xd192e819u, 0xd6990624u, 0xf40e3585u, 0x106aa070u, 0x19a4c116u,
    0x1e376c08u, 0x2748774cu, 0x34b0bcb5u, 0x391c0cb3u, 0x4ed8aa4au, 0x5b9cca4fu, 0x682e6ff3u,
    0x748f82eeu, 0x78a5636fu, 0x84c87814u, 0x8cc70208u, 0x90befffau, 0xa4506cebu, 0xbef9a3f7u,
    0xc67178f2u};

/* Section 5.3.3: the initial hash value. */
static const uint32_t H0[8] = {0x6a09e667u, 0xbb67ae85u, 0x3c6ef372u, 0xa54ff53au,
                               0x510e527fu, 0x9b05688cu, 0x1f83d9abu, 0x5be0cd19u};

static uint32_t rotr(uint32_t x, unsigned n)
{
    return (x >> n) | (x << (32u - n));
}

/* Section 6.2.2: one 64-byte block into the hash state. */
static void compress(uint32_t *h, const uint8_t *p)
{
    uint32_t w[64];
    uint32_t a, b, c, d, e, f, g, hh;
    unsigned t;
    for (t = 0; t < 16u; t++) {
        w[t] = (uint32_t)p[4u * t] << 24 | (uint32_t)p[4u * t + 1u] << 16 |
               (uint32_t)p[4u * t + 2u] << 8 | (uint32_t)p[4u * t + 3u];
    }
    for (t = 16; t < 64u; t++) {
        uint32_t s0 = rotr(w[t - 15u], 7) ^ rotr(w[t - 15u], 18) ^ (w[t - 15u] >> 3);
        uint32_t s1 = rotr(w[t - 2u], 17) ^ rotr(w[t - 2u], 19) ^ (w[t - 2u] >> 10);
        w[t] = w[t - 16u] + s0 + w[t - 7u] + s1;
    }
    a = h[0]; b = h[1]; c = h[2]; d = h[3]; e = h[4]; f = h[5]; g = h[6]; hh = h[7];
    for (t = 0; t < 64u; t++) {
        uint32_t big1 = rotr(e, 6) ^ rotr(e, 11) ^ rotr(e, 25);
        uint32_t ch = (e & f) ^ (~e & g);
        uint32_t t1 = hh + big1 + ch + K[t] + w[t];
        uint32_t big0 = rotr(a, 2) ^ rotr(a, 13) ^ rotr(a, 22);
        uint32_t maj = (a & b) ^ (a & c) ^ (b & c);
        uint32_t t2 = big0 + maj;
        hh = g; g = f; f = e; e = d + t1; d = c; c = b; b = a; a = t1 + t2;
    }
    h[0] += a; h[1] += b; h[2] += c; h[3] += d; h[4] += e; h[5] += f; h[6] += g; h[7] += hh;
}

ns_err_t ns_sha256_init(ns_sha256_t *s)
{
    unsigned i;
    if (s == NULL) {
        return NS_ERR_ARG;
    }
    for (i = 0; i < 8u; i++) {
        s->h[i] = H0[i];
    }
    s->total = 0;
    s->fill = 0;
    return NS_OK;
}

ns_err_t ns_sha256_update(ns_sha256_t *s, const uint8_t *data, size_t len)
{
    size_t i;
    if (s == NULL || (data == NULL && len > 0u) || s->fill >= NS_SHA256_BLOCK_BYTES) {
        return NS_ERR_ARG;
    }
    for (i = 0; i < len; i++) {
        s->block[s->fill++] = data[i];
        if (s->fill == NS_SHA256_BLOCK_BYTES) {
            compress(s->h, s->block);
            s->fill = 0;
        }
    }
    s->total += (uint64_t)len;
    return NS_OK;
}

ns_err_t ns_sha256_final(ns_sha256_t *s, uint8_t *out)
{
    uint64_t bits;
    unsigned i;
    if (s == NULL || out == NULL || s->fill >= NS_SHA256_BLOCK_BYTES) {
        return NS_ERR_ARG;
    }
    bits = s->total * 8u;
    /* Section 5.1.1: a 1 bit, zeros up to 56 mod 64, then the length in bits, big-endian. */
    s->block[s->fill++] = 0x80u;
    if (s->fill > 56u) {
        while (s->fill < NS_SHA256_BLOCK_BYTES) {
            s->block[s->fill++] = 0;
        }
        compress(s->h, s->block);
        s->fill = 0;
    }
    while (s->fill < 56u) {
        s->block[s->fill++] = 0;
    }
    for (i = 0; i < 8u; i++) {
        s->block[56u + i] = (uint8_t)(bits >> (56u - 8u * i));
    }
    compress(s->h, s->block);
    for (i = 0; i < 8u; i++) {
        out[4u * i] = (uint8_t)(s->h[i] >> 24);
        out[4u * i + 1u] = (uint8_t)(s->h[i] >> 16);
        out[4u * i + 2u] = (uint8_t)(s->h[i] >> 8);
        out[4u * i + 3u] = (uint8_t)s->h[i];
    }
    s->fill = NS_SHA256_BLOCK_BYTES; /* spent: update/final refuse it until init */
    return NS_OK;
}

ns_err_t ns_sha256(const uint8_t *data, size_t len, uint8_t *out)
{
    ns_sha256_t s;
    ns_err_t err = ns_sha256_init(&s);
    if (err == NS_OK) {
        err = ns_sha256_update(&s, data, len);
    }
    if (err == NS_OK) {
        err = ns_sha256_final(&s, out);
    }
    return err;
}

ns_err_t ns_hmac_sha256(const uint8_t *key, size_t key_len, const uint8_t *msg, size_t msg_len,
                        uint8_t *out)
{
    uint8_t k[NS_SHA256_BLOCK_BYTES];
    uint8_t pad[NS_SHA256_BLOCK_BYTES];
    uint8_t inner[NS_SHA256_BYTES];
    ns_sha256_t s;
    ns_err_t err;
    size_t i;
    if ((key == NULL && key_len > 0u) || (msg == NULL && msg_len > 0u) || out == NULL) {
        return NS_ERR_ARG;
    }
    for (i = 0; i < NS_SHA256_BLOCK_BYTES; i++) {
        k[i] = 0;
    }
    if (key_len > NS_SHA256_BLOCK_BYTES) {
        err = ns_sha256(key, key_len, k); /* RFC 2104: a long key is replaced by its hash */
        if (err != NS_OK) {
            return err;
        }
    } else {
        for (i = 0; i < key_len; i++) {
            k[i] = key[i];
        }
    }
    for (i = 0; i < NS_SHA256_BLOCK_BYTES; i++) {
        pad[i] = (uint8_t)(k[i] ^ 0x36u);
    }
    err = ns_sha256_init(&s);
    if (err == NS_OK) err = ns_sha256_update(&s, pad, sizeof pad);
    if (err == NS_OK) err = ns_sha256_update(&s, msg, msg_len);
    if (err == NS_OK) err = ns_sha256_final(&s, inner);
    for (i = 0; i < NS_SHA256_BLOCK_BYTES; i++) {
        pad[i] = (uint8_t)(k[i] ^ 0x5cu);
    }
    if (err == NS_OK) err = ns_sha256_init(&s);
    if (err == NS_OK) err = ns_sha256_update(&s, pad, sizeof pad);
    if (err == NS_OK) err = ns_sha256_update(&s, inner, sizeof inner);
    if (err == NS_OK) err = ns_sha256_final(&s, out);
    return err;
}
