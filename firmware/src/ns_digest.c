#include "ns_digest.h"

#include "ns_crc.h"
#include "ns_map_internal.h"

#define FANOUT (1u << NS_DIGEST_FANOUT_BITS)
#define MAX_DOUBLINGS 16u
/* Level-1 cache key: the children's rank sum (16 x 7681 < 2^17), then their count in R. */
#define KEY_IN_R_SHIFT 17u

_Static_assert(16u * NS_VERSION_MAX_VALUE < (1u << KEY_IN_R_SHIFT),
               "sixteen ranks sum below the key's in_R count");
_Static_assert(NS_CFG_MAX_TILES <= 65536, "four levels of fan-out 16 cover every map");
_Static_assert(NS_DIGEST_FANOUT == (1 << NS_DIGEST_FANOUT_BITS), "fan-out is the spec's");
_Static_assert(NS_DIGEST_MAX_LEVEL == 4, "the tree of 65535 tiles has levels 0..4");
_Static_assert(NS_DIGEST_FANOUT_BITS == 4u, "nsi_note_write marks level-1 node t >> 4");

static int bit_get(const uint8_t *bits, uint32_t i)
{
    return (bits[i >> 3] >> (i & 7u)) & 1u;
}

static void bit_clear(uint8_t *bits, uint32_t i)
{
    bits[i >> 3] = (uint8_t)(bits[i >> 3] & ~(1u << (i & 7u)));
}

/* Set bit i; return 1 when it was clear. */
static int bit_add(uint8_t *bits, uint32_t i)
{
    if (bit_get(bits, i)) {
        return 0;
    }
    nsi_bit_set(bits, i);
    return 1;
}

/* The first set bit at index >= from and < n, or -1. Whole zero bytes are skipped. */
static int32_t bit_next(const uint8_t *bits, uint32_t from, uint32_t n)
{
    uint32_t i = from;
    while (i < n) {
        if ((i & 7u) == 0u && bits[i >> 3] == 0u) {
            i += 8u;
            continue;
        }
        if (bit_get(bits, i)) {
            return (int32_t)i;
        }
        i++;
    }
    return -1;
}

ns_err_t ns_digest_config_check(const ns_digest_config_t *cfg)
{
    uint32_t d;
    uint32_t span;
    if (cfg == NULL || cfg->imin_ticks < 1u || cfg->k < 1u || cfg->answer_blocks_per_tick < 1u ||
        cfg->entries_per_tick < 1u) {
        return NS_ERR_ARG;
    }
    /* imax_ticks = imin_ticks * 2^d for some d in 0..16 (no overflow: stop at imax). */
    span = cfg->imin_ticks;
    for (d = 0; d <= MAX_DOUBLINGS; d++) {
        if (span == cfg->imax_ticks) {
            return NS_OK;
        }
        if (span > cfg->imax_ticks || span > 0x7FFFFFFFu) {
            break;
        }
        span <<= 1;
    }
    return NS_ERR_ARG;
}

static void trickle_start(ns_digest_t *d, uint32_t n)
{
    ns_trickle_t *tr = &d->trickle;
    uint32_t i = tr->interval_ticks;
    uint32_t half = i >> 1;
    tr->start_tick = n;
    tr->counter = 0;
    tr->fire_offset = half + ns_umod32(ns_trickle_jitter(d->robot_id, tr->interval_number),
                                       i - half);
    tr->interval_number++;
}

ns_err_t ns_digest_init(ns_digest_t *d, const ns_digest_config_t *cfg, uint16_t robot_id,
                        uint32_t n_tiles)
{
    uint32_t level;
    uint32_t base;
    if (d == NULL || ns_digest_config_check(cfg) != NS_OK || n_tiles < 1u ||
        n_tiles > NS_CFG_MAX_TILES) {
        return NS_ERR_ARG;
    }
    ns_mem_zero(d, sizeof *d);
    d->robot_id = robot_id;
    d->imin_ticks = cfg->imin_ticks;
    d->imax_ticks = cfg->imax_ticks;
    d->k = cfg->k;
    /* R: the smallest L >= 1 with 16^L >= n. */
    d->root_level = 1;
    while (((uint32_t)1u << (NS_DIGEST_FANOUT_BITS * d->root_level)) < n_tiles) {
        d->root_level++;
    }
    base = 0;
    for (level = 0; level < NS_DIGEST_LEVELS; level++) {
        uint32_t shift = NS_DIGEST_FANOUT_BITS * level;
        d->level_base[level] = base;
        d->level_nodes[level] =
            level <= d->root_level ? (n_tiles + ((uint32_t)1u << shift) - 1u) >> shift : 0u;
        base += d->level_nodes[level];
    }
    /* A bottom map: every hash 0, every key 0, nothing stored (all zero already). */
    d->last_entry = -1;
    d->last_answer = -1;
    d->last_hot = -1;
    d->trickle.interval_ticks = cfg->imin_ticks;
    d->trickle.differ_from = robot_id; /* 1002: none heard yet (no frame comes from us) */
    trickle_start(d, 0);
    return NS_OK;
}

