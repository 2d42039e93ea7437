/* Cell-level operations on ns_map_t shared by the mapper, the merge and the packer. Callers
 * have already checked every index, so these do not check again. */
#ifndef NS_MAP_INTERNAL_H
#define NS_MAP_INTERNAL_H

#include "ns_internal.h"
#include "ns_map.h"

static inline int nsi_nonbottom(const ns_map_t *m, uint32_t t)
{
    return (m->nonbottom[t >> 3] >> (t & 7u)) & 1u;
}

static inline int nsi_in_r(const ns_map_t *m, uint32_t t)
{
    return (m->refined[t >> 3] >> (t & 7u)) & 1u;
}

/* The tile's rank (ns_map_rank without its checks; tile < n_tiles): O(1) from the sums. */
static inline uint16_t nsi_rank(const ns_map_t *m, uint32_t t)
{
    unsigned slot = m->tile_slot[t];
    if (slot != NS_NO_SLOT) {
        return (uint16_t)(m->fsum[slot] + NS_VERSION_REFINE_RANK_BONUS);
    }
    if (nsi_in_r(m, t)) {
        return (uint16_t)(4u * m->csum[t] + NS_VERSION_REFINE_RANK_BONUS);
    }
    return m->csum[t];
}

/* Fine index (0..255) of a block cell of quadrant q. */
static inline unsigned nsi_fine_index(unsigned q, unsigned i)
{
    return ((q >> 1) * 8u + (i >> 3)) * NS_FINE_SIDE + (q & 1u) * 8u + (i & 7u);
}

/* 0 unknown, 1 occupied (occ >= occupied_min_occ and occ >= free), 2 free. */
static inline unsigned nsi_cell_class(uint8_t c)
{
    unsigned occ = (unsigned)(c >> 4);
    if (c == 0u) {
        return 0u;
    }
    return (occ >= NS_ATOP_OCCUPIED_MIN_OCC && occ >= (unsigned)(c & 0x0Fu)) ? 1u : 2u;
}

static inline void nsi_bit_set(uint8_t *bits, uint32_t t)
{
    bits[t >> 3] = (uint8_t)(bits[t >> 3] | (1u << (t & 7u)));
}

/* Note that tile t's coarse view rose (the changed set of decision 0910): once per tile
 * until the set is taken. Every writer of a coarse cell calls it when the cell changed. */
static inline void nsi_note_changed(ns_map_t *m, uint32_t t)
{
#if NS_CFG_CHANGED_SET
    if (((m->changed[t >> 3] >> (t & 7u)) & 1u) == 0u) {
        nsi_bit_set(m->changed, t);
        m->changed_list[m->n_changed++] = (uint16_t)t;
    }
#else
    (void)m; /* no changed set in this build */
    (void)t;
#endif
}

/* Note that tile t's rank, R bit or stored bit may have moved, for the digest's next refresh
 * (decision 0992): every writer of a cell, and ns_map_refine, calls it. */
static inline void nsi_note_write(ns_map_t *m, uint32_t t)
{
#if NS_CFG_TILE_HASH_CACHE
    nsi_bit_set(m->hash_stale, t >> 4); /* 4: NS_DIGEST_FANOUT_BITS (asserted in ns_digest.c) */
#else
    (void)m; /* no stale set in this build */
    (void)t;
#endif
}

/* Write a coarse cell of a tile stored coarse (v >= the old value), recording the change. */
static inline void nsi_set_coarse(ns_map_t *m, uint32_t t, unsigned i, uint8_t v)
{
    uint8_t old = m->coarse[t][i];
    if (old != v) {
        m->coarse[t][i] = v;
        m->csum[t] = (uint16_t)(m->csum[t] + ns_cell_rank(v) - ns_cell_rank(old));
        nsi_bit_set(m->nonbottom, t);
        nsi_note_changed(m, t);
        nsi_note_write(m, t);
        if (nsi_cell_class(v) != nsi_cell_class(old)) {
            nsi_bit_set(m->edge_stale, t); /* edge(t) depends on the classes only */
        }
        if (m->mask_coarse[t] == 0u) {
            m->since_coarse[t] = m->now_tick;
            nsi_bit_set(m->dirty, t);
        }
        m->mask_coarse[t] |= (uint64_t)1u << i;
    }
}

