#include "ns_test_util.h"

uint32_t nst_rand(uint32_t *state)
{
    *state = *state * 1664525u + 1013904223u;
    return *state >> 8;
}

void nst_beams(uint32_t *state, ns_beam_t *beams, size_t n, int32_t w_fine, int32_t h_fine)
{
    size_t i;
    for (i = 0; i < n; i++) {
        int32_t x0 = (int32_t)(nst_rand(state) % (uint32_t)(w_fine + 8)) - 4;
        int32_t y0 = (int32_t)(nst_rand(state) % (uint32_t)(h_fine + 8)) - 4;
        beams[i].x0 = x0;
        beams[i].y0 = y0;
        beams[i].x1 = x0 + (int32_t)(nst_rand(state) % 61u) - 30;
        beams[i].y1 = y0 + (int32_t)(nst_rand(state) % 61u) - 30;
        beams[i].hit = (uint8_t)(nst_rand(state) % 5u != 0u);
    }
}

int nst_same_state(const ns_node_t *a, const ns_node_t *b)
{
    uint32_t t;
    if (a->map.n_tiles != b->map.n_tiles) {
        return 0;
    }
    for (t = 0; t < a->map.n_tiles; t++) {
        uint8_t ra, sa, rb, sb;
        uint8_t ca[256], cb[256];
        if (ns_map_tile_state(&a->map, t, &ra, &sa) != NS_OK ||
            ns_map_tile_state(&b->map, t, &rb, &sb) != NS_OK || ra != rb || sa != sb) {
            return 0;
        }
        if (sa) {
            if (ns_map_fine_cells(&a->map, t, ca) != NS_OK ||
                ns_map_fine_cells(&b->map, t, cb) != NS_OK || memcmp(ca, cb, 256) != 0) {
                return 0;
            }
        } else if (ns_map_coarse_view(&a->map, t, ca) != NS_OK ||
                   ns_map_coarse_view(&b->map, t, cb) != NS_OK || memcmp(ca, cb, 64) != 0) {
            return 0;
        }
    }
    return 1;
}

/* p, a pointer into arena `from`, moved to the same offset in arena `to`. */
static void *rebase(const void *p, const uint64_t *from, uint64_t *to)
{
    return (uint8_t *)to + ((const uint8_t *)p - (const uint8_t *)from);
}

/* Point *dst's per-tile arrays at the same offsets of arena `to` as *src's are in its own. */
static void point_into(ns_node_t *dst, const ns_node_t *src, uint64_t *to)
{
    const uint64_t *from = src->map.arena;
    dst->map.arena = to;
    dst->map.tile_slot = (uint8_t *)rebase(src->map.tile_slot, from, to);
    dst->map.refined = (uint8_t *)rebase(src->map.refined, from, to);
    dst->map.nonbottom = (uint8_t *)rebase(src->map.nonbottom, from, to);
    dst->map.edge_stale = (uint8_t *)rebase(src->map.edge_stale, from, to);
    dst->map.dirty = (uint8_t *)rebase(src->map.dirty, from, to);
    dst->map.coarse = (uint8_t(*)[NS_TILE_CELLS])rebase(src->map.coarse, from, to);
    dst->map.csum = (uint16_t *)rebase(src->map.csum, from, to);
    dst->map.mask_coarse = (uint64_t *)rebase(src->map.mask_coarse, from, to);
    dst->map.since_coarse = (uint32_t *)rebase(src->map.since_coarse, from, to);
    dst->mapper.persist = (uint8_t *)rebase(src->mapper.persist, from, to);
    dst->mapper.touched = (uint8_t *)rebase(src->mapper.touched, from, to);
    dst->mapper.edge = (uint8_t *)rebase(src->mapper.edge, from, to);
}

void nst_copy_node(ns_node_t *dst, uint64_t *dst_arena, const ns_node_t *src)
{
    memcpy(dst, src, sizeof *dst);
    memcpy(dst_arena, src->map.arena, ns_node_arena_bytes(src->cfg.tiles_x, src->cfg.tiles_y));
    point_into(dst, src, dst_arena);
}

int nst_same_bytes(const ns_node_t *a, const ns_node_t *b)
{
    static ns_node_t b_at_a; /* b's struct with a's pointers: the rest compares byte for byte */
    size_t bytes = ns_node_arena_bytes(a->cfg.tiles_x, a->cfg.tiles_y);
    if (bytes != ns_node_arena_bytes(b->cfg.tiles_x, b->cfg.tiles_y)) {
        return 0;
    }
    memcpy(&b_at_a, b, sizeof b_at_a);
    point_into(&b_at_a, b, a->map.arena);
    return memcmp(a, &b_at_a, sizeof b_at_a) == 0 && memcmp(a->map.arena, b->map.arena, bytes) == 0;
}
