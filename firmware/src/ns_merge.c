#include "ns_merge.h"

#include "ns_map_internal.h"

/* Eight cells as one word, byte k = p[k] (one load where the target allows it). */
static inline uint64_t load8(const uint8_t *p)
{
    return (uint64_t)p[0] | ((uint64_t)p[1] << 8) | ((uint64_t)p[2] << 16) |
           ((uint64_t)p[3] << 24) | ((uint64_t)p[4] << 32) | ((uint64_t)p[5] << 40) |
           ((uint64_t)p[6] << 48) | ((uint64_t)p[7] << 56);
}

/* 1 when every nibble of the eight cells src is at most dst's: then joining any of them into
 * dst (the join is the nibble-wise max) changes nothing. Per byte lane, (d | 16) - s lies in
 * 1..31 (no borrow leaves the lane) and is >= 16 exactly when d >= s. Uncarried cells read 0
 * (ns_record_t), and one that does not can only fail the test, never pass it: a row that
 * passes is skipped whole, exactly (decision 0992; most records a robot hears carry cells it
 * holds already). */
static inline int joins_nothing(uint64_t dst, uint64_t src)
{
    const uint64_t lo = 0x0F0F0F0F0F0F0F0Fu;
    const uint64_t b4 = 0x1010101010101010u;
    uint64_t l = (((dst & lo) | b4) - (src & lo)) & b4;
    uint64_t h = ((((dst >> 4) & lo) | b4) - ((src >> 4) & lo)) & b4;
    return (l & h) == b4;
}

/* Join the carried cells of a coarse record into tile t, stored coarse: the cells are
 * written directly and the bookkeeping settled once for the block (nsi_settle_coarse). */
static void join_into_coarse(ns_map_t *m, uint32_t t, const uint8_t *src, uint64_t cover)
{
    uint8_t *cells = m->coarse[t];
    uint64_t changed = 0u;
    unsigned d_rank = 0u;
    unsigned d_class = 0u;
    unsigned i;
    for (i = 0; i < NS_BLOCK_CELLS; i++) {
        uint8_t v;
        uint8_t nv;
        if ((i & 7u) == 0u) {
            unsigned bits = (unsigned)(cover >> i) & 0xFFu;
            if (bits == 0u || joins_nothing(load8(cells + i), load8(src + i))) {
                i += 7u; /* nothing of these eight cells changes */
                continue;
            }
        }
        if (((cover >> i) & 1u) == 0u) {
            continue;
        }
        v = cells[i];
        nv = ns_cell_join(v, src[i]);
        if (nv != v) {
            cells[i] = nv;
            d_rank += ns_cell_rank(nv) - ns_cell_rank(v); /* a join never lowers a nibble */
            d_class |= (unsigned)(nsi_cell_class(nv) != nsi_cell_class(v));
            changed |= (uint64_t)1u << i;
        }
    }
    nsi_settle_coarse(m, t, changed, d_rank, d_class);
}

/* Join the carried cells of a fine record (quadrant q) into tile t, stored in slot s: what
 * nsi_set_fine does per cell, with the fine and coarse writes made directly and the
 * bookkeeping (sums, nonbottom, edge staleness, the quadrant's mask and dirty_since) settled
 * once for the block. Block cell i is bit i of the quadrant's change mask. */
