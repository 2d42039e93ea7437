#include "ns_map.h"

#include "ns_map_internal.h"

size_t ns_map_arena_bytes(uint32_t n_tiles)
{
    if (n_tiles == 0u || n_tiles > NS_CFG_MAX_TILES) {
        return 0;
    }
    return NS_MAP_ARENA_BYTES(n_tiles);
}

/* The next array of `bytes` bytes in the arena, from byte *pos (kept a multiple of 8). */
static void *arena_take(uint64_t *arena, size_t *pos, size_t bytes)
{
    void *p = (uint8_t *)arena + *pos;
    *pos += NS_ARENA_ALIGN8(bytes);
    return p;
}

ns_err_t ns_map_init(ns_map_t *map, uint16_t tiles_x, uint16_t tiles_y, uint64_t *arena,
                     size_t arena_bytes)
{
    uint32_t n;
    uint32_t t;
    size_t need;
    size_t pos = 0;
    if (map == NULL || arena == NULL || tiles_x == 0u || tiles_y == 0u) {
        return NS_ERR_ARG;
    }
    n = (uint32_t)tiles_x * (uint32_t)tiles_y;
    need = ns_map_arena_bytes(n);
    if (need == 0u || arena_bytes < need) {
        return NS_ERR_ARG;
    }
    ns_mem_zero(map, sizeof *map);
    ns_mem_zero(arena, need);
    map->tiles_x = tiles_x;
    map->tiles_y = tiles_y;
    map->n_tiles = n;
    map->arena = arena;
    map->arena_bytes = need;
    /* Widest elements first; every array starts 8-byte aligned (arena_take rounds up). */
    map->mask_coarse = (uint64_t *)arena_take(arena, &pos, (size_t)n * 8u);
    map->since_coarse = (uint32_t *)arena_take(arena, &pos, (size_t)n * 4u);
    map->csum = (uint16_t *)arena_take(arena, &pos, (size_t)n * 2u);
    map->coarse = (uint8_t(*)[NS_TILE_CELLS])arena_take(arena, &pos, (size_t)n * NS_TILE_CELLS);
    map->tile_slot = (uint8_t *)arena_take(arena, &pos, n);
    map->refined = (uint8_t *)arena_take(arena, &pos, (n + 7u) / 8u);
    map->nonbottom = (uint8_t *)arena_take(arena, &pos, (n + 7u) / 8u);
    map->edge_stale = (uint8_t *)arena_take(arena, &pos, (n + 7u) / 8u);
    map->dirty = (uint8_t *)arena_take(arena, &pos, (n + 7u) / 8u);
#if NS_CFG_CHANGED_SET
    map->changed_list = (uint16_t *)arena_take(arena, &pos, (size_t)n * 2u);
    map->changed = (uint8_t *)arena_take(arena, &pos, (n + 7u) / 8u);
#endif
#if NS_CFG_TILE_HASH_CACHE
    map->hash_key = (uint32_t *)arena_take(arena, &pos, (size_t)n * 4u);
    map->hash_val = (uint32_t *)arena_take(arena, &pos, (size_t)n * 4u);
    map->hash_stale = (uint8_t *)arena_take(arena, &pos, (n + 127u) / 128u);
    map->hash_reader = (const void **)arena_take(arena, &pos, 8u);
#endif
    for (t = 0; t < n; t++) {
        map->tile_slot[t] = NS_NO_SLOT;
    }
    return NS_OK;
}

ns_err_t ns_map_rank(const ns_map_t *map, uint32_t tile, uint16_t *rank)
{
    if (map == NULL || rank == NULL || tile >= map->n_tiles) {
        return NS_ERR_ARG;
    }
    *rank = nsi_rank(map, tile);
    return NS_OK;
}

ns_err_t ns_map_tile_state(const ns_map_t *map, uint32_t tile, uint8_t *refined, uint8_t *stored)
{
    if (map == NULL || tile >= map->n_tiles) {
        return NS_ERR_ARG;
    }
    if (refined != NULL) {
        *refined = (uint8_t)nsi_in_r(map, tile);
    }
    if (stored != NULL) {
        *stored = (uint8_t)(map->tile_slot[tile] != NS_NO_SLOT);
    }
    return NS_OK;
}

