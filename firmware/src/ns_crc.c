#include "ns_crc.h"

/* Bitwise rather than a 512-byte table: flash is scarcer than the ~1 us a frame costs. */
static uint16_t crc_step(uint16_t crc, uint8_t byte)
{
    unsigned bit;
    crc = (uint16_t)(crc ^ (uint16_t)((unsigned)byte << 8));
    for (bit = 0; bit < 8u; bit++) {
        if ((crc & 0x8000u) != 0u) {
            crc = (uint16_t)((unsigned)(crc << 1) ^ (unsigned)NS_CRC_POLY);
        } else {
            crc = (uint16_t)(crc << 1);
        }
    }
    return crc;
}

ns_err_t ns_crc16_update(uint16_t *crc, const uint8_t *buf, size_t len)
{
    size_t i;
    uint16_t c;
    if (crc == NULL || (buf == NULL && len > 0u)) {
        return NS_ERR_RANGE;
    }
    c = *crc;
    for (i = 0; i < len; i++) {
        c = crc_step(c, buf[i]);
    }
    *crc = c;
    return NS_OK;
}

ns_err_t ns_crc16(const uint8_t *buf, size_t len, uint16_t *out)
{
    if (out == NULL) {
        return NS_ERR_RANGE;
    }
    *out = (uint16_t)NS_CRC_INIT;
    return ns_crc16_update(out, buf, len);
}