static void join_into_fine(ns_map_t *m, uint32_t t, unsigned s, unsigned q, const uint8_t *src,
                           uint64_t cover)
{
    uint8_t *fine = m->fine[s];
    uint8_t *coarse = m->coarse[t];
    uint64_t changed = 0u;
    unsigned d_fsum = 0u;
    unsigned d_csum = 0u;
    unsigned d_class = 0u;
    unsigned i;
    for (i = 0; i < NS_BLOCK_CELLS; i++) {
        unsigned fi;
        uint8_t v;
        uint8_t nv;
        if ((i & 7u) == 0u) {
            /* Block cells i .. i + 7 are one row of the quadrant: consecutive fine cells. */
            unsigned bits = (unsigned)(cover >> i) & 0xFFu;
            if (bits == 0u || joins_nothing(load8(fine + nsi_fine_index(q, i)), load8(src + i))) {
                i += 7u;
                continue;
            }
        }
        if (((cover >> i) & 1u) == 0u) {
            continue;
        }
        fi = nsi_fine_index(q, i);
        v = fine[fi];
        nv = ns_cell_join(v, src[i]);
        if (nv != v) {
            unsigned ci = ((fi >> 4) >> 1) * 8u + ((fi & 15u) >> 1);
            uint8_t c_old = coarse[ci];
            uint8_t c_new = ns_cell_join(c_old, nv); /* the coarse view stays down(fine) */
            fine[fi] = nv;
            d_fsum += ns_cell_rank(nv) - ns_cell_rank(v);
            if (c_new != c_old) {
                coarse[ci] = c_new;
                d_csum += ns_cell_rank(c_new) - ns_cell_rank(c_old);
                d_class |= (unsigned)(nsi_cell_class(c_new) != nsi_cell_class(c_old));
            }
            changed |= (uint64_t)1u << i;
        }
    }
    if (changed == 0u) {
        return;
    }
    m->fsum[s] = (uint16_t)(m->fsum[s] + d_fsum);
    m->csum[t] = (uint16_t)(m->csum[t] + d_csum);
    nsi_bit_set(m->nonbottom, t);
    nsi_note_write(m, t);
    if (d_csum != 0u) { /* a coarse cell rose (a rise raises its rank): the view changed */
        nsi_note_changed(m, t);
    }
    if (d_class != 0u) {
        nsi_bit_set(m->edge_stale, t);
    }
    if (m->mask_fine[s][q] == 0u) {
        m->since_fine[s][q] = m->now_tick;
        nsi_bit_set(m->dirty, t);
    }
    m->mask_fine[s][q] |= changed;
}

static void join_coarse_block(ns_map_t *m, uint32_t t, const ns_record_t *rec)
{
    unsigned s = m->tile_slot[t];
    unsigned i;
    if (s == NS_NO_SLOT) {
        join_into_coarse(m, t, rec->cells, rec->cover);
        return;
    }
    for (i = 0; i < NS_BLOCK_CELLS; i++) {
        /* A coarse cell joined into a stored tile goes into its four fine cells. */
        unsigned f = nsi_fine_of_coarse(i);
        if (((rec->cover >> i) & 1u) == 0u) {
            continue;
        }
        nsi_set_fine(m, s, f, ns_cell_join(m->fine[s][f], rec->cells[i]));
        nsi_set_fine(m, s, f + 1u, ns_cell_join(m->fine[s][f + 1u], rec->cells[i]));
        nsi_set_fine(m, s, f + NS_FINE_SIDE,
                     ns_cell_join(m->fine[s][f + NS_FINE_SIDE], rec->cells[i]));
        nsi_set_fine(m, s, f + NS_FINE_SIDE + 1u,
                     ns_cell_join(m->fine[s][f + NS_FINE_SIDE + 1u], rec->cells[i]));
    }
}

static void join_fine_block(ns_map_t *m, uint32_t t, const ns_record_t *rec)
{
    unsigned s = m->tile_slot[t];
    unsigned q = rec->quadrant;
    unsigned i;
    if (s != NS_NO_SLOT) {
        join_into_fine(m, t, s, q, rec->cells, rec->cover);
        return;
    }
    /* Not stored here: down() of the carried fine cells joins the 4 x 4 coarse cells the
     * quadrant covers. Only carried cells count (an RLE record may carry a few). */
    for (i = 0; i < 16u; i++) {
        unsigned lx = i & 3u;
        unsigned ly = i >> 2;
        unsigned cx = (q & 1u) * 4u + lx;
        unsigned cy = (q >> 1) * 4u + ly;
        unsigned b = (ly * 2u) * 8u + lx * 2u; /* block index of the top-left fine cell */
        static const unsigned off[4] = {0u, 1u, 8u, 9u};
        unsigned k;
        int any = 0;
        uint8_t d = 0;
        for (k = 0; k < 4u; k++) {
            if (((rec->cover >> (b + off[k])) & 1u) != 0u) {
                d = ns_cell_join(d, rec->cells[b + off[k]]);
                any = 1;
            }
        }
        if (any) {
            unsigned ci = cy * 8u + cx;
            nsi_set_coarse(m, t, ci, ns_cell_join(m->coarse[t][ci], d));
        }
    }
}

