/*
 * SHA-256 (FIPS 180-4) and HMAC-SHA-256 (RFC 2104), written for the authenticated frames
 * (docs/auth.md). Freestanding C99: no C library, no malloc; the context lives with the caller.
 */
#ifndef NS_SHA256_H
#define NS_SHA256_H

#include "ns_common.h"

#define NS_SHA256_BYTES 32u
#define NS_SHA256_BLOCK_BYTES 64u

typedef struct {
    uint32_t h[8];
    uint64_t total; /* bytes hashed so far */
    uint8_t block[NS_SHA256_BLOCK_BYTES];
    uint32_t fill;  /* bytes waiting in block */
} ns_sha256_t;

/* Start a hash in *s (caller-owned). NS_ERR_ARG when s is NULL. */
NS_CHECK_RESULT ns_err_t ns_sha256_init(ns_sha256_t *s);

/* Hash data[0 .. len-1] (read only; may be NULL only when len == 0) into *s. */
NS_CHECK_RESULT ns_err_t ns_sha256_update(ns_sha256_t *s, const uint8_t *data, size_t len);

/* Finish: write the 32-byte digest to out (caller-owned, 32 bytes). *s is spent. */
NS_CHECK_RESULT ns_err_t ns_sha256_final(ns_sha256_t *s, uint8_t *out);

/* One-shot SHA-256 of data[0 .. len-1] into out[0 .. 31]. */
NS_CHECK_RESULT ns_err_t ns_sha256(const uint8_t *data, size_t len, uint8_t *out);

/*
 * HMAC-SHA-256 of msg[0 .. msg_len-1] under key[0 .. key_len-1] (a key longer than 64 bytes
 * is hashed first, as RFC 2104 says) into out[0 .. 31]. All buffers caller-owned.
 */
NS_CHECK_RESULT ns_err_t ns_hmac_sha256(const uint8_t *key, size_t key_len, const uint8_t *msg,
                                        size_t msg_len, uint8_t *out);

#endif /* NS_SHA256_H */
