/* libFuzzer target: the receive path with digest entries (decision 0810), under the digest
 * policy. The input is split into frame bodies (u8 length prefix each); the fuzzer appends
 * the right CRC, so everything behind the CRC check is reached, and hands each to node A.
 * After every frame A ticks once and its frame goes to node B.
 * Invariants besides memory safety: a rejected frame leaves A byte-identical apart from its
 * rejection counter; an accepted one never lowers a tile's rank; the pending sets stay within
 * the tree and the map; A's own frames fit its budget and B accepts every one of them. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "ns_crc.h"
#include "ns_node.h"

#include "fuzz_ranks.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define TILES_X 5u
#define TILES_Y 4u
#define N_TILES (TILES_X * TILES_Y)

static ns_node_t node_a;
static ns_node_t node_b;
static uint64_t arena_a[NS_NODE_ARENA_BYTES(N_TILES) / 8u];
static uint64_t arena_b[NS_NODE_ARENA_BYTES(N_TILES) / 8u];
/* A snapshot of node_a: the struct (its pointers equal node_a's) and a copy of its arena. */
static ns_node_t before;
static uint64_t before_arena[NS_NODE_ARENA_BYTES(N_TILES) / 8u];

static void init(ns_node_t *n, uint8_t id, uint64_t *arena, size_t arena_bytes)
{
    ns_node_config_t cfg;
    if (ns_node_config_default(&cfg, id, TILES_X, TILES_Y) != NS_OK) {
        abort();
    }
    cfg.dissemination = NS_DISSEM_DIGEST;
    cfg.digest.imin_ticks = 1; /* the root fires often: entries go both ways */
    cfg.digest.imax_ticks = 4;
    cfg.digest.answer_blocks_per_tick = 2;
    cfg.digest.entries_per_tick = 6;
    if (ns_node_init(n, &cfg, arena, arena_bytes) != NS_OK) {
        abort();
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    uint8_t frame[256 + NS_CRC_BYTES];
    uint8_t tx[NS_CFG_MAX_FRAME_BYTES];
    uint16_t r0[N_TILES];
    uint16_t r1[N_TILES];
    size_t off = 0;
    init(&node_a, 1, arena_a, sizeof arena_a);
    init(&node_b, 2, arena_b, sizeof arena_b);
    while (off < size) {
        size_t len = data[off++];
        ns_pose_t pose = {0, 0, 0};
        size_t tx_len = 0;
        uint16_t crc = 0;
        ns_err_t got;
        uint32_t t;
        if (len > size - off) {
            len = size - off;
        }
        memcpy(frame, data + off, len);
        off += len;
        if (ns_crc16(frame, len, &crc) != NS_OK) {
            abort();
        }
        frame[len] = (uint8_t)(crc & 0xFFu);
        frame[len + 1u] = (uint8_t)(crc >> 8);
        fuzz_ranks(&node_a.map, r0);
        memcpy(&before, &node_a, sizeof before);
        memcpy(before_arena, arena_a, sizeof arena_a);
        got = ns_node_on_packet(&node_a, frame, len + NS_CRC_BYTES, 0);
        if (got == NS_ERR_ARG) {
            abort(); /* valid arguments: only the frame's own reasons */
        }
        if (got != NS_OK) {
            before.rejected[-(int)got]++;
            if (memcmp(&before, &node_a, sizeof before) != 0 ||
                memcmp(before_arena, arena_a, sizeof arena_a) != 0) {
                abort(); /* a rejected frame changed the node */
            }
        } else {
            fuzz_ranks(&node_a.map, r1);
            for (t = 0; t < N_TILES; t++) {
                if (r1[t] < r0[t]) {
                    abort(); /* merge lowered a version */
                }
            }
        }
        if (node_a.digest.n_pending_answers > N_TILES * 4u ||
            node_a.digest.n_pending_entries >
                node_a.digest.level_base[node_a.digest.root_level] + 1u) {
            abort(); /* the pending sets are bounded by the map and the tree */
        }
        if (ns_node_tick(&node_a, 0, &pose, NULL, 0, tx, sizeof tx, &tx_len) != NS_OK ||
            tx_len > node_a.cfg.budget_bytes) {
            abort();
        }
        if (ns_node_on_packet(&node_b, tx, tx_len, 0) != NS_OK) {
            abort(); /* a node's own frame is always valid */
        }
    }
    return 0;
}