uint32_t ns_trickle_jitter(uint16_t robot_id, uint32_t m)
{
    uint8_t b[6];
    uint32_t j = 0;
    b[0] = (uint8_t)(robot_id & 0xFFu);
    b[1] = (uint8_t)(robot_id >> 8);
    b[2] = (uint8_t)(m & 0xFFu);
    b[3] = (uint8_t)((m >> 8) & 0xFFu);
    b[4] = (uint8_t)((m >> 16) & 0xFFu);
    b[5] = (uint8_t)(m >> 24);
    if (ns_crc32(b, sizeof b, &j) != NS_OK) {
        j = 0; /* cannot happen: both pointers are valid */
    }
    return j;
}

ns_err_t ns_trickle_begin_tick(ns_digest_t *d, uint32_t n, int *fires)
{
    ns_trickle_t *tr;
    if (d == NULL || fires == NULL) {
        return NS_ERR_ARG;
    }
    tr = &d->trickle;
    if (tr->reset_pending && tr->interval_ticks > d->imin_ticks) {
        tr->reset_pending = 0;
        tr->interval_ticks = d->imin_ticks;
        trickle_start(d, n);
    } else {
        /* A reset heard at I = imin does nothing (RFC 6206 4.2, rule 6). */
        tr->reset_pending = 0;
        if (n - tr->start_tick >= tr->interval_ticks) {
            uint32_t twice = tr->interval_ticks <= 0x7FFFFFFFu ? tr->interval_ticks << 1
                                                               : 0xFFFFFFFFu;
            tr->interval_ticks = twice < d->imax_ticks ? twice : d->imax_ticks;
            trickle_start(d, n);
        }
    }
    *fires = (n - tr->start_tick == tr->fire_offset && tr->counter < d->k) ? 1 : 0;
    return NS_OK;
}

ns_err_t ns_digest_tile_hash(const ns_map_t *map, uint32_t tile, uint32_t *hash)
{
    uint32_t reg = NS_CRC32_START;
    uint8_t flag;
    unsigned s;
    ns_err_t err;
    if (map == NULL || hash == NULL || tile >= map->n_tiles) {
        return NS_ERR_ARG;
    }
    if (!nsi_nonbottom(map, tile) && !nsi_in_r(map, tile)) {
        *hash = 0; /* rank 0: nothing here */
        return NS_OK;
    }
    s = map->tile_slot[tile];
    flag = (uint8_t)((nsi_in_r(map, tile) ? 1u : 0u) | (s != NS_NO_SLOT ? 2u : 0u));
    err = ns_crc32_update(&reg, &flag, 1);
    if (err == NS_OK && s == NS_NO_SLOT) {
        err = ns_crc32_update(&reg, map->coarse[tile], NS_TILE_CELLS);
    } else if (err == NS_OK) {
        /* The four quadrants in block-key order, each a 64-cell block in index order. */
        unsigned q;
        for (q = 0; q < 4u && err == NS_OK; q++) {
            uint8_t block[NS_BLOCK_CELLS];
            unsigned i;
            /* A quadrant's row (block cells r*8 .. r*8+7) is eight consecutive fine cells:
             * its start indexed once per row (speed only, 1010). */
            for (i = 0; i < NS_BLOCK_CELLS; i += 8u) {
                const uint8_t *row = &map->fine[s][nsi_fine_index(q, i)];
                unsigned k;
                for (k = 0; k < 8u; k++) {
                    block[i + k] = row[k];
                }
            }
            err = ns_crc32_update(&reg, block, NS_BLOCK_CELLS);
        }
    }
    if (err != NS_OK) {
        return err;
    }
    reg ^= 0xFFFFFFFFu;
    *hash = reg != 0u ? reg : 1u; /* 0 always means "nothing here" */
    return NS_OK;
}

