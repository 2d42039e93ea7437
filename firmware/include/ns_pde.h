/*
 * PDE packing: one frame per tick under a byte budget. Every refresh_every_ticks-th tick a
 * rotating refresh record (full state of the next non-bottom block), then the dirty blocks
 * oldest first, each as the smaller of RLE over its changed cells and the full block.
 * docs/design-brief.md "PDE" is the exact algorithm.
 */
#ifndef NS_PDE_H
#define NS_PDE_H

#include "ns_codec.h"
#include "ns_digest.h"
#include "ns_map.h"

/* Dissemination policies (NodeConfig.dissemination): what goes into a tick's frame besides
 * the pose beacon. The ids are the spec's ([dissemination] policies, in its order), so a
 * caller filling ns_node_config_t field by field must set this one (0 is paper, not refresh;
 * ns_node_config_default gives refresh, NodeConfig's default). */
#define NS_DISSEM_PAPER ((unsigned)NS_DISSEMINATION_POLICIES_PAPER)     /* deltas only */
#define NS_DISSEM_REFRESH ((unsigned)NS_DISSEMINATION_POLICIES_REFRESH) /* v1's refresh */
#define NS_DISSEM_DIGEST ((unsigned)NS_DISSEMINATION_POLICIES_DIGEST)   /* 0810 */
#define NS_DISSEM_COUNT ((unsigned)NS_DISSEMINATION_POLICIES_COUNT)

/* What one tick's frame is built from. */
typedef struct {
    uint8_t policy;                 /* NS_DISSEM_* */
    uint32_t refresh_every_ticks;   /* refresh: >= 1 */
    size_t budget_bytes;            /* budget_min_bytes .. max_frame_bytes */
    uint8_t answer_blocks_per_tick; /* digest: 1..255 */
    uint8_t entries_per_tick;       /* digest: 1..255 */
} ns_pde_policy_t;

/* What the frame carried, for the node's counters. */
typedef struct {
    uint32_t entries; /* digest entries */
    uint32_t answers; /* answer records */
} ns_pde_sent_t;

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

/*
 * Build this tick's frame under policy *pol (0810 "Packing one tick's frame"): paper packs the
 * deltas; refresh is ns_pde_pack; digest runs the Trickle step of tick tick_index (the root
 * entry joins the pending entries when it fires), then packs up to answer_blocks_per_tick
 * pending answers as full-state records (dropping keys no longer valid or of bottom tiles;
 * stopping at the first that does not fit), then reserves min(pending entries,
 * entries_per_tick, (left - 1) / 7) entries, then the deltas, and writes the entries (their
 * hashes now) as the digest section with the DIGEST flag. digest is used (and may be NULL)
 * only under NS_DISSEM_DIGEST. *sent receives what was packed.
 * NS_ERR_SHORT if cap < budget_bytes; NS_ERR_ARG for NULL or a bad policy.
 */
NS_CHECK_RESULT ns_err_t ns_pde_pack_tick(ns_map_t *map, ns_pde_t *pde, ns_digest_t *digest,
                                          const ns_pde_policy_t *pol, const ns_header_t *hdr,
                                          uint32_t tick_index, uint8_t *out, size_t cap,
                                          size_t *len, ns_pde_sent_t *sent);

#endif /* NS_PDE_H */
