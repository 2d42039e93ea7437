/*
 * PDE packing: one frame per tick under a byte budget. Every refresh_every_ticks-th tick a
 * rotating refresh record (full state of the next non-bottom block), then the dirty blocks
 * oldest first, each as the smaller of RLE over its changed cells and the full block.
 * docs/design-brief.md "PDE" is the exact algorithm.
 */
#ifndef NS_PDE_H
#define NS_PDE_H

#include "ns_codec.h"
#include "ns_map.h"

/* The refresh pointer: the block key (tile_id * 4 + quadrant) refreshed last, -1 for none. */
typedef struct {
    int32_t refresh_after;
} ns_pde_t;

/* Reset the refresh pointer (the first refresh sends the first non-bottom block).
 * NS_ERR_ARG for NULL. */
NS_CHECK_RESULT ns_err_t ns_pde_init(ns_pde_t *pde);

/*
 * Build this tick's frame into out[0 .. cap-1] (caller-owned) with header *hdr
 * (record_count ignored), at most budget_bytes long: refresh record when
 * tick_index % refresh_every_ticks == 0, then dirty blocks. Packed blocks, the refreshed one
 * included, get their change masks cleared. *len receives the frame length.
 * NS_ERR_SHORT if cap < budget_bytes; NS_ERR_ARG for NULL, refresh_every_ticks == 0 or a
 * budget outside [budget_min_bytes, max_frame_bytes].
 */
NS_CHECK_RESULT ns_err_t ns_pde_pack(ns_map_t *map, ns_pde_t *pde, const ns_header_t *hdr,
                            uint32_t tick_index, uint32_t refresh_every_ticks,
                            size_t budget_bytes, uint8_t *out, size_t cap, size_t *len);

#endif /* NS_PDE_H */
