/* libFuzzer target: decode-then-merge. The input is split into frames (u8 length prefix each)
 * applied in order to one node, so refinement, eviction and partial records compound.
 * Invariants besides memory safety: a rejected frame leaves the map byte-identical; an
 * accepted one never lowers any tile's rank; applying it a second time changes nothing
 * (idempotence); on_packet agrees with the decoder on the reason. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "ns_codec.h"
#include "ns_node.h"

#include "fuzz_ranks.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define TILES_X 5u
#define TILES_Y 4u

static ns_node_t node;
static uint64_t arena[NS_NODE_ARENA_BYTES(TILES_X * TILES_Y) / 8u];
/* A state snapshot: the struct (its pointers equal the live map's) and a copy of the arena
 * the pointers refer to. */
static ns_map_t before;
static uint64_t before_arena[NS_NODE_ARENA_BYTES(TILES_X * TILES_Y) / 8u];

/* p, a pointer into the live arena, moved to the same offset in the snapshot's. */
static const uint8_t *in_before(const void *p)
{
    return (const uint8_t *)before_arena + ((const uint8_t *)p - (const uint8_t *)arena);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    ns_node_config_t cfg;
    uint16_t r0[TILES_X * TILES_Y];
    uint16_t r1[TILES_X * TILES_Y];
    size_t off = 0;
    if (ns_node_config_default(&cfg, 7, TILES_X, TILES_Y) != NS_OK ||
        ns_node_init(&node, &cfg, arena, sizeof arena) != NS_OK) {
        abort();
    }
    while (off < size) {
        size_t len = data[off++];
        const uint8_t *frame = data + off;
        ns_err_t dec;
        ns_err_t got;
        uint32_t t;
        if (len > size - off) {
            len = size - off;
        }
        off += len;
        dec = ns_decode_check(frame, len, NULL);
        fuzz_ranks(&node.map, r0);
        memcpy(&before, &node.map, sizeof before);
        memcpy(before_arena, arena, sizeof arena);
        got = ns_node_on_packet(&node, frame, len, 0);
        if (dec != NS_OK && got != dec) {
            abort();
        }
        if (got != NS_OK) {
            if (dec == NS_OK && got != NS_ERR_RANGE) {
                abort(); /* only the map's own tile range can reject a decodable frame */
            }
            if (memcmp(&before, &node.map, sizeof before) != 0 ||
                memcmp(before_arena, arena, sizeof arena) != 0) {
                abort(); /* a rejected frame changed the state */
            }
            continue;
        }
        fuzz_ranks(&node.map, r1);
        for (t = 0; t < TILES_X * TILES_Y; t++) {
            if (r1[t] < r0[t]) {
                abort(); /* merge lowered a version */
            }
        }
        memcpy(&before, &node.map, sizeof before);
        memcpy(before_arena, arena, sizeof arena);
        if (ns_node_on_packet(&node, frame, len, 0) != NS_OK) {
            abort();
        }
        /* Masks are bookkeeping; the lattice state (cells, R, slots) must not move. */
        if (memcmp(in_before(node.map.coarse), node.map.coarse,
                   (size_t)node.map.n_tiles * NS_TILE_CELLS) != 0 ||
            memcmp(before.fine, node.map.fine, sizeof before.fine) != 0 ||
            memcmp(in_before(node.map.refined), node.map.refined,
                   (node.map.n_tiles + 7u) / 8u) != 0) {
            abort(); /* applying a frame twice is not idempotent */
        }
    }
    return 0;
}
