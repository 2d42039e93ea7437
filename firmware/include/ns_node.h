/*
 * The per-robot protocol node, the C twin of netsim_protocol.node.Node: map + mapper + PDE packer +
 * SCC merge. Sans-IO: time, pose, beams and received frames come in as arguments, the frame
 * to send goes out into a caller buffer. The node is a caller-provided struct plus a
 * caller-provided arena for its per-tile arrays, ns_node_arena_bytes(tiles_x, tiles_y) bytes
 * (static and sized by NS_CFG_MAX_TILES in the firmware port, NS_NODE_STATIC_ARENA_WORDS; sized
 * by the run's map for each robot in the simulator: decision 0885); nothing is allocated.
 */
#ifndef NS_NODE_H
#define NS_NODE_H

#include "ns_atop.h"
#include "ns_codec.h"
#include "ns_map.h"
#include "ns_pde.h"

/* Rejection counters are indexed by -ns_err_t (1 .. NS_REJECT_SLOTS-1); room for the spec's
 * error table to grow (codes the core never returns stay 0). */
#define NS_REJECT_SLOTS 16

typedef struct {
    uint16_t robot_id;             /* 0..NS_SENDER_ID_MAX (65534) */
    uint16_t tiles_x;              /* map size in tiles; tiles_x * tiles_y <= NS_CFG_MAX_TILES */
    uint16_t tiles_y;
    uint16_t budget_bytes;         /* budget_min_bytes .. NS_CFG_MAX_FRAME_BYTES */
    uint8_t mapper;                /* ns_mapper_kind_t */
    uint16_t refresh_every_ticks;  /* 1..65535: a refresh record every N-th tick */
    uint8_t dissemination;         /* NS_DISSEM_PAPER / _REFRESH / _DIGEST (ns_pde.h) */
    ns_digest_config_t digest;     /* the digest policy's parameters (read under digest only) */
} ns_node_config_t;

/* Pose carried in the header: centimetres and 1/256 turn. */
typedef struct {
    int32_t x_cm; /* -32768 .. 32767 */
    int32_t y_cm;
    int32_t heading; /* 0 .. 255 */
} ns_pose_t;

typedef struct {
    ns_node_config_t cfg;
    uint32_t tick_index; /* ticks completed; also the dirty_since of merges between ticks */
    uint16_t seq;        /* of the next frame */
    uint32_t rejected[NS_REJECT_SLOTS];
    uint8_t observing;   /* 1: ticks write beams into the map; 0: settle phase (ns_node_set_observing) */
    /* Observer counters (netsim_protocol.node.Node's of the same names). */
    uint32_t digest_entries_sent;     /* digest entries put into frames */
    uint32_t digest_entries_received; /* digest entries in frames accepted */
    uint32_t answer_records_sent;     /* full-block answers to digests put into frames */
    ns_pde_t pde;
    /* The hash tree, Trickle timer and pending sets. Every policy holds the tree's shape (an
     * entry outside it refuses the frame); only digest hashes and answers. */
    ns_digest_t digest;
    ns_mapper_t mapper;
    ns_map_t map; /* its arena is the start of the node's; the mapper's follows */
} ns_node_t;

/* Bytes of the arena of a node of n tiles (a constant expression, for static arenas): the
 * map's, then the mapper's. */
#define NS_NODE_ARENA_BYTES(n) (NS_MAP_ARENA_BYTES(n) + NS_MAPPER_ARENA_BYTES(n))

/* uint64_t words of a static arena that holds any map the build allows (NS_CFG_MAX_TILES):
 * `static uint64_t arena[NS_NODE_STATIC_ARENA_WORDS];` beside a static ns_node_t. */
#define NS_NODE_STATIC_ARENA_WORDS (NS_NODE_ARENA_BYTES(NS_CFG_MAX_TILES) / 8u)

/* Bytes of arena ns_node_init needs for a map of tiles_x * tiles_y tiles; 0 when a side is 0
 * or the product exceeds NS_CFG_MAX_TILES. */
size_t ns_node_arena_bytes(uint16_t tiles_x, uint16_t tiles_y);

/* Fill *cfg with the defaults of netsim_protocol.node.NodeConfig for this robot and map. */
NS_CHECK_RESULT ns_err_t ns_node_config_default(ns_node_config_t *cfg, uint16_t robot_id,
                                       uint16_t tiles_x, uint16_t tiles_y);

/*
 * Reset *node (caller-owned, sizeof(ns_node_t) bytes) to an empty map with config *cfg
 * (copied), its per-tile arrays in arena[0 .. arena_bytes-1] (caller-owned, at least
 * ns_node_arena_bytes(cfg->tiles_x, cfg->tiles_y) bytes, kept alive and used by no other node
 * while this one is). NS_ERR_ARG names no field, so check: a NULL or short arena, robot_id <=
 * 65534, 1 <= tiles and
 * tiles_x * tiles_y <= NS_CFG_MAX_TILES, budget in range, mapper known, dissemination known,
 * and under digest the digest parameters in range (ns_digest_config_check, and
 * entries_per_tick <= NS_CFG_DIGEST_MAX_ENTRIES; other policies ignore them and keep only the
 * tree's shape, to refuse entries outside it).
 */
NS_CHECK_RESULT ns_err_t ns_node_init(ns_node_t *node, const ns_node_config_t *cfg,
                                      uint64_t *arena, size_t arena_bytes);