ns_err_t ns_merge_record(ns_map_t *map, const ns_record_t *rec)
{
    uint32_t t;
    if (map == NULL || rec == NULL) {
        return NS_ERR_ARG;
    }
    if (rec->tile_id >= map->n_tiles || rec->quadrant > 3u) {
        return NS_ERR_RANGE; /* the record's fields, as a frame carried them */
    }
    t = rec->tile_id;
    /* R is part of the lattice (a union): a record from a sender that holds the tile refined
     * puts it into R here too, before its cells are joined. */
    if ((rec->refined || rec->fine) && !nsi_in_r(map, t)) {
        if (ns_map_refine(map, t) != NS_OK) {
            return NS_ERR_ARG;
        }
    }
    if (rec->fine) {
        join_fine_block(map, t, rec);
    } else {
        join_coarse_block(map, t, rec);
    }
    return NS_OK;
}

/* The digest tree's fan-out as a shift (decision 0810 fixes it at 16). */
#define DIGEST_FANOUT_BITS 4u
_Static_assert(NS_DIGEST_FANOUT == 1 << DIGEST_FANOUT_BITS, "fan-out is 2^DIGEST_FANOUT_BITS");

ns_err_t ns_merge_frame(ns_map_t *map, const uint8_t *buf, size_t len, ns_header_t *hdr)
{
    ns_header_t h;
    ns_reader_t rd;
    ns_record_t rec;
    ns_err_t err;
    uint32_t tile_end = 0u;
    int out_of_map;
    if (map == NULL) {
        return NS_ERR_ARG;
    }
    /* Pass 1 validates everything, pass 2 applies: a rejected frame changes nothing.
     * Decoder errors come first (in wire order), the map's own tile range after them: the
     * same order as decoding the packet and then checking it against the map. */
    err = ns_decode_walk(buf, len, &h, &rd, &rec, &tile_end);
    if (err != NS_OK) {
        return err;
    }
    out_of_map = tile_end > map->n_tiles;
    if (!out_of_map && rd.digest_count > 0u) {
        /* A digest entry outside this map's tree is refused like a tile outside the map
         * (decision 0810): a level above the root R, or an index at or past the level's
         * ceil(n / 16^L) nodes. */
        unsigned i;
        unsigned root = 1;
        uint32_t span = NS_DIGEST_FANOUT;
        while (span < map->n_tiles) {
            root++;
            span *= NS_DIGEST_FANOUT;
        }
        for (i = 0; i < rd.digest_count && !out_of_map; i++) {
            ns_digest_entry_t e;
            err = ns_decode_digest_entry(&rd, i, &e);
            if (err != NS_OK) {
                return err;
            }
            /* index < ceil(n / 16^L)  <=>  index * 16^L < n; a shift, as the core has no
             * division helper on the target (16^L * index <= 2^28 below level 4, and level 4
             * only has index 0). */
            if (e.level > root ||
                ((uint32_t)e.index << (DIGEST_FANOUT_BITS * e.level)) >= map->n_tiles) {
                out_of_map = 1;
            }
        }
    }
    if (out_of_map) {
        return NS_ERR_RANGE;
    }
    /* Pass 2 re-walks the records of the frame just validated; header and CRC are known
     * good, so the cursor is set up directly instead of computing the CRC again. */
    rd.buf = buf;
    rd.pos = NS_HEADER_BYTES;
    rd.end = len - NS_CRC_BYTES;
    rd.left = h.record_count;
    rd.trusted = 1; /* pass 1 made every check; pass 2 only extracts */
    while (err == NS_OK && rd.left > 0u) {
        err = ns_decode_next(&rd, &rec);
        if (err == NS_OK) {
            err = ns_merge_record(map, &rec);
        }
    }
    if (err == NS_OK && hdr != NULL) {
        ns_mem_copy(hdr, &h, sizeof h); /* no struct copy: it can become a memcpy call */
    }
    return err;
}