/* h(0, tile): from the map's tile-hash cache when the tile's key still matches, else from
 * its cells (*computed = 1). The key (rank, R bit, stored bit) names the cells exactly: a tile
 * goes through the phases (outside R) -> (in R, stored) -> (in R, not stored), each at most
 * once (ns_map_refine stores only a tile entering R, and a tile once evicted is never stored
 * again), and within a phase every change of a cell raises the rank (cells only grow by the
 * nibble-wise join, the rank is the sum of the nibbles). Decision 0992. */
static ns_err_t tile_hash_of(const ns_map_t *map, uint32_t tile, uint32_t *hash, int *computed)
{
#if NS_CFG_TILE_HASH_CACHE
    uint32_t key = 0x80000000u | (uint32_t)nsi_rank(map, tile) |
                   ((uint32_t)nsi_in_r(map, tile) << 16) |
                   ((uint32_t)(map->tile_slot[tile] != NS_NO_SLOT) << 17);
    ns_err_t err;
    if (map->hash_key[tile] == key) {
        *hash = map->hash_val[tile];
        *computed = 0;
        return NS_OK;
    }
    err = ns_digest_tile_hash(map, tile, hash);
    if (err == NS_OK) {
        map->hash_key[tile] = key;
        map->hash_val[tile] = *hash;
    }
    *computed = 1;
    return err;
#else
    *computed = 1;
    return ns_digest_tile_hash(map, tile, hash);
#endif
}

/* h(L, i), L >= 1, from the hashes one level down (children past the level's end count 0);
 * at level 1 the tiles' hashes are computed from the map's cells. */
static ns_err_t inner_of(ns_digest_t *d, const ns_map_t *map, uint32_t level, uint32_t index,
                         uint32_t *out)
{
    uint8_t buf[4u * FANOUT];
    uint32_t below = d->level_nodes[level - 1u];
    uint32_t first = index << NS_DIGEST_FANOUT_BITS;
    uint32_t any = 0;
    uint32_t j;
    uint32_t crc = 0;
    for (j = 0; j < FANOUT; j++) {
        uint32_t c = first + j;
        uint32_t h = 0;
        if (c < below && level == 1u) {
            int computed = 0;
            ns_err_t err = tile_hash_of(map, c, &h, &computed);
            if (err != NS_OK) {
                return err;
            }
            d->tiles_rehashed += computed && h != 0u;
        } else if (c < below) {
            h = d->inner_hash[d->level_base[level - 1u] - d->level_nodes[0] + c];
        }
        any |= h;
        buf[4u * j] = (uint8_t)(h & 0xFFu);
        buf[4u * j + 1u] = (uint8_t)((h >> 8) & 0xFFu);
        buf[4u * j + 2u] = (uint8_t)((h >> 16) & 0xFFu);
        buf[4u * j + 3u] = (uint8_t)(h >> 24);
    }
    if (any == 0u) {
        *out = 0;
        return NS_OK;
    }
    if (ns_crc32(buf, sizeof buf, &crc) != NS_OK) {
        return NS_ERR_ARG; /* cannot happen: valid pointers */
    }
    *out = crc != 0u ? crc : 1u;
    return NS_OK;
}

