#include "ns_merge.h"

#include "ns_map_internal.h"

static void join_coarse_block(ns_map_t *m, uint32_t t, const ns_record_t *rec)
{
    unsigned s = m->tile_slot[t];
    unsigned i;
    for (i = 0; i < NS_BLOCK_CELLS; i++) {
        if (((rec->cover >> i) & 1u) == 0u) {
            continue;
        }
        if (s == NS_NO_SLOT) {
            nsi_set_coarse(m, t, i, ns_cell_join(m->coarse[t][i], rec->cells[i]));
        } else {
            /* A coarse cell joined into a stored tile goes into its four fine cells. */
            unsigned f = nsi_fine_of_coarse(i);
            nsi_set_fine(m, s, f, ns_cell_join(m->fine[s][f], rec->cells[i]));
            nsi_set_fine(m, s, f + 1u, ns_cell_join(m->fine[s][f + 1u], rec->cells[i]));
            nsi_set_fine(m, s, f + NS_FINE_SIDE,
                         ns_cell_join(m->fine[s][f + NS_FINE_SIDE], rec->cells[i]));
            nsi_set_fine(m, s, f + NS_FINE_SIDE + 1u,
                         ns_cell_join(m->fine[s][f + NS_FINE_SIDE + 1u], rec->cells[i]));
        }
    }
}

static void join_fine_block(ns_map_t *m, uint32_t t, const ns_record_t *rec)
{
    unsigned s = m->tile_slot[t];
    unsigned q = rec->quadrant;
    unsigned i;
    if (s != NS_NO_SLOT) {
        for (i = 0; i < NS_BLOCK_CELLS; i++) {
            if (((rec->cover >> i) & 1u) != 0u) {
                unsigned fi = nsi_fine_index(q, i);
                nsi_set_fine(m, s, fi, ns_cell_join(m->fine[s][fi], rec->cells[i]));
            }
        }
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
    if (map == NULL || rec == NULL || rec->tile_id >= map->n_tiles || rec->quadrant > 3u) {
        return NS_ERR_RANGE;
    }
    t = rec->tile_id;
    /* R is part of the lattice (a union): a record from a sender that holds the tile refined
     * puts it into R here too, before its cells are joined. */
    if ((rec->refined || rec->fine) && !nsi_in_r(map, t)) {
        if (ns_map_refine(map, t) != NS_OK) {
            return NS_ERR_RANGE;
        }
    }
    if (rec->fine) {
        join_fine_block(map, t, rec);
    } else {
        join_coarse_block(map, t, rec);
    }
    return NS_OK;
}

ns_err_t ns_merge_frame(ns_map_t *map, const uint8_t *buf, size_t len, ns_header_t *hdr)
{
    ns_header_t h;
    ns_reader_t rd;
    ns_record_t rec;
    ns_err_t err;
    int out_of_map = 0;
    if (map == NULL) {
        return NS_ERR_RANGE;
    }
    /* Pass 1 validates everything, pass 2 applies: a rejected frame changes nothing. */
    err = ns_decode_open(buf, len, &h, &rd);
    if (err != NS_OK) {
        return err;
    }
    /* Decoder errors come first (in wire order), the map's own tile range after them: the
     * same order as decoding the packet and then checking it against the map. */
    while (rd.left > 0u) {
        err = ns_decode_next(&rd, &rec);
        if (err != NS_OK) {
            return err;
        }
        if (rec.tile_id >= map->n_tiles) {
            out_of_map = 1;
        }
    }
    err = ns_decode_close(&rd);
    if (err != NS_OK) {
        return err;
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
