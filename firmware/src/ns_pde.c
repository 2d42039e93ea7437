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

/* The deltas: dirty blocks oldest first while they fit what is left of the writer. */
static ns_err_t pack_deltas(ns_map_t *map, ns_writer_t *w)
{
    ns_err_t err;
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
            if (w->count >= NS_LIMITS_MAX_RECORDS) {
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
            if (NS_RECORD_HEADER_BYTES + body > w->cap - NS_CRC_BYTES - w->pos) {
                stop = 1; /* the rest waits for the next tick, in the same order */
                break;
            }
            err = put_cells(map, w, t, q, cells, carried); /* cells read above */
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
    return NS_OK;
}

/* Bytes left for records and the digest section before the CRC. */
static size_t writer_left(const ns_writer_t *w)
{
    return w->cap - NS_CRC_BYTES - w->pos;
}

/* The next pending answer after `after` in cyclic block-key order, or -1. */
static int32_t next_answer_cyclic(const ns_digest_t *dg, int32_t after)
{
    int32_t key = ns_digest_next_answer(dg, (uint32_t)(after + 1));
    return key >= 0 ? key : ns_digest_next_answer(dg, 0);
}

/* Where a set's service starts this tick: after the last item sent, or at it on a stutter
 * tick (decision 0839); last is -1 before the first. */
static int32_t service_after(const ns_digest_t *dg, int32_t last)
{
    return (dg->stutter && last >= 0) ? last - 1 : last;
}

/* The next pending answer after `after` in cyclic block-key order, skipping the hot tiles'
 * (decision 0865: they have their own pass), or -1. */
static int32_t next_rest_cyclic(const ns_digest_t *dg, int32_t after)
{
    int32_t key = next_answer_cyclic(dg, after);
    int32_t first = key;
    while (key >= 0 && ns_digest_is_hot_key(dg, (uint32_t)key)) {
        key = next_answer_cyclic(dg, key);
        if (key == first) {
            return -1; /* every pending key is hot */
        }
    }
    return key;
}

/* Where one list of digest step 2 stands this tick: the next key to visit (-1: none) and
 * how many of the list's keys are left to visit (each is visited at most once). */
typedef struct {
    int hot; /* 1: the hot tiles' keys, 0: the rest */
    int32_t key;
    uint32_t visits;
} answer_cursor_t;

static int32_t cursor_next(const ns_digest_t *dg, const answer_cursor_t *c, int32_t after)
{
    return c->hot ? ns_digest_next_hot_answer(dg, after) : next_rest_cyclic(dg, after);
}

/* One pass of digest step 2 over cursor c: at most `limit` answers and at most `*budget`
 * in all. A key no longer valid (a quadrant > 0 of a tile not stored fine) or of a bottom
 * tile is dropped (it does not count, nor move the pointer); *full = 1 at the first that
 * does not fit (it stays pending and ends the step). */
static ns_err_t answer_pass(ns_map_t *map, ns_digest_t *dg, ns_writer_t *w, answer_cursor_t *c,
                            unsigned limit, unsigned *budget, int *full)
{
    int32_t *last = c->hot ? &dg->last_hot : &dg->last_answer;
    unsigned n = 0;
    while (c->key >= 0 && c->visits > 0u && n < limit && *budget > 0u) {
        int32_t key = c->key;
        uint32_t t = (uint32_t)key >> 2;
        unsigned q = (unsigned)key & 3u;
        ns_err_t err;
        if (!rank_positive(map, t) || (q != 0u && map->tile_slot[t] == NS_NO_SLOT)) {
            ns_digest_drop_answer(dg, (uint32_t)key);
        } else {
            if (w->count >= NS_LIMITS_MAX_RECORDS) {
                *full = 1;
                return NS_OK;
            }
            err = put_block(map, w, t, q, NS_MASK_ALL);
            if (err == NS_ERR_SHORT) {
                *full = 1;
                return NS_OK;
            }
            if (err == NS_OK) {
                err = ns_map_clear_mask(map, t, (uint8_t)q); /* the record carries every cell */
            }
            if (err != NS_OK) {
                return err;
            }
            /* The key stays pending (sticky, 0830) until it drains: it leaves now when it was
             * sent while draining (0839). */
            *last = key; /* a hot key stays hot until its asker is heard (0947) */
            if (dg->draining) {
                ns_digest_drop_answer(dg, (uint32_t)key);
            }
            n++;
            (*budget)--;
        }
        c->visits--;
        c->key = c->visits > 0u ? cursor_next(dg, c, key) : -1;
    }
    return NS_OK;
}

/* Digest step 2 (decisions 0838, 0865): pending answers as full-state records (the refresh
 * record's form), at most `limit` (answer_blocks_per_tick = a). With a >= 2 the passes are:
 * the hot tiles' keys (at most a - 1), the rest (what is left of a: its rotation keeps at
 * least one slot a tick), the hot keys again (what the first hot pass left, so no slot goes
 * unused); with a = 1: hot, then the rest, except on a stutter tick, when the rest goes
 * first. Each list is served
 * cyclically after its own last key sent (at it on a stutter tick, 0839). */
static ns_err_t pack_answers(ns_map_t *map, ns_digest_t *dg, ns_writer_t *w, unsigned limit,
                             uint32_t *sent)
{
    answer_cursor_t hot;
    answer_cursor_t rest;
    answer_cursor_t *order[3];
    unsigned limits[3];
    unsigned n_passes;
    unsigned budget = limit;
    unsigned i;
    int full = 0;
    ns_err_t err = NS_OK;
    ns_digest_prune_hot(dg);
    hot.hot = 1;
    hot.visits = ns_digest_hot_answers(dg);
    hot.key = hot.visits > 0u ? cursor_next(dg, &hot, service_after(dg, dg->last_hot)) : -1;
    rest.hot = 0;
    rest.visits = dg->n_pending_answers - hot.visits; /* the hot passes drop only hot keys */
    rest.key = rest.visits > 0u ? cursor_next(dg, &rest, service_after(dg, dg->last_answer))
                                : -1;
    if (limit == 1u && dg->stutter) {
        order[0] = &rest;
        order[1] = &hot;
        limits[0] = 1u;
        limits[1] = 1u;
        n_passes = 2u;
    } else {
        order[0] = &hot;
        order[1] = &rest;
        order[2] = &hot;
        limits[0] = limit >= 2u ? limit - 1u : 1u;
        limits[1] = limit;
        limits[2] = limit;
        n_passes = 3u;
    }
    for (i = 0; i < n_passes && !full && err == NS_OK; i++) {
        err = answer_pass(map, dg, w, order[i], limits[i], &budget, &full);
    }
    *sent = limit - budget;
    return err;
}

/* Pending entry `flat` with its hash now, as the codec's entry. */
static ns_err_t entry_of(const ns_map_t *map, const ns_digest_t *dg, uint32_t flat,
                         ns_digest_entry_t *e)
{
    uint32_t level;
    uint32_t index;
    ns_digest_node_of(dg, flat, &level, &index);
    e->level = (uint8_t)level;
    e->index = (uint16_t)index;
    return ns_digest_hash(dg, map, level, index, &e->hash);
}

/* The digest section (0810), written by the codec after the last record. The `count`
 * pending entries taken are the next ones cyclically after the last sent: `ahead` of them
 * after the pointer and the rest wrapped round from the first, all of which come before the
 * pointer, so the wrapped ones first give ascending order. They leave the pending set and the
 * pointer moves to the last one taken (in cyclic order). count <= NS_CFG_DIGEST_MAX_ENTRIES
 * (ns_node_init holds entries_per_tick to it), so they fit the stack array. */
static ns_err_t put_digest(const ns_map_t *map, ns_digest_t *dg, ns_writer_t *w,
                          unsigned count)
{
    ns_digest_entry_t entries[NS_CFG_DIGEST_MAX_ENTRIES];
    uint32_t start = (uint32_t)(service_after(dg, dg->last_entry) + 1);
    unsigned ahead = 0;
    unsigned wrapped;
    unsigned k;
    int32_t flat;
    int32_t last_taken = -1;
    ns_err_t err;
    if (count == 0u || count > NS_CFG_DIGEST_MAX_ENTRIES) {
        return NS_ERR_ARG;
    }
    for (flat = ns_digest_next_entry(dg, start); flat >= 0 && ahead < count;
         flat = ns_digest_next_entry(dg, (uint32_t)flat + 1u)) {
        ahead++;
        last_taken = flat;
    }
    wrapped = count - ahead;
    flat = ns_digest_next_entry(dg, 0);
    for (k = 0; k < wrapped; k++) {
        if (flat < 0) {
            return NS_ERR_ARG; /* fewer pending than counted: cannot happen */
        }
        err = entry_of(map, dg, (uint32_t)flat, &entries[k]);
        if (err != NS_OK) {
            return err;
        }
        last_taken = flat;
        flat = ns_digest_next_entry(dg, (uint32_t)flat + 1u);
    }
    flat = ns_digest_next_entry(dg, start);
    for (k = 0; k < ahead; k++) {
        if (flat < 0) {
            return NS_ERR_ARG;
        }
        err = entry_of(map, dg, (uint32_t)flat, &entries[wrapped + k]);
        if (err != NS_OK) {
            return err;
        }
        flat = ns_digest_next_entry(dg, (uint32_t)flat + 1u);
    }
    err = ns_encode_digest(w, entries, count); /* sets the DIGEST flag */
    if (err != NS_OK) {
        return err;
    }
    /* Sent entries stay pending (sticky, 0830) but a Trickle-fired root, which sorts last. */
    if (entries[count - 1u].level == dg->root_level) {
        ns_digest_sent_root(dg);
    }
    if (dg->draining) { /* 0839: each sent entry leaves (a dropped one is a no-op) */
        for (k = 0; k < count; k++) {
            ns_digest_drop_entry(dg, dg->level_base[entries[k].level] + entries[k].index);
        }
    }
    dg->last_entry = last_taken;
    return NS_OK;
}

static ns_err_t pack_digest(ns_map_t *map, ns_digest_t *dg, const ns_pde_policy_t *pol,
                            ns_writer_t *w, uint32_t tick_index, ns_pde_sent_t *sent)
{
    int fires = 0;
    size_t left;
    size_t m;
    ns_err_t err = ns_digest_begin_tick(dg, tick_index, &fires);
    if (err != NS_OK) {
        return err;
    }
    /* 0838: deltas first, then answers and entries into what they leave. */
    err = pack_deltas(map, w);
    if (err == NS_OK) {
        err = pack_answers(map, dg, w, pol->answer_blocks_per_tick, &sent->answers);
    }
    if (err != NS_OK) {
        return err;
    }
    left = writer_left(w);
    m = dg->n_pending_entries;
    if (m > pol->entries_per_tick) {
        m = pol->entries_per_tick;
    }
    /* m <= entries_per_tick <= 255: step down to (left - 1) / 7 without a division (the
     * lx106 libgcc link has no __udivsi3). */
    while (m > 0u && NS_DIGEST_COUNT_BYTES + NS_DIGEST_ENTRY_BYTES * m > left) {
        m--;
    }
    if (m >= 1u) {
        /* The hashes are read now: the map does not change until the frame is done. */
        err = ns_digest_refresh(dg, map);
        if (err != NS_OK) {
            return err;
        }
        err = put_digest(map, dg, w, (unsigned)m);
        sent->entries = (uint32_t)m;
    }
    return err;
}

ns_err_t ns_pde_pack_tick(ns_map_t *map, ns_pde_t *pde, ns_digest_t *digest,
                          const ns_pde_policy_t *pol, const ns_header_t *hdr, uint32_t tick_index,
                          uint8_t *out, size_t cap, size_t *len, ns_pde_sent_t *sent)
{
    ns_writer_t w;
    ns_err_t err;
    if (map == NULL || pde == NULL || pol == NULL || hdr == NULL || out == NULL || len == NULL ||
        sent == NULL || pol->policy >= NS_DISSEM_COUNT ||
        (pol->policy == NS_DISSEM_REFRESH && pol->refresh_every_ticks == 0u) ||
        (pol->policy == NS_DISSEM_DIGEST &&
         (digest == NULL || pol->answer_blocks_per_tick == 0u || pol->entries_per_tick == 0u)) ||
        pol->budget_bytes < NS_LIMITS_BUDGET_MIN_BYTES ||
        pol->budget_bytes > NS_LIMITS_MAX_FRAME_BYTES) {
        return NS_ERR_ARG;
    }
    if (cap < pol->budget_bytes) {
        return NS_ERR_SHORT;
    }
    sent->entries = 0;
    sent->answers = 0;
    err = ns_encode_begin(&w, out, pol->budget_bytes, hdr);
    if (err != NS_OK) {
        return err;
    }
    if (pol->policy == NS_DISSEM_DIGEST) {
        err = pack_digest(map, digest, pol, &w, tick_index, sent);
    } else {
        if (pol->policy == NS_DISSEM_REFRESH &&
            ns_umod32(tick_index, pol->refresh_every_ticks) == 0u) {
            err = refresh(map, pde, &w);
        }
        if (err == NS_OK) {
            err = pack_deltas(map, &w);
        }
    }
    if (err != NS_OK) {
        return err;
    }
    return ns_encode_finish(&w, len);
}

ns_err_t ns_pde_pack(ns_map_t *map, ns_pde_t *pde, const ns_header_t *hdr, uint32_t tick_index,
                     uint32_t refresh_every_ticks, size_t budget_bytes, uint8_t *out, size_t cap,
                     size_t *len)
{
    ns_pde_policy_t pol;
    ns_pde_sent_t sent;
    pol.policy = NS_DISSEM_REFRESH;
    pol.refresh_every_ticks = refresh_every_ticks;
    pol.budget_bytes = budget_bytes;
    pol.answer_blocks_per_tick = 1;
    pol.entries_per_tick = 1;
    return ns_pde_pack_tick(map, pde, NULL, &pol, hdr, tick_index, out, cap, len, &sent);
}