ns_err_t ns_digest_refresh(ns_digest_t *d, const ns_map_t *map)
{
    uint32_t level;
    uint32_t i;
    int any = 0;
#if NS_CFG_TILE_HASH_CACHE
    int scan_all;
#endif
    if (d == NULL || map == NULL || map->n_tiles != d->level_nodes[0]) {
        return NS_ERR_ARG;
    }
#if NS_CFG_TILE_HASH_CACHE
    /* 0992: a level-1 node no write marked since this digest last refreshed this map keeps
     * its key (every change of a rank, R bit or stored bit marks it), so only the marked ones
     * are scanned: the same nodes are found moved as by the scan of all of them. */
    scan_all = d->stale_map != map || *map->hash_reader != d;
    d->stale_map = map;
    *map->hash_reader = d;
#endif
    /* Level 1: a node whose tiles' rank sum, R count or stored bits moved is hashed again. */
    for (i = 0; i < d->level_nodes[1]; i++) {
        uint32_t first = i << NS_DIGEST_FANOUT_BITS;
        uint32_t end = first + FANOUT < d->level_nodes[0] ? first + FANOUT : d->level_nodes[0];
        uint32_t sum = 0;
        uint32_t n_in_r = 0;
        int moved = 0;
        uint32_t t;
        uint32_t key;
#if NS_CFG_TILE_HASH_CACHE
        if (!scan_all) {
            if (map->hash_stale[i >> 3] == 0u) {
                i |= 7u; /* none of these eight nodes marked */
                continue;
            }
            if (!bit_get(map->hash_stale, i)) {
                continue;
            }
        }
        bit_clear(map->hash_stale, i);
#endif
        for (t = first; t < end; t++) {
            int stored = map->tile_slot[t] != NS_NO_SLOT;
            sum += nsi_rank(map, t);
            n_in_r += (uint32_t)nsi_in_r(map, t);
            if (stored != bit_get(d->stored_seen, t)) {
                moved = 1;
                if (stored) {
                    nsi_bit_set(d->stored_seen, t);
                } else {
                    bit_clear(d->stored_seen, t);
                }
            }
        }
        key = sum | (n_in_r << KEY_IN_R_SHIFT);
        if (key != d->l1_key[i] || moved) {
            uint32_t h = 0;
            ns_err_t err;
            d->l1_key[i] = key;
            err = inner_of(d, map, 1, i, &h);
            if (err != NS_OK) {
                return err;
            }
            if (h != d->inner_hash[i]) {
                d->inner_hash[i] = h;
                if (d->root_level > 1u) {
                    nsi_bit_set(d->inner_stale, d->level_base[2] - d->level_nodes[0] +
                                                    (i >> NS_DIGEST_FANOUT_BITS));
                }
                any = 1;
            }
        }
    }
    if (!any) {
        return NS_OK;
    }
    /* Bottom-up over the stale nodes above level 1; a changed one marks its parent stale. */
    for (level = 2; level <= d->root_level; level++) {
        uint32_t off = d->level_base[level] - d->level_nodes[0];
        for (i = 0; i < d->level_nodes[level]; i++) {
            uint32_t h = 0;
            ns_err_t err;
            if (!bit_get(d->inner_stale, off + i)) {
                continue;
            }
            bit_clear(d->inner_stale, off + i);
            err = inner_of(d, map, level, i, &h);
            if (err != NS_OK) {
                return err;
            }
            if (h != d->inner_hash[off + i]) {
                d->inner_hash[off + i] = h;
                if (level < d->root_level) {
                    nsi_bit_set(d->inner_stale, d->level_base[level + 1u] - d->level_nodes[0] +
                                                    (i >> NS_DIGEST_FANOUT_BITS));
                }
            }
        }
    }
    return NS_OK;
}

int ns_digest_contains(const ns_digest_t *d, uint32_t level, uint32_t index)
{
    return d != NULL && level <= d->root_level && index < d->level_nodes[level];
}

/* h(level, index): a tile's from its cells, an inner node's from the cache. */
static ns_err_t hash_of(const ns_digest_t *d, const ns_map_t *map, uint32_t level,
                        uint32_t index, uint32_t *hash)
{
    if (level == 0u) {
        int computed = 0;
        return tile_hash_of(map, index, hash, &computed);
    }
    *hash = d->inner_hash[d->level_base[level] - d->level_nodes[0] + index];
    return NS_OK;
}

ns_err_t ns_digest_hash(const ns_digest_t *d, const ns_map_t *map, uint32_t level,
                        uint32_t index, uint32_t *hash)
{
    if (hash == NULL || map == NULL || !ns_digest_contains(d, level, index) ||
        map->n_tiles != d->level_nodes[0]) {
        return NS_ERR_ARG;
    }
    return hash_of(d, map, level, index, hash);
}

static void want(ns_digest_t *d, uint32_t level, uint32_t index)
{
    if (bit_add(d->pending_entries, d->level_base[level] + index)) {
        d->n_pending_entries++;
    }
}

ns_err_t ns_digest_want_entry(ns_digest_t *d, uint32_t level, uint32_t index)
{
    if (!ns_digest_contains(d, level, index)) {
        return NS_ERR_ARG;
    }
    want(d, level, index);
    return NS_OK;
}

/* The hot list's position of tile, or -1. */
static int hot_index(const ns_digest_t *d, uint32_t tile)
{
    unsigned i;
    for (i = 0; i < d->n_hot; i++) {
        if (d->hot[i] == tile) {
            return (int)i;
        }
    }
    return -1;
}

int ns_digest_is_hot(const ns_digest_t *d, uint32_t tile)
{
    return hot_index(d, tile) >= 0;
}

unsigned ns_digest_n_hot(const ns_digest_t *d)
{
    return d->n_hot;
}

int ns_digest_is_hot_key(const ns_digest_t *d, uint32_t key)
{
    return hot_index(d, key >> 2) >= 0;
}

