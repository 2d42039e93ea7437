#include "ns_internal.h"

/* Byte loops instead of memset/memcpy: the Xtensa size check links without a C library.
 * Plain loops (the compiler may vectorise them); the freestanding build passes
 * -fno-tree-loop-distribute-patterns so GCC does not turn them back into memset/memcpy calls,
 * and tools/size_check.py fails if any such call appears. */
void ns_mem_zero(void *dst, size_t n)
{
    uint8_t *d = (uint8_t *)dst;
    size_t i;
    for (i = 0; i < n; i++) {
        d[i] = 0u;
    }
}

void ns_mem_copy(void *dst, const void *src, size_t n)
{
    uint8_t *d = (uint8_t *)dst;
    const uint8_t *s = (const uint8_t *)src;
    size_t i;
    for (i = 0; i < n; i++) {
        d[i] = s[i];
    }
}
