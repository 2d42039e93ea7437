#include "ns_pde.h"

#include "ns_map_internal.h"

ns_err_t ns_pde_init(ns_pde_t *pde)
{
    if (pde == NULL) {
        return NS_ERR_ARG;
    }
    pde->refresh_after = -1;
    return NS_OK;
}

static int rank_positive(const ns_map_t *m, uint32_t t)
{
    return nsi_nonbottom(m, t) || nsi_in_r(m, t);
}

/* Encode block q of tile t, whose cells the caller has read (cells[0..63]), with `cover`. */
static ns_err_t put_cells(ns_map_t *m, ns_writer_t *w, uint32_t t, unsigned q,
                          const uint8_t *cells, uint64_t cover)
{
    uint16_t rank;
    uint8_t stored = (uint8_t)(m->tile_slot[t] != NS_NO_SLOT);
    ns_err_t err = ns_map_rank(m, t, &rank);
    if (err == NS_OK) {
        err = ns_encode_record(w, (uint16_t)t, rank, stored, (uint8_t)q,
                               (uint8_t)nsi_in_r(m, t), cells, cover);
    }
    return err;
}

static ns_err_t put_block(ns_map_t *m, ns_writer_t *w, uint32_t t, unsigned q, uint64_t cover)
{
    uint8_t cells[NS_BLOCK_CELLS];
    uint64_t mask;
    uint32_t since;
    ns_err_t err = ns_map_block(m, t, (uint8_t)q, cells, &mask, &since);
    if (err == NS_OK) {
        err = put_cells(m, w, t, q, cells, cover);
    }
    return err;
}

/* The block after `after` in cyclic (tile_id, quadrant) order whose tile has rank > 0, or -1.
 * The next quadrant of the same stored tile first, then quadrant 0 of later tiles, then
 * wrapping round to tile 0 (the same walk as protocol/pde.py next_refresh_key). */
static int32_t next_refresh_key(const ns_map_t *m, int32_t after)
{
    int32_t n = (int32_t)m->n_tiles;
    int32_t t0 = after >= 0 ? after >> 2 : -1;
    int32_t t;
    int32_t last;
    if (t0 >= 0 && t0 < n && rank_positive(m, (uint32_t)t0) &&
        m->tile_slot[t0] != NS_NO_SLOT && (after & 3) < 3) {
        return after + 1;
    }
    for (t = t0 + 1; t < n; t++) {
        if (rank_positive(m, (uint32_t)t)) {
            return t * 4;
        }
    }
    last = t0 < n - 1 ? t0 : n - 1;
    for (t = 0; t <= last; t++) {
        if (rank_positive(m, (uint32_t)t)) {
            return t * 4;
        }
    }
    return -1;
}

/* Step 1: the refresh record. The budget always holds one full record (budget_min_bytes),
 * and it carries every cell, so the block's change mask is cleared. */
static ns_err_t refresh(ns_map_t *m, ns_pde_t *p, ns_writer_t *w)
{
    int32_t key = next_refresh_key(m, p->refresh_after);
    ns_err_t err;
    if (key < 0) {
        return NS_OK; /* every tile is bottom: nothing to refresh */
    }
    err = put_block(m, w, (uint32_t)key >> 2, (unsigned)key & 3u, NS_MASK_ALL);
    if (err == NS_OK) {
        err = ns_map_clear_mask(m, (uint32_t)key >> 2, (uint8_t)(key & 3));
    }
    if (err == NS_OK) {
        p->refresh_after = key;
    }
    return err;
}

/* Dirty blocks are picked up to this many per scan of the map, oldest first. */
#define PDE_BATCH 4u

typedef struct {
    uint32_t since;
    uint32_t tile;
    uint8_t quadrant;
} dirty_t;

/* Keep batch[0 .. *n-1] the oldest blocks seen so far by (dirty_since, tile_id, quadrant).
 * Blocks arrive in (tile_id, quadrant) order, so a strict comparison keeps ties in order. */
static void offer(dirty_t *batch, unsigned *n, uint32_t since, uint32_t t, unsigned q)
{
    unsigned pos = *n;
    if (*n == PDE_BATCH && since >= batch[PDE_BATCH - 1u].since) {
        return;
    }
    while (pos > 0u && since < batch[pos - 1u].since) {
        pos--;
    }
    if (*n < PDE_BATCH) {
        (*n)++;
    }
    {
        unsigned k;
        for (k = *n - 1u; k > pos; k--) {
            batch[k] = batch[k - 1u];
        }
    }
    batch[pos].since = since;
    batch[pos].tile = t;
    batch[pos].quadrant = (uint8_t)q;
}

