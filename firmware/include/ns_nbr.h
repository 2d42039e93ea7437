/*
 * The neighbour table: the latest header pose heard from each sender, the C twin of
 * protocol/tfc.py's `NeighbourTable` (ns_nbr.c). The fused robot tick (ns_robot.h) owns one
 * and hands its fresh positions to the controller (ns_tfc.h). Nothing is allocated.
 *
 * It holds NS_CFG_TFC_MAX_NEIGHBOURS senders, kept sorted by id (sender ids are u16 in wire
 * v2, so a table indexed by id would be 65535 entries). A new sender in a full table replaces
 * the entry heard longest ago (largest now_ms - heard_ms, signed 64-bit; ties: the largest
 * id), exactly as NeighbourTable does (decision 0812).
 */
#ifndef NS_NBR_H
#define NS_NBR_H

#include "ns_common.h"
#include "ns_config.h"

/* One sender's latest header pose. */
typedef struct {
    uint16_t id;
    int32_t x_cm;
    int32_t y_cm;
    int32_t heading;
    uint32_t heard_ms;
} ns_nbr_entry_t;

/* The latest pose heard from each sender (netsim_protocol.tfc.NeighbourTable); caller-owned. */
typedef struct {
    uint16_t own_id;
    uint32_t max_age_ms;
    uint32_t n; /* entries in use, entry[0 .. n-1] ascending by id */
    ns_nbr_entry_t entry[NS_CFG_TFC_MAX_NEIGHBOURS];
} ns_nbr_table_t;

/* One reported neighbour: sender id and header position. */
typedef struct {
    uint16_t id;
    int32_t x_cm;
    int32_t y_cm;
} ns_nbr_pos_t;

/* Reset *table for robot own_id; entries older than max_age_ms (1..10^9) are not reported.
 * NS_ERR_ARG for NULL or max_age_ms out of range. */
NS_CHECK_RESULT ns_err_t ns_nbr_init(ns_nbr_table_t *table, uint16_t own_id, uint32_t max_age_ms);

/* Record a pose heard from sender_id at now_ms (ignored, NS_OK, when sender_id is own_id),
 * replacing as the file comment says when the table is full. NS_ERR_ARG for NULL. */
NS_CHECK_RESULT ns_err_t ns_nbr_note(ns_nbr_table_t *table, uint16_t sender_id, int32_t x_cm,
                                     int32_t y_cm, int32_t heading, uint32_t now_ms);

/*
 * Record the sender's pose from a raw frame's header (buf[0 .. len-1], read only, any bytes):
 * only the length and the CRC trailer are checked, as NeighbourTable.note_frame does.
 * NS_OK when noted (or ignored as our own); NS_ERR_SHORT for fewer than header + CRC bytes,
 * NS_ERR_CRC for a bad trailer, NS_ERR_RANGE for sender 65535, NS_ERR_ARG for NULL (nothing
 * changes).
 */
NS_CHECK_RESULT ns_err_t ns_nbr_note_frame(ns_nbr_table_t *table, const uint8_t *buf, size_t len,
                                           uint32_t now_ms);

/*
 * The fresh entries (now_ms - heard_ms <= max_age_ms, in signed 64-bit arithmetic) in id
 * order into out[0 .. cap-1] (caller-owned); *n their count. NS_ERR_ARG for NULL (out may
 * be NULL when cap == 0), NS_ERR_SHORT when more than cap are fresh (the first cap written).
 */
NS_CHECK_RESULT ns_err_t ns_nbr_positions(const ns_nbr_table_t *table, uint32_t now_ms,
                                          ns_nbr_pos_t *out, size_t cap, size_t *n);

#endif /* NS_NBR_H */
