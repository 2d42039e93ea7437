/*
 * The frontier planner's interface to the controller (ns_tfc.c <-> ns_tfc_plan.c); not part
 * of the public API. The names that cross the two units carry the ns_ prefix (the Xtensa size
 * check counts any other undefined symbol as a C library dependency); the step tables and
 * get2 are static in each unit that includes this header (8 bytes, and get2 inlines).
 */
#ifndef NS_TFC_PLAN_H
#define NS_TFC_PLAN_H

#include "ns_tfc.h"

/* Steps in Python's neighbour order E, N, W, S (+y is "north": rows grow with y). */
static const int8_t k_dx[4] = {1, 0, -1, 0};
static const int8_t k_dy[4] = {0, 1, 0, -1};

static inline unsigned get2(const uint8_t *bits, uint32_t i)
{
    return (bits[i >> 2] >> ((i & 3u) * 2u)) & 3u;
}

typedef struct {
    uint32_t w;
    uint32_t h;
    uint64_t inv_w; /* floor(2^42 / w) + 1: c / w = (c * inv_w) >> 42 for c * w < 2^42 */
} ns_tfc_geom_t;

/* Tfc.masks()'s frontier: free with an unknown 4-neighbour inside the w x h map. */
int ns_tfc_is_frontier(const ns_map_t *m, uint32_t w, uint32_t h, uint32_t x, uint32_t y);

/* The map's geometry in *g, or NS_ERR_ARG when the search scratch cannot hold a search on
 * this map (ns_tfc.h: min(bfs_max_cells, cells) + 4 above NS_CFG_TFC_QUEUE_CELLS). */
ns_err_t ns_tfc_geom(const ns_tfc_t *tfc, const ns_map_t *m, ns_tfc_geom_t *g);

/* Tfc.plan from coarse cell (sx, sy) on a map whose geometry ns_tfc_geom accepted: counts a
 * search, keeps the path to the nearest frontier (or none), may set done. */
void ns_tfc_search(ns_tfc_t *tfc, const ns_map_t *m, const ns_tfc_geom_t *g, int64_t sx,
                   int64_t sy);

/* Bytes of the planner's static search scratch. */
size_t ns_tfc_search_scratch_bytes(void);

#endif /* NS_TFC_PLAN_H */