ns_err_t ns_map_coarse_view(const ns_map_t *map, uint32_t tile, uint8_t *out)
{
    if (map == NULL || out == NULL || tile >= map->n_tiles) {
        return NS_ERR_ARG;
    }
    ns_mem_copy(out, map->coarse[tile], NS_TILE_CELLS); /* down(fine) when stored */
    return NS_OK;
}

ns_err_t ns_map_fine_cells(const ns_map_t *map, uint32_t tile, uint8_t *out)
{
    if (map == NULL || out == NULL || tile >= map->n_tiles ||
        map->tile_slot[tile] == NS_NO_SLOT) {
        return NS_ERR_ARG;
    }
    ns_mem_copy(out, map->fine[map->tile_slot[tile]], NS_FINE_CELLS);
    return NS_OK;
}

ns_err_t ns_map_block(const ns_map_t *map, uint32_t tile, uint8_t quadrant, uint8_t *cells,
                      uint64_t *mask, uint32_t *since)
{
    unsigned slot;
    unsigned i;
    if (map == NULL || cells == NULL || mask == NULL || since == NULL || tile >= map->n_tiles ||
        quadrant > 3u) {
        return NS_ERR_ARG;
    }
    slot = map->tile_slot[tile];
    if (slot == NS_NO_SLOT) {
        if (quadrant != 0u) {
            return NS_ERR_ARG;
        }
        ns_mem_copy(cells, map->coarse[tile], NS_TILE_CELLS);
        *mask = map->mask_coarse[tile];
        *since = map->since_coarse[tile];
        return NS_OK;
    }
    for (i = 0; i < NS_BLOCK_CELLS; i++) {
        cells[i] = map->fine[slot][nsi_fine_index(quadrant, i)];
    }
    *mask = map->mask_fine[slot][quadrant];
    *since = map->since_fine[slot][quadrant];
    return NS_OK;
}

#if NS_CFG_CHANGED_SET
/* Up to this many tiles the changed list is sorted in place; above it the bitset is walked
 * (n_tiles / 8 bytes), so a take never costs more than the larger of the two. */
#define CHANGED_SORT_MAX 32u

ns_err_t ns_map_take_changed(ns_map_t *map, uint16_t *out, size_t cap, size_t *n)
{
    uint32_t k = 0;
    uint32_t i;
    uint32_t take;
    if (map == NULL || n == NULL || (out == NULL && cap > 0u)) {
        return NS_ERR_ARG;
    }
    /* First make the list ascending. */
    if (map->n_changed <= CHANGED_SORT_MAX) {
        for (i = 1; i < map->n_changed; i++) {
            uint16_t v = map->changed_list[i];
            uint32_t j = i;
            while (j > 0u && map->changed_list[j - 1u] > v) {
                map->changed_list[j] = map->changed_list[j - 1u];
                j--;
            }
            map->changed_list[j] = v;
        }
    } else {
        uint32_t nbytes = (map->n_tiles + 7u) / 8u;
        for (i = 0; i < nbytes; i++) {
            unsigned b = map->changed[i];
            unsigned bit;
            for (bit = 0; b != 0u; bit++, b >>= 1) {
                if ((b & 1u) != 0u) {
                    map->changed_list[k++] = (uint16_t)(i * 8u + bit);
                }
            }
        }
    }
    take = map->n_changed < cap ? map->n_changed : (uint32_t)cap;
    for (i = 0; i < take; i++) {
        uint32_t t = map->changed_list[i];
        out[i] = (uint16_t)t;
        map->changed[t >> 3] = (uint8_t)(map->changed[t >> 3] & ~(1u << (t & 7u)));
    }
    for (i = take; i < map->n_changed; i++) {
        map->changed_list[i - take] = map->changed_list[i];
    }
    map->n_changed -= take;
    *n = take;
    return NS_OK;
}
#endif

ns_err_t ns_map_clear_mask(ns_map_t *map, uint32_t tile, uint8_t quadrant)
{
    unsigned slot;
    if (map == NULL || tile >= map->n_tiles || quadrant > 3u) {
        return NS_ERR_ARG;
    }
    slot = map->tile_slot[tile];
    if (slot == NS_NO_SLOT) {
        if (quadrant != 0u) {
            return NS_ERR_ARG;
        }
        map->mask_coarse[tile] = 0;
    } else {
        map->mask_fine[slot][quadrant] = 0;
    }
    if (slot == NS_NO_SLOT ||
        (map->mask_fine[slot][0] | map->mask_fine[slot][1] | map->mask_fine[slot][2] |
         map->mask_fine[slot][3]) == 0u) {
        map->dirty[tile >> 3] = (uint8_t)(map->dirty[tile >> 3] & ~(1u << (tile & 7u)));
    }
    return NS_OK;
}

