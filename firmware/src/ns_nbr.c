/* The neighbour table: NeighbourTable of protocol/tfc.py in C (see ns_nbr.h). */
#include "ns_nbr.h"

#include "ns_crc.h"
#include "ns_internal.h"
#include "ns_map_internal.h"

ns_err_t ns_nbr_init(ns_nbr_table_t *table, uint16_t own_id, uint32_t max_age_ms)
{
    if (table == NULL || max_age_ms < 1u || max_age_ms > 1000000000u) {
        return NS_ERR_ARG;
    }
    ns_mem_zero(table, sizeof *table);
    table->own_id = own_id;
    table->max_age_ms = max_age_ms;
    return NS_OK;
}

/* The first index whose id is >= id (binary search over entry[0 .. n-1]). */
static uint32_t lower_bound(const ns_nbr_table_t *table, uint16_t id)
{
    uint32_t lo = 0, hi = table->n;
    while (lo < hi) {
        uint32_t mid = lo + (hi - lo) / 2u;
        if (table->entry[mid].id < id) {
            lo = mid + 1u;
        } else {
            hi = mid;
        }
    }
    return lo;
}

ns_err_t ns_nbr_note(ns_nbr_table_t *table, uint16_t sender_id, int32_t x_cm, int32_t y_cm,
                     int32_t heading, uint32_t now_ms)
{
    ns_nbr_entry_t *e;
    uint32_t at;
    if (table == NULL || table->n > NS_CFG_TFC_MAX_NEIGHBOURS) {
        return NS_ERR_ARG;
    }
    if (sender_id == table->own_id) {
        return NS_OK;
    }
    at = lower_bound(table, sender_id);
    if (at == table->n || table->entry[at].id != sender_id) {
        uint32_t k;
        if (table->n == NS_CFG_TFC_MAX_NEIGHBOURS) {
            /* Full: drop the entry heard longest ago (ties: the largest id, i.e. the last of
             * them in id order), as NeighbourTable.note does. */
            uint32_t victim = 0;
            int64_t worst = (int64_t)now_ms - (int64_t)table->entry[0].heard_ms;
            for (k = 1; k < table->n; k++) {
                int64_t age = (int64_t)now_ms - (int64_t)table->entry[k].heard_ms;
                if (age >= worst) {
                    worst = age;
                    victim = k;
                }
            }
            /* ns_mem_copy, not struct assignment: that can become a memcpy call. */
            for (k = victim; k + 1u < table->n; k++) {
                ns_mem_copy(&table->entry[k], &table->entry[k + 1u], sizeof table->entry[k]);
            }
            table->n--;
            at = lower_bound(table, sender_id);
        }
        for (k = table->n; k > at; k--) {
            ns_mem_copy(&table->entry[k], &table->entry[k - 1u], sizeof table->entry[k]);
        }
        table->n++;
        table->entry[at].id = sender_id;
    }
    e = &table->entry[at];
    e->x_cm = x_cm;
    e->y_cm = y_cm;
    e->heading = heading;
    e->heard_ms = now_ms;
    return NS_OK;
}

ns_err_t ns_nbr_note_frame(ns_nbr_table_t *table, const uint8_t *buf, size_t len,
                           uint32_t now_ms)
{
    uint16_t crc;
    uint16_t sender;
    ns_err_t err;
    if (table == NULL || (buf == NULL && len > 0u)) {
        return NS_ERR_ARG;
    }
    if (len < NS_HEADER_BYTES + NS_CRC_BYTES) {
        return NS_ERR_SHORT;
    }
    err = ns_crc16(buf, len - NS_CRC_BYTES, &crc);
    if (err != NS_OK) {
        return err;
    }
    if (crc != ns_get_u16(buf + len - NS_CRC_BYTES)) {
        return NS_ERR_CRC;
    }
    sender = ns_get_u16(buf + NS_HEADER_SENDER_ID_OFFSET);
    if (sender == NS_SENDER_ID_RESERVED) {
        return NS_ERR_RANGE; /* the frame's sender field: the wire's range, not the caller's */
    }
    return ns_nbr_note(table, sender, (int16_t)ns_get_u16(buf + NS_HEADER_POSE_X_CM_OFFSET),
                       (int16_t)ns_get_u16(buf + NS_HEADER_POSE_Y_CM_OFFSET),
                       buf[NS_HEADER_POSE_HEADING_OFFSET], now_ms);
}

ns_err_t ns_nbr_positions(const ns_nbr_table_t *table, uint32_t now_ms, ns_nbr_pos_t *out,
                          size_t cap, size_t *n)
{
    uint32_t s;
    size_t k = 0;
    ns_err_t err = NS_OK;
    if (table == NULL || n == NULL || (out == NULL && cap > 0u) ||
        table->n > NS_CFG_TFC_MAX_NEIGHBOURS) {
        return NS_ERR_ARG;
    }
    for (s = 0; s < table->n; s++) {
        const ns_nbr_entry_t *e = &table->entry[s];
        if ((int64_t)now_ms - (int64_t)e->heard_ms > (int64_t)table->max_age_ms) {
            continue;
        }
        if (k < cap) {
            out[k].id = e->id;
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
