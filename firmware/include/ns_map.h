/*
 * The occupancy map of one node: coarse tiles of 8 x 8 cells, up to NS_CFG_REFINE_SLOTS tiles
 * stored fine (16 x 16), the grow-only refined set R, and the PDE change masks.
 * The caller owns all storage: ns_map_t holds the per-slot arrays and pointers to the per-tile
 * arrays, which live in a caller-provided arena of ns_map_arena_bytes(n_tiles) bytes (static
 * on the MCU, sized by the run's map in the simulator: decision 0885). Nothing is allocated.
 * Cell byte: occupied evidence in the high nibble, free evidence in the low nibble.
 */
#ifndef NS_MAP_H
#define NS_MAP_H

#include "ns_common.h"

/* Bytes of n rounded up to 8: every per-tile array starts 8-byte aligned in its arena. */
#define NS_ARENA_ALIGN8(n) ((((size_t)(n)) + 7u) & ~(size_t)7u)

/* Bytes of the per-tile arena of a map of n tiles (a constant expression, for static arenas);
 * ns_map_arena_bytes(n) returns the same for 1 <= n <= NS_CFG_MAX_TILES. */
#define NS_MAP_ARENA_BYTES(n)                                                                \
    (NS_ARENA_ALIGN8((size_t)(n) * 8u) + NS_ARENA_ALIGN8((size_t)(n) * 4u) +                \
     NS_ARENA_ALIGN8((size_t)(n) * 2u) + NS_ARENA_ALIGN8((size_t)(n) * NS_TILE_CELLS) +     \
     NS_ARENA_ALIGN8((size_t)(n)) + 4u * NS_ARENA_ALIGN8(((size_t)(n) + 7u) / 8u) +        \
     NS_MAP_CHANGED_ARENA_BYTES(n) + NS_MAP_HASH_ARENA_BYTES(n))

/* The changed set's share of the arena (its list and bitset; 0 when NS_CFG_CHANGED_SET is 0). */
#if NS_CFG_CHANGED_SET
#define NS_MAP_CHANGED_ARENA_BYTES(n)                                                        \
    (NS_ARENA_ALIGN8((size_t)(n) * 2u) + NS_ARENA_ALIGN8(((size_t)(n) + 7u) / 8u))
#else
#define NS_MAP_CHANGED_ARENA_BYTES(n) ((size_t)0)
#endif

/* The tile-hash cache's share (its keys and hashes; 0 when NS_CFG_TILE_HASH_CACHE is 0). */
#if NS_CFG_TILE_HASH_CACHE
#define NS_MAP_HASH_ARENA_BYTES(n)                                                           \
    (2u * NS_ARENA_ALIGN8((size_t)(n) * 4u) + NS_ARENA_ALIGN8(((size_t)(n) + 127u) / 128u) + 8u)
#else
#define NS_MAP_HASH_ARENA_BYTES(n) ((size_t)0)
#endif

typedef struct {
    uint16_t tiles_x;
    uint16_t tiles_y;
    uint32_t n_tiles;
    uint32_t now_tick; /* the tick that change masks record as dirty_since */
    uint8_t n_stored;
    uint16_t slot_tile[NS_CFG_REFINE_SLOTS];
    /* The caller's arena (ns_map_init): every per-tile array below points into it. */
    uint64_t *arena;
    size_t arena_bytes;
    /* Per tile (n_tiles entries, or bits): */
    uint8_t *tile_slot; /* NS_NO_SLOT when the tile is stored coarse */
    uint8_t *refined;   /* R, a bitset */
    /* Tiles with any non-bottom cell (rank > 0). Cells only grow, so a bit never clears. */
    uint8_t *nonbottom;
    /* Tiles where a coarse cell changed class (unknown/free/occupied) since the mapper last
     * counted their edge cells. */
    uint8_t *edge_stale;
    /* Tiles with a non-zero change mask in any of their blocks (speeds up the packer). */
    uint8_t *dirty;
#if NS_CFG_CHANGED_SET
    /* The changed set (decision 0910): tiles whose coarse view rose since the set was last
     * taken (ns_map_take_changed), as a bitset and as a list of the same n_changed tiles.
     * Every writer of a coarse cell notes its tile (nsi_note_changed); an observer reads
     * what moved without comparing whole maps. Nothing in the protocol reads it. */
    uint8_t *changed;
    uint16_t *changed_list;
    uint32_t n_changed;
#endif
#if NS_CFG_TILE_HASH_CACHE
    /* The digest's tile hashes (decision 0992), written by ns_digest.c only: hash_val[t] is
     * h(0, t) while hash_key[t] equals the tile's NSI_HASH_KEY (its rank, R bit and stored
     * bit, and a valid bit, so the zeroed arena holds no entry). A cache of the cells, not
     * state: a const map may fill it. */
    uint32_t *hash_key;
    uint32_t *hash_val;
    /* Bit g: a tile of the digest's level-1 node g (tiles 16g .. 16g+15) may have changed
     * rank, R bit or stored bit since *hash_reader, the digest that last refreshed over this
     * map, cleared it (nsi_note_write). A digest that is not the reader scans every node. */
    uint8_t *hash_stale;
    const void **hash_reader;
#endif
    /* Coarse cells; for a stored tile they are kept equal to down(fine) at every write (fine
     * cells only grow, so that is one join per write), and the fine cells are the state. */
    uint8_t (*coarse)[NS_TILE_CELLS];
    uint8_t fine[NS_CFG_REFINE_SLOTS][NS_FINE_CELLS]; /* row-major 16 x 16 */
    /* Sums of occ + free: of each tile's coarse view, and of each slot's fine cells. They make
     * the rank (the version of every record sent) O(1). */
    uint16_t *csum;
    uint16_t fsum[NS_CFG_REFINE_SLOTS];
    uint64_t *mask_coarse;
    uint32_t *since_coarse;
    uint64_t mask_fine[NS_CFG_REFINE_SLOTS][4];
    uint32_t since_fine[NS_CFG_REFINE_SLOTS][4];
} ns_map_t;