/* Put tile t into slot s: fine = up(coarse). Its blocks change representation, so all four
 * quadrants are marked fully changed (dated now): the refinement and its `refined` bit
 * travel on, as in protocol/grid.py. */
static void store_tile(ns_map_t *m, uint32_t t, unsigned s)
{
    unsigned i;
    unsigned q;
    for (i = 0; i < NS_TILE_CELLS; i++) {
        unsigned f = nsi_fine_of_coarse(i);
        uint8_t v = m->coarse[t][i];
        m->fine[s][f] = v;
        m->fine[s][f + 1u] = v;
        m->fine[s][f + NS_FINE_SIDE] = v;
        m->fine[s][f + NS_FINE_SIDE + 1u] = v;
    }
    for (q = 0; q < 4u; q++) {
        m->mask_fine[s][q] = NS_MASK_ALL;
        m->since_fine[s][q] = m->now_tick;
    }
    m->fsum[s] = (uint16_t)(4u * m->csum[t]);
    nsi_bit_set(m->dirty, t);
    m->mask_coarse[t] = 0;
    m->since_coarse[t] = 0;
    m->tile_slot[t] = (uint8_t)s;
    m->slot_tile[s] = (uint16_t)t;
}

/* Take tile t out of its slot (its coarse cells are down(fine) already), and the coarse block is marked fully
 * changed (dated now) for the same reason. */
static void evict_tile(ns_map_t *m, uint32_t t)
{
    unsigned s = m->tile_slot[t];
    unsigned q;
    /* The coarse cells already equal down(fine): nsi_set_fine keeps them so. */
    for (q = 0; q < 4u; q++) {
        m->mask_fine[s][q] = 0;
        m->since_fine[s][q] = 0;
    }
    m->mask_coarse[t] = NS_MASK_ALL;
    m->since_coarse[t] = m->now_tick;
    nsi_bit_set(m->dirty, t);
    nsi_note_write(m, t); /* its stored bit falls */
    m->tile_slot[t] = NS_NO_SLOT;
}

ns_err_t ns_map_refine(ns_map_t *map, uint32_t tile)
{
    unsigned s;
    unsigned largest = 0;
    if (map == NULL || tile >= map->n_tiles) {
        return NS_ERR_ARG;
    }
    if (nsi_in_r(map, tile)) {
        return NS_OK;
    }
    map->refined[tile >> 3] = (uint8_t)(map->refined[tile >> 3] | (1u << (tile & 7u)));
    nsi_note_write(map, tile);
    if (map->n_stored < NS_CFG_REFINE_SLOTS) {
        store_tile(map, tile, map->n_stored);
        map->n_stored++;
        return NS_OK;
    }
    for (s = 1; s < NS_CFG_REFINE_SLOTS; s++) {
        if (map->slot_tile[s] > map->slot_tile[largest]) {
            largest = s;
        }
    }
    if (tile < map->slot_tile[largest]) {
        evict_tile(map, map->slot_tile[largest]);
        store_tile(map, tile, largest);
    } else {
        /* In R but not stored: its rank changed form, so it is re-sent whole. */
        map->mask_coarse[tile] = NS_MASK_ALL;
        map->since_coarse[tile] = map->now_tick;
        nsi_bit_set(map->dirty, tile);
    }
    return NS_OK;
}

ns_err_t ns_map_cell_class(const ns_map_t *map, uint32_t cx, uint32_t cy, int8_t *cls)
{
    static const int8_t signed_class[3] = {0, 1, -1}; /* nsi_cell_class order: unk, occ, free */
    if (map == NULL || cls == NULL || cx >= (uint32_t)map->tiles_x * NS_TILE_SIDE ||
        cy >= (uint32_t)map->tiles_y * NS_TILE_SIDE) {
        return NS_ERR_ARG;
    }
    *cls = signed_class[nsi_cell_class(
        map->coarse[(cy / NS_TILE_SIDE) * map->tiles_x + cx / NS_TILE_SIDE]
                   [(cy % NS_TILE_SIDE) * NS_TILE_SIDE + cx % NS_TILE_SIDE])];
    return NS_OK;
}