/* Remove the hot list's i-th tile, keeping the order of the rest. */
static void hot_remove_at(ns_digest_t *d, unsigned i)
{
    for (; i + 1u < d->n_hot; i++) {
        d->hot[i] = d->hot[i + 1u];
        d->hot_from[i] = d->hot_from[i + 1u];
    }
    d->n_hot--;
}

static void hot_remove(ns_digest_t *d, uint32_t tile)
{
    int i = hot_index(d, tile);
    if (i >= 0) {
        hot_remove_at(d, (unsigned)i);
    }
}

/* Append tile unless it is already hot; a full list drops its oldest first (0865). Either
 * way `sender` is its asker now (0947). */
static void hot_add(ns_digest_t *d, uint32_t tile, uint16_t sender)
{
    int i = hot_index(d, tile);
    if (i < 0) {
        if (d->n_hot == NS_DIGEST_HOT_TILES) {
            hot_remove_at(d, 0);
        }
        i = (int)d->n_hot++;
        d->hot[i] = (uint16_t)tile;
    }
    d->hot_from[i] = sender;
}

void ns_digest_heard_from(ns_digest_t *d, uint16_t sender)
{
    unsigned i = 0;
    while (i < d->n_hot) {
        if (d->hot_from[i] == sender) {
            hot_remove_at(d, i);
        } else {
            i++;
        }
    }
}

/* A hot tile with no pending answer left leaves the list (0865). */
void ns_digest_prune_hot(ns_digest_t *d)
{
    unsigned i = 0;
    while (i < d->n_hot) {
        uint32_t key = (uint32_t)d->hot[i] * 4u;
        if (bit_get(d->pending_answers, key) || bit_get(d->pending_answers, key + 1u) ||
            bit_get(d->pending_answers, key + 2u) || bit_get(d->pending_answers, key + 3u)) {
            i++;
        } else {
            hot_remove_at(d, i);
        }
    }
}

uint32_t ns_digest_hot_answers(const ns_digest_t *d)
{
    uint32_t n = 0;
    unsigned i;
    for (i = 0; i < d->n_hot; i++) {
        unsigned q;
        for (q = 0; q < 4u; q++) {
            n += (uint32_t)bit_get(d->pending_answers, (uint32_t)d->hot[i] * 4u + q);
        }
    }
    return n;
}

int32_t ns_digest_next_hot_answer(const ns_digest_t *d, int32_t after)
{
    int32_t best_after = -1;
    int32_t best = -1;
    unsigned i;
    for (i = 0; i < d->n_hot; i++) {
        unsigned q;
        for (q = 0; q < 4u; q++) {
            int32_t key = (int32_t)((uint32_t)d->hot[i] * 4u + q);
            if (!bit_get(d->pending_answers, (uint32_t)key)) {
                continue;
            }
            if (best < 0 || key < best) {
                best = key;
            }
            if (key > after && (best_after < 0 || key < best_after)) {
                best_after = key;
            }
        }
    }
    return best_after >= 0 ? best_after : best;
}