/* The bookkeeping of nsi_set_coarse for several cells of tile t (stored coarse) at once,
 * for a caller that wrote them directly: `changed` holds the cells whose value changed,
 * d_rank the sum of their rank increases, class_changed is non-zero when one of them changed
 * class. Called once after the writes, it leaves the map exactly as the per-cell calls do:
 * the sum and the bit sets commute, and dirty_since is now_tick whichever cell comes first
 * (nothing may read the bookkeeping, or change now_tick, between the writes and this). */
static inline void nsi_settle_coarse(ns_map_t *m, uint32_t t, uint64_t changed, unsigned d_rank,
                                     unsigned class_changed)
{
    if (changed == 0u) {
        return;
    }
    m->csum[t] = (uint16_t)(m->csum[t] + d_rank);
    nsi_bit_set(m->nonbottom, t);
    nsi_note_changed(m, t);
    nsi_note_write(m, t);
    if (class_changed != 0u) {
        nsi_bit_set(m->edge_stale, t);
    }
    if (m->mask_coarse[t] == 0u) {
        m->since_coarse[t] = m->now_tick;
        nsi_bit_set(m->dirty, t);
    }
    m->mask_coarse[t] |= changed;
}

/* Write fine cell fi (0..255, row-major) of slot s (v >= the old value), recording the change
 * in its quadrant's mask and keeping the coarse view equal to down(fine). */
static inline void nsi_set_fine(ns_map_t *m, unsigned s, unsigned fi, uint8_t v)
{
    uint8_t old = m->fine[s][fi];
    if (old != v) {
        uint32_t t = m->slot_tile[s];
        unsigned fx = fi & 15u;
        unsigned fy = fi >> 4;
        unsigned q = (fy >> 3) * 2u + (fx >> 3);
        unsigned bit = (fy & 7u) * 8u + (fx & 7u);
        unsigned ci = (fy >> 1) * 8u + (fx >> 1);
        uint8_t c_old = m->coarse[t][ci];
        uint8_t c_new = ns_cell_join(c_old, v);
        m->fine[s][fi] = v;
        m->fsum[s] = (uint16_t)(m->fsum[s] + ns_cell_rank(v) - ns_cell_rank(old));
        m->coarse[t][ci] = c_new;
        m->csum[t] = (uint16_t)(m->csum[t] + ns_cell_rank(c_new) - ns_cell_rank(c_old));
        nsi_bit_set(m->nonbottom, t);
        nsi_note_write(m, t);
        if (c_new != c_old) {
            nsi_note_changed(m, t);
        }
        if (nsi_cell_class(c_new) != nsi_cell_class(c_old)) {
            nsi_bit_set(m->edge_stale, t); /* edge(t) reads the coarse view's classes */
        }
        if (m->mask_fine[s][q] == 0u) {
            m->since_fine[s][q] = m->now_tick;
            nsi_bit_set(m->dirty, t);
        }
        m->mask_fine[s][q] |= (uint64_t)1u << bit;
    }
}

/* Fine index of the top-left fine cell under coarse cell i of a tile. */
static inline unsigned nsi_fine_of_coarse(unsigned i)
{
    return (i >> 3) * 2u * NS_FINE_SIDE + (i & 7u) * 2u;
}

/* down(): nibble-wise max of the four fine cells under coarse cell i. */
static inline uint8_t nsi_down(const uint8_t *fine, unsigned i)
{
    unsigned f = nsi_fine_of_coarse(i);
    uint8_t a = ns_cell_join(fine[f], fine[f + 1u]);
    uint8_t b = ns_cell_join(fine[f + NS_FINE_SIDE], fine[f + NS_FINE_SIDE + 1u]);
    return ns_cell_join(a, b);
}

#endif /* NS_MAP_INTERNAL_H */