/* One scan of the map: the up to PDE_BATCH oldest dirty blocks, in packing order. */
static unsigned oldest_dirty(const ns_map_t *m, dirty_t *batch)
{
    unsigned n = 0;
    uint32_t byte;
    /* Only tiles whose dirty bit is set can hold a non-zero mask (every write that makes a
     * mask non-zero sets the bit; it is cleared only when all the tile's masks are zero), so
     * the scan visits those, in id order: byte by byte, then bit by bit. */
    for (byte = 0; byte < (m->n_tiles + 7u) / 8u; byte++) {
        unsigned bits = m->dirty[byte];
        uint32_t t;
        for (t = byte * 8u; bits != 0u; t++, bits >>= 1) {
            unsigned s;
            if ((bits & 1u) == 0u) {
                continue;
            }
            s = m->tile_slot[t];
            if (s == NS_NO_SLOT) {
                /* The common case, a block younger than a full batch, is decided inline. */
                if (m->mask_coarse[t] != 0u &&
                    (n < PDE_BATCH || m->since_coarse[t] < batch[PDE_BATCH - 1u].since)) {
                    offer(batch, &n, m->since_coarse[t], t, 0);
                }
            } else {
                unsigned q;
                for (q = 0; q < 4u; q++) {
                    if (m->mask_fine[s][q] != 0u) {
                        offer(batch, &n, m->since_fine[s][q], t, q);
                    }
                }
            }
        }
    }
    return n;
}

ns_err_t ns_pde_pack(ns_map_t *map, ns_pde_t *pde, const ns_header_t *hdr, uint32_t tick_index,
                     uint32_t refresh_every_ticks, size_t budget_bytes, uint8_t *out, size_t cap,
                     size_t *len)
{
    ns_writer_t w;
    ns_err_t err;
    if (map == NULL || pde == NULL || hdr == NULL || out == NULL || len == NULL ||
        refresh_every_ticks == 0u || budget_bytes < NS_LIMITS_BUDGET_MIN_BYTES ||
        budget_bytes > NS_LIMITS_MAX_FRAME_BYTES) {
        return NS_ERR_ARG;
    }
    if (cap < budget_bytes) {
        return NS_ERR_SHORT;
    }
    err = ns_encode_begin(&w, out, budget_bytes, hdr);
    if (err != NS_OK) {
        return err;
    }
    if (ns_umod32(tick_index, refresh_every_ticks) == 0u) {
        err = refresh(map, pde, &w);
        if (err != NS_OK) {
            return err;
        }
    }
    for (;;) {
        dirty_t batch[PDE_BATCH];
        unsigned n = oldest_dirty(map, batch);
        unsigned k;
        int stop = (n == 0u);
        for (k = 0; k < n && !stop; k++) {
            uint32_t t = batch[k].tile;
            unsigned q = batch[k].quadrant;
            uint8_t cells[NS_BLOCK_CELLS];
            uint64_t mask;
            uint32_t since;
            size_t body;
            uint8_t enc;
            uint64_t carried;
            if (w.count >= NS_LIMITS_MAX_RECORDS) {
                stop = 1;
                break;
            }
            err = ns_map_block(map, t, (uint8_t)q, cells, &mask, &since);
            if (err == NS_OK) {
                err = ns_block_choose(cells, mask, &enc, &carried, &body);
            }
            if (err != NS_OK) {
                return err;
            }
            if (NS_RECORD_HEADER_BYTES + body > w.cap - NS_CRC_BYTES - w.pos) {
                stop = 1; /* the rest waits for the next tick, in the same order */
                break;
            }
            err = put_cells(map, &w, t, q, cells, carried); /* cells read above */
            if (err == NS_OK) {
                err = ns_map_clear_mask(map, t, (uint8_t)q);
            }
            if (err != NS_OK) {
                return err;
            }
        }
        if (stop || n < PDE_BATCH) {
            break; /* a short batch held every dirty block */
        }
    }
    return ns_encode_finish(&w, len);
}