/* Bytes of arena a map of n_tiles tiles needs (NS_MAP_ARENA_BYTES); 0 when n_tiles is outside
 * 1 .. NS_CFG_MAX_TILES. */
size_t ns_map_arena_bytes(uint32_t n_tiles);

/*
 * Reset *map to bottom (every cell 0x00, R empty) with tiles_x * tiles_y tiles, its per-tile
 * arrays in arena[0 .. arena_bytes-1] (caller-owned, 8-byte aligned by its type, at least
 * ns_map_arena_bytes(tiles) bytes, kept alive and unshared while the map is used).
 * NS_ERR_ARG for NULL, a zero side, more than NS_CFG_MAX_TILES tiles or a short arena.
 */
NS_CHECK_RESULT ns_err_t ns_map_init(ns_map_t *map, uint16_t tiles_x, uint16_t tiles_y,
                                     uint64_t *arena, size_t arena_bytes);

/* The tile's rank (its version): see docs/design-brief.md. NS_ERR_ARG for a bad tile. */
NS_CHECK_RESULT ns_err_t ns_map_rank(const ns_map_t *map, uint32_t tile, uint16_t *rank);

/* *refined / *stored receive whether the tile is in R / stored fine. Either may be NULL. */
NS_CHECK_RESULT ns_err_t ns_map_tile_state(const ns_map_t *map, uint32_t tile, uint8_t *refined,
                                           uint8_t *stored);

/* The coarse view of a tile (down(fine) when stored) into out[0..63] (caller-owned). */
NS_CHECK_RESULT ns_err_t ns_map_coarse_view(const ns_map_t *map, uint32_t tile, uint8_t *out);

/* The fine cells of a stored tile into out[0..255], row-major 16 x 16. NS_ERR_ARG when the
 * tile is not stored fine. */
NS_CHECK_RESULT ns_err_t ns_map_fine_cells(const ns_map_t *map, uint32_t tile, uint8_t *out);

/*
 * One 64-cell block: the coarse tile (quadrant 0) or quadrant q of a stored tile, into
 * cells[0..63]; *mask and *since receive its change mask and dirty_since.
 */
NS_CHECK_RESULT ns_err_t ns_map_block(const ns_map_t *map, uint32_t tile, uint8_t quadrant,
                                      uint8_t *cells, uint64_t *mask, uint32_t *since);

/*
 * Take the changed set: the ids of the tiles whose coarse view rose since the set was last
 * taken (or since ns_map_init), ascending, at most cap of them, into out[0 .. *n-1]; they
 * leave the set, and any beyond cap (the largest ids) stay in it for the next take. A tile
 * is in the set iff one of its coarse cells was written a new value (cells only rise, so its
 * view differs from the one the last taker read). NS_ERR_ARG for NULL map or n, or a NULL
 * out with cap > 0. O(taken^2) for a few tiles, O(n_tiles / 8) for many; nothing allocated.
 */
#if NS_CFG_CHANGED_SET
NS_CHECK_RESULT ns_err_t ns_map_take_changed(ns_map_t *map, uint16_t *out, size_t cap,
                                             size_t *n);
#endif

/* Clear a block's change mask (after it was packed). */
NS_CHECK_RESULT ns_err_t ns_map_clear_mask(ns_map_t *map, uint32_t tile, uint8_t quadrant);

/* Add the tile to R (grow-only); it becomes stored fine when it is among the refine_slots
 * smallest ids of R, evicting the largest stored tile if the slots are full. */
NS_CHECK_RESULT ns_err_t ns_map_refine(ns_map_t *map, uint32_t tile);

/*
 * Class of coarse cell (cx, cy), cx < tiles_x * 8 and cy < tiles_y * 8: *cls receives -1 free,
 * 0 unknown or +1 occupied (occupied wins ties), exactly netsim_protocol.grid.Grid.classify()[cy, cx].
 * NS_ERR_ARG for NULL or a cell off the map.
 */
NS_CHECK_RESULT ns_err_t ns_map_cell_class(const ns_map_t *map, uint32_t cx, uint32_t cy,
                                           int8_t *cls);

#endif /* NS_MAP_H */
