/* Helpers shared by the core's modules; not part of the public API. */
#ifndef NS_INTERNAL_H
#define NS_INTERNAL_H

#include "ns_common.h"

/* The core runs without a C library, so it brings its own byte loops (ns_mem.c). */
void ns_mem_zero(void *dst, size_t n);
void ns_mem_copy(void *dst, const void *src, size_t n);

static inline unsigned ns_popcount64(uint64_t v)
{
    unsigned n = 0;
    while (v != 0u) {
        v &= v - 1u;
        n++;
    }
    return n;
}

/* a % b by shift-and-subtract (b > 0): the lx106 libgcc has no __umodsi3 and the core
 * links without the ROM, so no '%' or '/' by a variable appears in it. */
static inline uint32_t ns_umod32(uint32_t a, uint32_t b)
{
    uint32_t r = 0;
    int i;
    for (i = 31; i >= 0; i--) {
        r = (r << 1) | ((a >> i) & 1u);
        if (r >= b) {
            r -= b;
        }
    }
    return r;
}

static inline unsigned ns_cell_occ(uint8_t c) { return (unsigned)(c >> 4); }
static inline unsigned ns_cell_free(uint8_t c) { return (unsigned)(c & 0x0Fu); }
static inline unsigned ns_cell_rank(uint8_t c) { return (unsigned)(c >> 4) + (unsigned)(c & 0x0Fu); }

/* Nibble-wise max: the lattice join of two cells. */
static inline uint8_t ns_cell_join(uint8_t a, uint8_t b)
{
    unsigned hi = (a & 0xF0u) > (b & 0xF0u) ? (a & 0xF0u) : (b & 0xF0u);
    unsigned lo = (a & 0x0Fu) > (b & 0x0Fu) ? (a & 0x0Fu) : (b & 0x0Fu);
    return (uint8_t)(hi | lo);
}

static inline uint16_t ns_get_u16(const uint8_t *p)
{
    return (uint16_t)((unsigned)p[0] | ((unsigned)p[1] << 8));
}

static inline void ns_put_u16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)(v >> 8);
}

/* Majority of a block (most frequent value, ties: smallest) and the count of other cells. */
void ns_block_majority(const uint8_t *cells, uint8_t *majority, unsigned *exceptions);

#endif /* NS_INTERNAL_H */
