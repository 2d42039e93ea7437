/*
 * The mappers: ATOP raycast (free carving with thin-obstacle protection, +2/+1 endpoint
 * diffusion, adaptive refinement) and the plain Bresenham baseline. Integer only.
 * docs/design-brief.md "ATOP raycast" is the exact algorithm.
 */
#ifndef NS_ATOP_H
#define NS_ATOP_H

#include "ns_common.h"
#include "ns_map.h"

/* One range beam in FINE cell units (1 cm at 2 cm cells); hit = 0 for a max-range beam. */
typedef struct {
    int32_t x0;
    int32_t y0;
    int32_t x1;
    int32_t y1;
    uint8_t hit;
} ns_beam_t;

typedef enum { NS_MAPPER_ATOP = 0, NS_MAPPER_BRESENHAM = 1 } ns_mapper_kind_t;

/* Beam coordinates beyond this many fine cells from the origin are rejected (NS_ERR_ARG):
 * it bounds the work of one beam, not the map. */
#define NS_BEAM_COORD_LIMIT (1L << 20)

/* The mapper's local state (not part of the lattice): refinement persistence per tile and
 * the tiles touched in the current tick. Caller-owned; the node embeds one. */
typedef struct {
    uint8_t persist[NS_CFG_MAX_TILES];
    uint8_t touched[(NS_CFG_MAX_TILES + 7) / 8];
    /* min(edge(t), refine_edge_cells) as last counted; valid while the map's edge_stale bit of t is clear (a bottom
     * tile has 0 edge cells, so the zeroed state is valid). */
    uint8_t edge[NS_CFG_MAX_TILES];
} ns_mapper_t;

/* Reset *st. NS_ERR_ARG for NULL. */
NS_CHECK_RESULT ns_err_t ns_mapper_init(ns_mapper_t *st);

/*
 * Apply beams[0 .. n_beams-1] (read only, in order) to *map, then, for ATOP, run the
 * refinement trigger over the tiles touched. Change masks record map->now_tick.
 * NS_ERR_ARG for NULL (beams may be NULL when n_beams == 0), an unknown kind, or a
 * coordinate beyond +-NS_BEAM_COORD_LIMIT (checked for all beams before any is applied).
 */
NS_CHECK_RESULT ns_err_t ns_mapper_tick(ns_map_t *map, ns_mapper_t *st, ns_mapper_kind_t kind,
                               const ns_beam_t *beams, size_t n_beams);

#endif /* NS_ATOP_H */
