/* CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no xorout; check 0x29B1): the
 * frame trailer. CRC-32/ISO-HDLC (zlib.crc32: reflected poly 0x04C11DB7, init and xorout
 * 0xFFFFFFFF; check 0xCBF43926): the digest tree's hashes and the Trickle jitter (0810). */
#ifndef NS_CRC_H
#define NS_CRC_H

#include "ns_common.h"

/*
 * Compute the CRC over buf[0 .. len-1] into *out.
 * buf: read-only, owned by the caller, may be NULL only when len == 0. out: written.
 * Returns NS_ERR_ARG when out is NULL or buf is NULL with len > 0.
 */
NS_CHECK_RESULT ns_err_t ns_crc16(const uint8_t *buf, size_t len, uint16_t *out);

/* Continue a CRC: *crc holds the running value (start with NS_CRC_INIT). Same bounds. */
NS_CHECK_RESULT ns_err_t ns_crc16_update(uint16_t *crc, const uint8_t *buf, size_t len);

/* CRC-32/ISO-HDLC of the check string "123456789". */
#define NS_CRC32_CHECK 0xCBF43926u
/* The running value a CRC-32 starts from (the register before any byte; not yet xored out). */
#define NS_CRC32_START 0xFFFFFFFFu

/*
 * CRC-32/ISO-HDLC over buf[0 .. len-1] into *out (equal to Python's zlib.crc32(buf)).
 * NS_ERR_ARG when out is NULL or buf is NULL with len > 0.
 */
NS_CHECK_RESULT ns_err_t ns_crc32(const uint8_t *buf, size_t len, uint32_t *out);

/*
 * Continue a CRC-32 in its register form: start *reg at NS_CRC32_START, feed the bytes in as
 * many calls as wanted, and the CRC is *reg ^ 0xFFFFFFFF. Same bounds as ns_crc32.
 */
NS_CHECK_RESULT ns_err_t ns_crc32_update(uint32_t *reg, const uint8_t *buf, size_t len);

#if NS_CFG_CRC32_SLICE8
/* Fill the slicing-by-8 tables (7 KiB of static RAM) so that CRC-32s from then on run eight
 * bytes per step (decision 1010; the binding calls it once at import). Before it, and in a
 * build without NS_CFG_CRC32_SLICE8, a byte per step: the same CRC either way. Idempotent;
 * call it before any thread uses the CRC. */
void ns_crc32_tables_init(void);
#endif

#endif /* NS_CRC_H */
