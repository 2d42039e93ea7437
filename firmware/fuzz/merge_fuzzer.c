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
static ns_map_t before;

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    ns_node_config_t cfg;
    uint16_t r0[TILES_X * TILES_Y];
    uint16_t r1[TILES_X * TILES_Y];
    size_t off = 0;
    if (ns_node_config_default(&cfg, 7, TILES_X, TILES_Y) != NS_OK ||
        ns_node_init(&node, &cfg) != NS_OK) {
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
        got = ns_node_on_packet(&node, frame, len, 0);
        if (dec != NS_OK && got != dec) {
            abort();
        }
        if (got != NS_OK) {
            if (dec == NS_OK && got != NS_ERR_RANGE) {
                abort(); /* only the map's own tile range can reject a decodable frame */
            }
            if (memcmp(&before, &node.map, sizeof before) != 0) {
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
        if (ns_node_on_packet(&node, frame, len, 0) != NS_OK) {
            abort();
        }
        /* Masks are bookkeeping; the lattice state (cells, R, slots) must not move. */
        if (memcmp(before.coarse, node.map.coarse, sizeof before.coarse) != 0 ||
            memcmp(before.fine, node.map.fine, sizeof before.fine) != 0 ||
            memcmp(before.refined, node.map.refined, sizeof before.refined) != 0) {
            abort(); /* applying a frame twice is not idempotent */
        }
    }
    return 0;
}