/*
 * One 20 Hz tick: apply beams[0 .. n_beams-1] (read only; NULL allowed when n_beams == 0,
 * n_beams <= NS_CFG_MAX_BEAMS), run the refinement trigger, and write exactly one frame of at
 * most budget_bytes into out[0 .. cap-1] (caller-owned; cap >= budget_bytes), *out_len its
 * length. now_ms is accepted for API symmetry; the core keeps no clock.
 * NS_ERR_ARG for NULL, a pose outside the header's fields or a bad beam (nothing changes);
 * NS_ERR_SHORT for cap < budget_bytes (nothing changes).
 */
NS_CHECK_RESULT ns_err_t ns_node_tick(ns_node_t *node, uint32_t now_ms, const ns_pose_t *pose,
                             const ns_beam_t *beams, size_t n_beams, uint8_t *out, size_t cap,
                             size_t *out_len);

/*
 * Switch the mapper write of ns_node_tick on (observing != 0, the default after ns_node_init)
 * or off (the settle phase: beams are ignored, the tick still packs and sends a frame, and
 * received frames are still merged). NS_ERR_ARG for a NULL node.
 */
NS_CHECK_RESULT ns_err_t ns_node_set_observing(ns_node_t *node, uint8_t observing);

/*
 * What changed (decision 0910; only when NS_CFG_CHANGED_SET is 1, as in the simulator's
 * binding and the host builds): ns_node_take_changed takes the node's changed set, the tiles
 * whose coarse view rose since the last take (own ticks and merged frames alike), ascending,
 * at most cap of them into out[0 .. *n-1] (ns_map_take_changed); ns_node_coarse_views copies
 * the coarse views of tiles[0 .. n-1] (64 bytes each, tile-major, down(fine) for a stored
 * tile) into out[0 .. 64*n-1]. An observer (the simulator's meters) reads only what moved.
 * NS_ERR_ARG for NULL pointers (with a count > 0) or a tile off the map (checked before
 * anything is written).
 */
#if NS_CFG_CHANGED_SET
NS_CHECK_RESULT ns_err_t ns_node_take_changed(ns_node_t *node, uint16_t *out, size_t cap,
                                              size_t *n);
NS_CHECK_RESULT ns_err_t ns_node_coarse_views(const ns_node_t *node, const uint16_t *tiles,
                                              size_t n, uint8_t *out);
#endif

/*
 * A received frame (buf[0 .. len-1], read only, any bytes). The whole frame is checked first:
 * the codec's checks, every tile id inside this map and every digest entry a node of this
 * map's tree (else NS_ERR_RANGE). Valid: every record is joined, then the digest entries are
 * heard (digest policy: Trickle, pending entries and answers; other policies count them only)
 * and NS_OK is returned. Invalid: nothing changes, rejected[-err] is incremented and the
 * decoder's reason is returned. NS_ERR_ARG for a NULL node or a NULL buf with len > 0
 * (a misuse: nothing counted).
 */
NS_CHECK_RESULT ns_err_t ns_node_on_packet(ns_node_t *node, const uint8_t *buf, size_t len,
                                  uint32_t now_ms);

/*
 * The node-independent half of receiving a frame, so that a frame heard by many nodes (the
 * simulator's end of a frame, firmware/binding/ns_bind_deliver) is decoded and CRC-checked
 * once: ns_frame_check makes the codec's checks of buf[0 .. len-1] (header, every record, the
 * digest section, trailing bytes) and keeps the verdict in chk->err (also returned; NS_ERR_ARG
 * for a NULL chk). ns_node_on_checked(node, chk) then does the rest of ns_node_on_packet for
 * one node: the map's checks (tile ids, digest entries in the tree), the merge and the
 * counting, with the same results as ns_node_on_packet(node, buf, len, now_ms). chk points
 * into buf: buf must stay unchanged while chk is used.
 */
typedef struct {
    ns_err_t err;         /* the codec's verdict */
    ns_header_t h;        /* the header, when err is NS_OK */
    ns_reader_t rd;       /* after ns_decode_close, when err is NS_OK */
    uint32_t tile_end;    /* one past the largest record tile id (0: no records) */
} ns_frame_check_t;

/* Not NS_CHECK_RESULT: the verdict is kept in chk->err, where ns_node_on_checked reads it. */
ns_err_t ns_frame_check(const uint8_t *buf, size_t len, ns_frame_check_t *chk);

/* See ns_frame_check. NS_ERR_ARG for a NULL node or chk (nothing counted). */
NS_CHECK_RESULT ns_err_t ns_node_on_checked(ns_node_t *node, const ns_frame_check_t *chk);

#if NS_CFG_DECODED_RX
/* ns_node_on_checked with the frame's records already decoded (decision 1010; the binding,
 * which decodes a frame once for all its receivers): recs[0 .. n_recs-1] must be the
 * records of chk's frame in wire order, as ns_decode_next gives them, n_recs its
 * record_count (NS_ERR_ARG otherwise, with NULL node or chk; nothing counted). The same
 * results as ns_node_on_checked(node, chk). Only where NS_CFG_DECODED_RX is 1. */
NS_CHECK_RESULT ns_err_t ns_node_on_decoded(ns_node_t *node, const ns_frame_check_t *chk,
                                            const ns_record_t *recs, size_t n_recs);
#endif

#endif /* NS_NODE_H */
