#include "ns_internal.h"

/* Byte loops instead of memset/memcpy: the Xtensa size check links without a C library.
 * volatile keeps GCC from turning the loops back into calls to memset/memcpy. */
void ns_mem_zero(void *dst, size_t n)
{
    volatile uint8_t *d = (volatile uint8_t *)dst;
    size_t i;
    for (i = 0; i < n; i++) {
        d[i] = 0u;
    }
}

void ns_mem_copy(void *dst, const void *src, size_t n)
{
    volatile uint8_t *d = (volatile uint8_t *)dst;
    const uint8_t *s = (const uint8_t *)src;
    size_t i;
    for (i = 0; i < n; i++) {
        d[i] = s[i];
    }
}
