/* Helpers shared by the cmocka tests (cmocka needs these includes in this order). */
#ifndef NS_TEST_UTIL_H
#define NS_TEST_UTIL_H

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "ns_node.h"

/* Deterministic LCG (tests must not depend on a libc's rand). */
uint32_t nst_rand(uint32_t *state);

/* Random beams inside (and a little outside) a map of w x h fine cells. */
void nst_beams(uint32_t *state, ns_beam_t *beams, size_t n, int32_t w_fine, int32_t h_fine);

/* Two nodes' lattice states are equal: same R, same stored fine tiles, same coarse views. */
int nst_same_state(const ns_node_t *a, const ns_node_t *b);

/* A deep copy of *src into *dst and dst_arena (at least src's node arena bytes): dst's
 * per-tile pointers point into dst_arena, so later changes to src leave the copy alone. */
void nst_copy_node(ns_node_t *dst, uint64_t *dst_arena, const ns_node_t *src);

/* 1 when *a and *b hold the same bytes: the structs apart from their arena pointers, and the
 * arenas. */
int nst_same_bytes(const ns_node_t *a, const ns_node_t *b);

#endif /* NS_TEST_UTIL_H */
