/*
 * Shared definitions of the firmware core: fixed-width types, the result macro and the
 * compile-time checks of the packet limits. The core is freestanding C99 (plus _Static_assert,
 * which GCC and Clang accept in C99 mode): no malloc, no recursion. The protocol path (map,
 * ATOP, codec, merge, PDE, node, auth) and the Q16.16 BA-EKF and sensing use no floats and no
 * C library; the TFC controller alone uses doubles, with the project's own sin, cos, atan2
 * and hypot (ns_detmath.h) and libm's sqrt and fmod (exact or correctly rounded), to match
 * the Python reference bit for bit on every machine (decisions 0310, 0801).
 */
#ifndef NS_COMMON_H
#define NS_COMMON_H

#include <stddef.h>
#include <stdint.h>

#include "ns_spec.h"
#include "ns_config.h"

/* Every public function returns ns_err_t; ignoring it is a compile error with -Werror.
 * NS_ERR_ARG is the caller's misuse (a NULL pointer, an impossible size or index, a
 * configuration or input outside the documented range); the other codes are the wire's
 * reasons for rejecting a frame, NS_ERR_RANGE among them for a frame's field out of range
 * (docs/decisions/0809-c-units-and-misuse-errors.md). */
#if defined(__GNUC__) || defined(__clang__)
#define NS_CHECK_RESULT __attribute__((warn_unused_result))
#else
#define NS_CHECK_RESULT
#endif

/* Geometry derived from the spec. */
#define NS_TILE_SIDE NS_GEOMETRY_TILE_SIDE_CELLS                  /* 8 coarse cells */
#define NS_FINE_SIDE (NS_TILE_SIDE * NS_GEOMETRY_FINE_FACTOR)      /* 16 fine cells */
#define NS_TILE_CELLS (NS_TILE_SIDE * NS_TILE_SIDE)                /* 64 */
#define NS_FINE_CELLS (NS_FINE_SIDE * NS_FINE_SIDE)                /* 256 */
#define NS_NO_SLOT 0xFFu
/* A record with every cell covered, as a coverage mask. */
#define NS_MASK_ALL UINT64_C(0xFFFFFFFFFFFFFFFF)
/* Largest body: MAJ with all 64 cells exceptions is 73 bytes, FULL 64, RLE 1 + 2*32 + 63. */
#define NS_MAX_BODY_BYTES 128

_Static_assert(NS_BLOCK_CELLS == NS_TILE_CELLS, "a record body describes one 64-cell block");
_Static_assert(NS_GEOMETRY_FINE_FACTOR == 2, "the cell mapping below assumes 2x refinement");
_Static_assert(NS_GEOMETRY_COUNTER_BITS == 4 && NS_GEOMETRY_COUNTER_MAX == 15,
               "a cell is two 4-bit counters in one byte");
_Static_assert(NS_HEADER_BYTES + NS_RECORD_HEADER_BYTES + NS_BLOCK_CELLS + NS_CRC_BYTES <=
                   NS_LIMITS_BUDGET_MIN_BYTES,
               "header + one FULL record + CRC must fit the smallest budget");
_Static_assert(NS_LIMITS_MAX_FRAME_BYTES <= 0xFFFF, "frame offsets are u16");
_Static_assert(NS_LIMITS_MAX_RECORDS <= 255, "record_count is u8");
_Static_assert(NS_VERSION_MAX_VALUE ==
                   NS_FINE_CELLS * 2 * NS_GEOMETRY_COUNTER_MAX + NS_VERSION_REFINE_RANK_BONUS,
               "max version is the rank of a saturated fine tile");
_Static_assert(NS_VERSION_MAX_VALUE <= 0xFFFF, "versions are u16 and never wrap");

#endif /* NS_COMMON_H */
