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

/* Bytes of the mapper's per-tile arena for n tiles (a constant expression);
 * ns_mapper_arena_bytes(n) returns the same for 1 <= n <= NS_CFG_MAX_TILES. */
#define NS_MAPPER_ARENA_BYTES(n)                                                             \
    (2u * NS_ARENA_ALIGN8((size_t)(n)) + NS_ARENA_ALIGN8(((size_t)(n) + 7u) / 8u))

/* The mapper's local state (not part of the lattice): refinement persistence per tile and
 * the tiles touched in the current tick. Caller-owned (the node embeds one); the per-tile
 * arrays point into a caller arena (ns_mapper_init). */
typedef struct {
    uint32_t n_tiles;
    uint8_t *persist;
    uint8_t *touched; /* a bitset */
    /* min(edge(t), refine_edge_cells) as last counted; valid while the map's edge_stale bit of t is clear (a bottom
     * tile has 0 edge cells, so the zeroed state is valid). */
    uint8_t *edge;
} ns_mapper_t;

/* Bytes of arena a mapper over n_tiles tiles needs; 0 for n_tiles outside 1..NS_CFG_MAX_TILES. */
size_t ns_mapper_arena_bytes(uint32_t n_tiles);

/* Reset *st for a map of n_tiles tiles, its arrays in arena[0 .. arena_bytes-1] (caller-owned,
 * at least ns_mapper_arena_bytes(n_tiles) bytes). NS_ERR_ARG for NULL, a bad tile count or a
 * short arena. */
NS_CHECK_RESULT ns_err_t ns_mapper_init(ns_mapper_t *st, uint32_t n_tiles, uint64_t *arena,
                                        size_t arena_bytes);

/*
 * Apply beams[0 .. n_beams-1] (read only, in order) to *map, then, for ATOP, run the
 * refinement trigger over the tiles touched. Change masks record map->now_tick.
 * NS_ERR_ARG for NULL (beams may be NULL when n_beams == 0), an unknown kind, a mapper
 * initialised for another tile count than the map's, or a coordinate beyond +-NS_BEAM_COORD_LIMIT (checked for all beams before any is applied).
 */
NS_CHECK_RESULT ns_err_t ns_mapper_tick(ns_map_t *map, ns_mapper_t *st, ns_mapper_kind_t kind,
                               const ns_beam_t *beams, size_t n_beams);

#endif /* NS_ATOP_H */