ns_err_t ns_digest_hear(ns_digest_t *d, const ns_map_t *map, uint32_t level, uint32_t index,
                        uint32_t hash, uint16_t sender)
{
    uint32_t mine = 0;
    ns_err_t err;
    if (map == NULL || !ns_digest_contains(d, level, index) || map->n_tiles != d->level_nodes[0]) {
        return NS_ERR_ARG;
    }
    err = hash_of(d, map, level, index, &mine);
    if (err != NS_OK) {
        return err;
    }
    if (mine == hash) {
        /* 1002: an equal entry says this sender agrees on the node, nothing about the
         * neighbour that last differed (a line's far side cannot hear this sender), so only an
         * equal root from that neighbour counts for Trickle's suppression and starts 0839's
         * drain. */
        if (level == d->root_level && sender == d->trickle.differ_from) {
            if (d->trickle.counter < 0xFFu) {
                d->trickle.counter++; /* consistent (held at 255: k <= 255) */
            }
            d->root_once = 0;
            /* 0839: this neighbour holds our whole state, so start draining now (unless a
             * difference was heard this tick): each item still goes once. */
            if (d->last_differ_tick != map->now_tick) {
                d->last_differ_tick = map->now_tick - d->imax_ticks;
            }
        }
        /* 0830 (a): this neighbour agrees on this node (from any sender: the neighbour that
         * differed keeps asking while it differs, 1002). The tile's answers stay (0839):
         * another neighbour may have asked for them; they leave by draining. */
        if (bit_get(d->pending_entries, d->level_base[level] + index)) {
            ns_digest_drop_entry(d, d->level_base[level] + index);
            if (level == d->root_level) {
                d->root_once = 0;
            }
        }
        if (level == 0u) {
            hot_remove(d, index); /* 0865: this neighbour agrees; the answers stay sticky */
        }
        return NS_OK;
    }
    d->trickle.differ_from = sender;
    d->trickle.reset_pending = 1;
    d->last_differ_tick = map->now_tick;
    if (level == 0u) {
        if (mine != 0u) {
            /* Our blocks of the tile go out as answers; after joining them the sender's tile
             * equals ours unless it holds something we lack, which our entry lets it tell. */
            unsigned nq = map->tile_slot[index] != NS_NO_SLOT ? 4u : 1u;
            unsigned q;
            for (q = 0; q < nq; q++) {
                if (bit_add(d->pending_answers, index * 4u + q)) {
                    d->n_pending_answers++;
                }
            }
            hot_add(d, index, sender); /* 0865: its answers go first (0947: until heard) */
        }
        want(d, 0, index);
    } else if (mine == 0u) {
        want(d, level, index); /* "I have nothing here" */
        if (level == d->root_level) {
            d->root_once = 0; /* a root wanted by a difference is sticky */
        }
    } else {
        uint32_t first = index << NS_DIGEST_FANOUT_BITS;
        uint32_t end = first + FANOUT;
        uint32_t j;
        if (end > d->level_nodes[level - 1u]) {
            end = d->level_nodes[level - 1u];
        }
        for (j = first; j < end; j++) {
            /* A tile's hash is 0 exactly when its rank is: no need to hash it here. */
            int nonzero = level == 1u ? (nsi_nonbottom(map, j) || nsi_in_r(map, j))
                                      : hash_of(d, map, level - 1u, j, &mine) == NS_OK &&
                                            mine != 0u;
            if (nonzero) {
                want(d, level - 1u, j);
            }
        }
    }
    return NS_OK;
}

ns_err_t ns_digest_begin_tick(ns_digest_t *d, uint32_t n, int *fires)
{
    ns_err_t err;
    uint32_t root;
    if (d == NULL || fires == NULL) {
        return NS_ERR_ARG;
    }
    /* 0839: no item leaves unsent; after a quiet imax_ticks each leaves when next sent. */
    d->draining = (uint8_t)(n - d->last_differ_tick >= d->imax_ticks);
    /* 0839: a rotation whose period varies cannot alias with a periodic link. */
    d->stutter = (uint8_t)(!d->stutter && (ns_trickle_jitter(d->robot_id, n) & 1u) != 0u);
    err = ns_trickle_begin_tick(d, n, fires);
    if (err != NS_OK || !*fires) {
        return err;
    }
    root = d->level_base[d->root_level];
    if (!bit_get(d->pending_entries, root)) {
        want(d, d->root_level, 0);
        d->root_once = 1;
    }
    return NS_OK;
}

void ns_digest_sent_root(ns_digest_t *d)
{
    if (d->root_once) {
        ns_digest_drop_entry(d, d->level_base[d->root_level]);
        d->root_once = 0;
    }
}

int32_t ns_digest_next_entry(const ns_digest_t *d, uint32_t from)
{
    if (d == NULL || d->n_pending_entries == 0u) {
        return -1;
    }
    return bit_next(d->pending_entries, from, d->level_base[d->root_level] + 1u);
}

int32_t ns_digest_next_answer(const ns_digest_t *d, uint32_t from)
{
    if (d == NULL || d->n_pending_answers == 0u) {
        return -1;
    }
    return bit_next(d->pending_answers, from, d->level_nodes[0] * 4u);
}

void ns_digest_node_of(const ns_digest_t *d, uint32_t flat, uint32_t *level, uint32_t *index)
{
    uint32_t l = 0;
    while (l < d->root_level && flat >= d->level_base[l + 1u]) {
        l++;
    }
    *level = l;
    *index = flat - d->level_base[l];
}

void ns_digest_drop_entry(ns_digest_t *d, uint32_t flat)
{
    if (bit_get(d->pending_entries, flat)) {
        bit_clear(d->pending_entries, flat);
        d->n_pending_entries--;
    }
}

void ns_digest_drop_answer(ns_digest_t *d, uint32_t key)
{
    if (bit_get(d->pending_answers, key)) {
        bit_clear(d->pending_answers, key);
        d->n_pending_answers--;
    }
}
