/*
 * Digest anti-entropy (docs/decisions/0810-wire-v2-and-digest-anti-entropy.md), the C twin of
 * netsim_protocol.digest_tree, netsim_protocol.trickle and the receive/pending half of
 * netsim_protocol.dissemination.digest:
 *  - the hash tree of fan-out 16 over the map's tiles, with a cache that stays valid while
 *    its tiles' (rank, in_R, stored) are unchanged (every content change raises a
 *    counter, so the rank; R only grows), kept per level-1 node, and inner hashes recomputed
 *    only above changed tiles;
 *  - the Trickle timer (RFC 6206) counted in ticks, its jitter a CRC-32 of (robot id, interval
 *    number): no random source;
 *  - the pending entries (tree nodes) and pending answers (block keys) as bitsets over the
 *    largest tree and map the build holds, served cyclically in ascending order (from the
 *    last one sent on a stutter tick, decision 0839); sticky (decision 0830): sending one does
 *    not remove it, except while draining (0839: imax_ticks quiet, or a consistent root);
 *    the answers of the hot tiles (those a neighbour's tile entry just showed it lacks) go
 *    first (decision 0865);
 *  - the receive rules for one entry, applied after the frame's records are merged.
 * Everything lives in ns_digest_t (the node embeds one); nothing is allocated.
 */
#ifndef NS_DIGEST_H
#define NS_DIGEST_H

#include "ns_map.h"

/* The tree's shape: the spec's [digest] fanout (16 = 1 << 4) and levels 0 .. max_level. */
#define NS_DIGEST_FANOUT_BITS 4u
#define NS_DIGEST_LEVELS (NS_DIGEST_MAX_LEVEL + 1u)

/* Nodes of levels 1..4 of the tree over the largest map: ceil(n / 16^L) summed. */
#define NS_DIGEST_INNER_MAX                                                                  \
    ((NS_CFG_MAX_TILES + 15) / 16 + (NS_CFG_MAX_TILES + 255) / 256 +                         \
     (NS_CFG_MAX_TILES + 4095) / 4096 + 1)
#define NS_DIGEST_NODES_MAX (NS_CFG_MAX_TILES + NS_DIGEST_INNER_MAX)
#define NS_DIGEST_KEYS_MAX (NS_CFG_MAX_TILES * 4)

/* The five parameters of the digest policy (NodeConfig.digest in Python). */
typedef struct {
    uint32_t imin_ticks;             /* >= 1 */
    uint32_t imax_ticks;             /* imin_ticks * 2^d, d in 0..16 */
    uint8_t k;                       /* 1..255: Trickle's redundancy constant */
    uint8_t answer_blocks_per_tick;  /* 1..255 */
    uint8_t entries_per_tick;        /* 1..255 */
} ns_digest_config_t;

/* Trickle state (0810 "Trickle"): I, s, t, c, m and the reset flag. */
typedef struct {
    uint32_t interval_ticks;  /* I */
    uint32_t start_tick;      /* s */
    uint32_t fire_offset;     /* t: the interval fires at tick s + t */
    uint32_t interval_number; /* m: intervals started so far */
    /* c: consistent root entries heard this interval, held at 255 (k <= 255, so "c < k"
     * reads the same; a u8 pays for 4 B of decision 0947's hot_from). */
    uint8_t counter;
    uint8_t reset_pending;    /* an entry that differs from ours was heard */
    /* Decision 1002: the sender of the last differing entry heard (robot_id before any);
     * only its equal roots count for Trickle and the drain. In the padding after
     * reset_pending. */
    uint16_t differ_from;
} ns_trickle_t;

