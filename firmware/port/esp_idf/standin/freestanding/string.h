/*
 * For the Xtensa size build only (tools/size_check.py): the lx106 toolchain there ships no C
 * library, and the port calls these two of newlib's (ESP-IDF links newlib). Prototypes of the
 * C standard; their code is the C library's and is not counted in the image.
 */
#ifndef NS_STANDIN_STRING_H
#define NS_STANDIN_STRING_H

#include <stddef.h>

void *memcpy(void *dest, const void *src, size_t n);
void *memset(void *s, int c, size_t n);

#endif
