/* The neighbour table: NeighbourTable of protocol/tfc.py in C (see ns_nbr.h). */
#include "ns_nbr.h"

#include "ns_crc.h"
#include "ns_internal.h"
#include "ns_map_internal.h"

ns_err_t ns_nbr_init(ns_nbr_table_t *table, uint8_t own_id, uint32_t max_age_ms)
{
    if (table == NULL || max_age_ms < 1u || max_age_ms > 1000000000u) {
        return NS_ERR_ARG;
    }
    ns_mem_zero(table, sizeof *table);
    table->own_id = own_id;
    table->max_age_ms = max_age_ms;
    return NS_OK;
}

ns_err_t ns_nbr_note(ns_nbr_table_t *table, uint8_t sender_id, int32_t x_cm, int32_t y_cm,
                     int32_t heading, uint32_t now_ms)
{
    ns_nbr_entry_t *e;
    if (table == NULL) {
        return NS_ERR_ARG;
    }
    if (sender_id == table->own_id) {
        return NS_OK;
    }
    e = &table->entry[sender_id];
    e->x_cm = x_cm;
    e->y_cm = y_cm;
    e->heading = heading;
    e->heard_ms = now_ms;
    nsi_bit_set(table->present, sender_id);
    return NS_OK;
}

/* The header as NeighbourTable's struct "<BBHhhBB" reads it, then the 2-byte CRC. */
#define NBR_HEADER_BYTES 10u

ns_err_t ns_nbr_note_frame(ns_nbr_table_t *table, const uint8_t *buf, size_t len,
                           uint32_t now_ms)
{
    uint16_t crc;
    ns_err_t err;
    if (table == NULL || (buf == NULL && len > 0u)) {
        return NS_ERR_ARG;
    }
    if (len < NBR_HEADER_BYTES + 2u) {
        return NS_ERR_SHORT;
    }
    err = ns_crc16(buf, len - 2u, &crc);
    if (err != NS_OK) {
        return err;
    }
    if (crc != ns_get_u16(buf + len - 2u)) {
        return NS_ERR_CRC;
    }
    if (buf[1] == 255u) {
        return NS_ERR_RANGE; /* the frame's sender field: the wire's range, not the caller's */
    }
    return ns_nbr_note(table, buf[1], (int16_t)ns_get_u16(buf + 4), (int16_t)ns_get_u16(buf + 6),
                       buf[8], now_ms);
}

ns_err_t ns_nbr_positions(const ns_nbr_table_t *table, uint32_t now_ms, ns_nbr_pos_t *out,
                          size_t cap, size_t *n)
{
    unsigned s;
    size_t k = 0;
    ns_err_t err = NS_OK;
    if (table == NULL || n == NULL || (out == NULL && cap > 0u)) {
        return NS_ERR_ARG;
    }
    for (s = 0; s < 256u; s++) {
        const ns_nbr_entry_t *e = &table->entry[s];
        if (!((table->present[s >> 3] >> (s & 7u)) & 1u) ||
            (int64_t)now_ms - (int64_t)e->heard_ms > (int64_t)table->max_age_ms) {
            continue;
        }
        if (k < cap) {
            out[k].id = (uint8_t)s;
            out[k].x_cm = e->x_cm;
            out[k].y_cm = e->y_cm;
        } else {
            err = NS_ERR_SHORT;
        }
        k++;
    }
    *n = k;
    return err;
}