typedef struct {
    uint32_t imin_ticks;
    uint32_t imax_ticks;
    /* The tree over this map: root level R, nodes per level 0..R (0 above R; level_nodes[0]
     * is the map's tile count), and where
     * level L >= 1 starts in inner_hash[] and in the flat node numbering of the pending set
     * (flat index of (L, i) = base[L] + i, ascending in (level, index)). */
    uint16_t robot_id;
    uint8_t k; /* 1..255 (ns_digest_config_t.k) */
    uint8_t root_level;
    /* 1 while the root is pending only because Trickle fired (one-shot, decision 0830); it
     * sits in root_level's padding. Every other pending item is sticky. */
    uint8_t root_once;
    /* 1 from the start of a tick at which no differing entry was heard for imax_ticks: each
     * pending item leaves when it is next sent (decision 0839); also in the padding. */
    uint8_t draining;
    /* 1 on a stutter tick (decision 0839): both sets' service starts at the last item sent,
     * not after it; never on two ticks in a row. Also in the padding. */
    uint8_t stutter;
    /* The hot list's length (decision 0865), in the same padding. */
    uint8_t n_hot;
    uint32_t level_nodes[NS_DIGEST_LEVELS];
    uint32_t level_base[NS_DIGEST_LEVELS];
    /* The cache, per level-1 node rather than per tile (a per-tile key and hash, 6 B a tile,
     * did not fit the 64 KiB static RAM of the default map: decision 0819). A level-1 node's
     * hash stays valid while the sum of its 16 tiles' ranks, their count in R and their
     * stored bits are unchanged: ranks and R only grow, so an unchanged sum and count mean
     * every tile's (rank, in_R) is unchanged, and stored_seen holds the stored bits. Tile
     * hashes are computed from the cells when needed. */
    uint32_t l1_key[(NS_CFG_MAX_TILES + 15) / 16]; /* rank sum | in_R count << 17 */
    uint8_t stored_seen[(NS_CFG_MAX_TILES + 7) / 8];
    uint32_t inner_hash[NS_DIGEST_INNER_MAX];    /* level L >= 1 node i at base[L] - n + i */
    uint8_t inner_stale[(NS_DIGEST_INNER_MAX + 7) / 8];
    uint8_t pending_entries[(NS_DIGEST_NODES_MAX + 7) / 8];
    uint8_t pending_answers[(NS_DIGEST_KEYS_MAX + 7) / 8];
    uint32_t n_pending_entries;
    uint32_t n_pending_answers;
    /* The pending sets are served cyclically after the last one sent (-1: before the first),
     * so a small key re-requested every tick cannot starve the larger ones (0810). */
    int32_t last_entry;  /* flat node index */
    int32_t last_answer; /* block key */
    ns_trickle_t trickle;
    /* map->now_tick when a differing entry was last heard: imax_ticks later without another,
     * the pending sets drain (0839). */
    uint32_t last_differ_tick;
    uint32_t tiles_rehashed; /* non-bottom tiles hashed since init (measurement) */
#if NS_CFG_TILE_HASH_CACHE
    /* The map this digest last refreshed over (its hash_stale bits are then this digest's to
     * read; decision 0992). NULL after init: the first refresh scans every level-1 node. */
    const void *stale_map;
#endif
    /* Decision 0865: the tiles a neighbour's differing tile entry showed it lacks (and we
     * hold something of), oldest first, at most NS_DIGEST_HOT_TILES; their pending answers
     * go first, cyclically after last_hot (a block key, -1 before the first). The keys stay
     * in pending_answers: leaving this list (an equal tile entry heard, no pending key left,
     * or evicted as the oldest) only changes the order they are sent in. */
    int32_t last_hot;
    uint16_t hot[NS_DIGEST_HOT_TILES];
    /* Decision 0947: per hot slot, the robot whose differing tile entry last asked for the
     * tile. Its answers go first every tick until a frame from that robot is accepted
     * (ns_digest_heard_from): the sender cannot know who hears its next frame, the asker's
     * next frame says whether it still differs. (The 0936 marks are gone: their 4 B and the
     * 4 B that k's u32 and robot_id's padding took pay for these 16 B.) */
    uint16_t hot_from[NS_DIGEST_HOT_TILES];
} ns_digest_t;

/* NS_OK when *cfg is in range (the bounds above), else NS_ERR_ARG. */
NS_CHECK_RESULT ns_err_t ns_digest_config_check(const ns_digest_config_t *cfg);

/*
 * Reset *d for a map of n_tiles tiles (1..NS_CFG_MAX_TILES, all bottom) and robot robot_id:
 * empty pending sets, the cache of a bottom map, Trickle at I = imin with its first interval
 * started at tick 0. NS_ERR_ARG for NULL, a bad config or a bad tile count.
 */
NS_CHECK_RESULT ns_err_t ns_digest_init(ns_digest_t *d, const ns_digest_config_t *cfg,
                                        uint16_t robot_id, uint32_t n_tiles);

/* Bring every hash up to date with *map (the map this digest was initialised for). */
NS_CHECK_RESULT ns_err_t ns_digest_refresh(ns_digest_t *d, const ns_map_t *map);

/* 1 when node (level, index) is in this map's tree (level <= R, index < level_nodes). */
int ns_digest_contains(const ns_digest_t *d, uint32_t level, uint32_t index);

/* h(level, index) as of the last refresh (a tile's hash, level 0, from map's cells now);
 * NS_ERR_ARG for a node outside the tree. */
