/* CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no xorout; check 0x29B1). */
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

#endif /* NS_CRC_H */