NS_CHECK_RESULT ns_err_t ns_digest_hash(const ns_digest_t *d, const ns_map_t *map,
                                        uint32_t level, uint32_t index, uint32_t *hash);

/* h(0, t) computed from the map's cells without the cache (the cache's reference). */
NS_CHECK_RESULT ns_err_t ns_digest_tile_hash(const ns_map_t *map, uint32_t tile, uint32_t *hash);

/* J of 0810: CRC-32 over (robot_id u16 LE, m u32 LE). */
uint32_t ns_trickle_jitter(uint16_t robot_id, uint32_t m);

/* Start of tick n, before packing: Trickle's reset/expiry step; *fires = 1 when the root
 * digest fires this tick (n == s + t and c < k). */
NS_CHECK_RESULT ns_err_t ns_trickle_begin_tick(ns_digest_t *d, uint32_t n, int *fires);

/*
 * Start of tick n, before packing (decisions 0830, 0839): draining = 1 when no differing
 * entry was heard for imax_ticks ticks (n - last_differ_tick >= imax_ticks, u32), else 0
 * (while draining, the packer drops each item it sends); then ns_trickle_begin_tick; a fire puts the root in the pending entries, one-shot unless it
 * is already pending. *fires as ns_trickle_begin_tick's.
 */
NS_CHECK_RESULT ns_err_t ns_digest_begin_tick(ns_digest_t *d, uint32_t n, int *fires);

/* The root entry was sent: a one-shot root leaves the pending entries. */
void ns_digest_sent_root(ns_digest_t *d);

/*
 * One received entry (level, index, hash) of an accepted frame, after its records were merged
 * and ns_digest_refresh ran: the Trickle counter or reset, and the pending entries and
 * answers 0810 "Receiving entries" names; an entry equal to ours removes that node from the
 * pending entries and, for a tile, its block keys from the pending answers (0830 (a)); a
 * differing one sets last_differ_tick = map->now_tick and differ_from = sender; an equal root
 * counts for Trickle and starts the drain only from differ_from (decision 1002; the removal of
 * the pending entry and the hot list's count from anyone). NS_ERR_ARG for a node outside the
 * tree.
 */
NS_CHECK_RESULT ns_err_t ns_digest_hear(ns_digest_t *d, const ns_map_t *map, uint32_t level,
                                        uint32_t index, uint32_t hash, uint16_t sender);

/* A frame from `sender` was accepted (its records merged, before its entries are heard):
 * every hot tile that sender asked for leaves the hot list, its answers still pending; if
 * the frame names the tile again with a differing hash, it is hot again (decision 0947). */
void ns_digest_heard_from(ns_digest_t *d, uint16_t sender);

/* Add tree node (level, index) to the pending entries (a set: again costs nothing). */
NS_CHECK_RESULT ns_err_t ns_digest_want_entry(ns_digest_t *d, uint32_t level, uint32_t index);

/* Pending-set iteration: the first pending entry / answer at flat index >= from, or -1. */
int32_t ns_digest_next_entry(const ns_digest_t *d, uint32_t from);
int32_t ns_digest_next_answer(const ns_digest_t *d, uint32_t from);

/* 1 when tile is in the hot list (decision 0865). */
int ns_digest_is_hot(const ns_digest_t *d, uint32_t tile);

/* 1 when block key is a hot key: its tile is hot (decision 0947: until its asker is heard). */
int ns_digest_is_hot_key(const ns_digest_t *d, uint32_t key);

/* The hot list's length. */
unsigned ns_digest_n_hot(const ns_digest_t *d);

/* Remove the hot tiles with no pending answer left, keeping the others' order (0865). */
void ns_digest_prune_hot(ns_digest_t *d);

/* How many pending answer keys belong to hot tiles (0865). */
uint32_t ns_digest_hot_answers(const ns_digest_t *d);

/* The smallest pending answer key > after whose tile is hot, else the smallest such key
 * (cyclic), or -1 when there is none (0865). */
int32_t ns_digest_next_hot_answer(const ns_digest_t *d, int32_t after);

/* Flat node index -> (level, index). */
void ns_digest_node_of(const ns_digest_t *d, uint32_t flat, uint32_t *level, uint32_t *index);

/* Remove one pending entry (flat index) or answer (block key). */
void ns_digest_drop_entry(ns_digest_t *d, uint32_t flat);
void ns_digest_drop_answer(ns_digest_t *d, uint32_t key);

#endif /* NS_DIGEST_H */
