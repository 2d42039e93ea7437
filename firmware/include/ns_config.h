/*
 * Build-time options of the firmware core. Every static buffer is sized from these; a port
 * overrides them with -D or a header included before this one. Defaults: the 4 m x 4 m map at
 * 2 cm cells (25 x 25 tiles of 8 x 8 cells), the spec's refinement slots and packet limits.
 */
#ifndef NS_CONFIG_H
#define NS_CONFIG_H

#include "ns_spec.h"

/* The robot's firmware image (the ESP-IDF component and tools/size_check.py's whole-stack
 * image define NS_CFG_ROBOT_IMAGE). It once capped the frontier search's static scratch at
 * 8000 cells (decision 0897); since the search runs under a per-tick budget with its state in
 * ns_tfc_t (decision 0891) the robot image needs no size of its own, and the macro only marks
 * the image for the size check. */

/* Coarse cells per tile, for sizes computed here (ns_common.h names it NS_TILE_CELLS). */
#define NS_TILE_CELLS_CFG (NS_GEOMETRY_TILE_SIDE_CELLS * NS_GEOMETRY_TILE_SIDE_CELLS)

/* Largest map a node can hold, in tiles. A node's runtime tiles_x * tiles_y must not exceed
 * NS_CFG_MAX_TILES; the default is 25 x 25 tiles = 4 m x 4 m at 2 cm. The map's per-tile
 * arrays are in the caller's arena, sized by the runtime map (ns_node_arena_bytes), and so
 * are the TFC search's (ns_robot_arena_bytes, decision 0905); this sizes the static arenas
 * (NS_NODE_STATIC_ARENA_WORDS, NS_TFC_STATIC_ARENA_WORDS), the digest tree's state and the
 * range of cell indices (decision 0885). */
#ifndef NS_CFG_MAP_TILES_X
#define NS_CFG_MAP_TILES_X 25
#endif
#ifndef NS_CFG_MAP_TILES_Y
#define NS_CFG_MAP_TILES_Y 25
#endif
#ifndef NS_CFG_MAX_TILES
#define NS_CFG_MAX_TILES (NS_CFG_MAP_TILES_X * NS_CFG_MAP_TILES_Y)
#endif

/* Fine tiles held at once. This is part of the lattice (which tiles are stored fine decides
 * the state every node converges to), so it must equal the spec's value. */
#ifndef NS_CFG_REFINE_SLOTS
#define NS_CFG_REFINE_SLOTS NS_ATOP_REFINE_SLOTS
#endif

/* Largest frame the node builds or accepts: the transmit buffer is this big. */
#ifndef NS_CFG_MAX_FRAME_BYTES
#define NS_CFG_MAX_FRAME_BYTES NS_LIMITS_MAX_FRAME_BYTES
#endif

/* Packet budget used when the caller passes 0. */
#ifndef NS_CFG_BUDGET_DEFAULT_BYTES
#define NS_CFG_BUDGET_DEFAULT_BYTES NS_LIMITS_BUDGET_DEFAULT_BYTES
#endif

/* Beams accepted by one ns_node_tick call (the robot's radial IR array). */
#ifndef NS_CFG_MAX_BEAMS
#define NS_CFG_MAX_BEAMS 64
#endif

/* Most digest entries one frame carries (the digest policy's entries_per_tick must not exceed
 * it): the packer gathers them in a stack array of this many 8-byte entries before the
 * codec writes the section. 32 keeps it at 256 B of the ESP32 protocol task's 4 KiB stack;
 * the spec allows up to digest.max_entries (255), and the Python binding holds that many. */
#ifndef NS_CFG_DIGEST_MAX_ENTRIES
#define NS_CFG_DIGEST_MAX_ENTRIES 32
#endif

/* TFC frontier search (ns_tfc_plan.c): the ring of cell indices a search pass queues. A pass
 * holds at most TfcConfig.queue_cells cells before it ends (ns_tfc_init refuses queue_cells +
 * 4 above this: one expansion adds up to 4). Each ns_tfc_t holds this ring and the cells
 * kept (NS_TFC_PATH_KEEP), ns_tfc_search_bytes() in all; the visited bitset and 2-bit parent
 * directions of the map's cells are in the caller's arena (ns_tfc_arena_bytes: 24 B per tile,
 * decision 0905). The default matches TfcConfig.queue_cells = 1024. */
#ifndef NS_CFG_TFC_QUEUE_CELLS
#define NS_CFG_TFC_QUEUE_CELLS 1028
#endif
/* Neighbour positions one ns_tfc_command call accepts, and the entries of the neighbour
 * table (ns_nbr.h): a full table replaces the entry heard longest ago (decision 0812). */
#ifndef NS_CFG_TFC_MAX_NEIGHBOURS
#define NS_CFG_TFC_MAX_NEIGHBOURS 256
#endif

/* Roster ids an authenticating node holds (ns_auth.h), and so its replay slots: sized by the
 * configuration, not by the 65535 possible sender ids (decision 0812). */
#ifndef NS_CFG_AUTH_MAX_ROSTER
#define NS_CFG_AUTH_MAX_ROSTER 256
#endif

/* Most beam updates one BA-EKF step applies (EkfConfig.k_max must not exceed it): the ranked
 * candidates are kept in a stack array of this many entries (24 B each). */
#ifndef NS_CFG_EKF_MAX_UPDATES
#define NS_CFG_EKF_MAX_UPDATES 16
#endif

/* 1: every node keeps the changed set (decision 0910: the tiles whose coarse view rose since
 * ns_node_take_changed last took it), for an observer that reads what moved without
 * comparing whole maps: the simulator's meters (the binding and the host builds define it).
 * 0, the default: no set, no cost (the ESP32 image: about 2.1 B of RAM per tile, 1.3 KB at
 * 625 tiles, and ~0.7 KB of .text, which its 64 KiB static RAM limit has no room for). */
#ifndef NS_CFG_CHANGED_SET
#define NS_CFG_CHANGED_SET 0
#endif

/* 1: every map keeps a per-tile cache of the digest's tile hashes, keyed by the tile's rank,
 * R bit and stored bit, so a refresh hashes only the tiles that changed, not all sixteen of a
 * changed level-1 node (decision 0992; the binding and the host builds define it). 0, the
 * default: no cache (the ESP32 image: 8 B of RAM per tile, which its 64 KiB static RAM has no
 * room for; decision 0819). Either way every hash is the same. */
#ifndef NS_CFG_TILE_HASH_CACHE
#define NS_CFG_TILE_HASH_CACHE 0
#endif

/* 1: CRC-32 eight bytes per step once ns_crc32_tables_init has run (slicing-by-8; 7 KiB of
 * static RAM for the tables), for the digest's tile and inner-node hashes (decision 1010; the
 * binding and the host builds define it). 0, the default: a byte per step with the one 1 KiB
 * table (the ESP32 image, whose static RAM has no room). Either way every CRC is the same. */
#ifndef NS_CFG_CRC32_SLICE8
#define NS_CFG_CRC32_SLICE8 0
#endif

/* 1: ns_node_on_decoded / ns_robot_on_decoded exist, for a caller that decodes a frame's
 * records once for many receivers (the binding's ns_bind_deliver; decision 1010). 0, the
 * default: not compiled (a robot receives for itself only). */
#ifndef NS_CFG_DECODED_RX
#define NS_CFG_DECODED_RX 0
#endif

_Static_assert(NS_CFG_MAX_TILES >= 1 && NS_CFG_MAX_TILES <= NS_GEOMETRY_MAX_TILES,
               "tile ids are u16: at most max_tiles tiles");
_Static_assert(NS_CFG_REFINE_SLOTS == NS_ATOP_REFINE_SLOTS,
               "refine_slots is part of the lattice and must match the spec");
_Static_assert(NS_CFG_REFINE_SLOTS < 255, "slot indices are u8 with 255 meaning none");
_Static_assert(NS_CFG_MAX_FRAME_BYTES >= NS_LIMITS_BUDGET_MIN_BYTES &&
                   NS_CFG_MAX_FRAME_BYTES <= NS_LIMITS_MAX_FRAME_BYTES,
               "frame buffer between budget_min_bytes and max_frame_bytes");
_Static_assert(NS_CFG_BUDGET_DEFAULT_BYTES >= NS_LIMITS_BUDGET_MIN_BYTES &&
                   NS_CFG_BUDGET_DEFAULT_BYTES <= NS_CFG_MAX_FRAME_BYTES,
               "default budget within limits");

_Static_assert(NS_CFG_TFC_QUEUE_CELLS >= 9,
               "the TFC search queues at least queue_cells = 5 plus one expansion");
_Static_assert(NS_CFG_TFC_MAX_NEIGHBOURS >= 1 && NS_CFG_TFC_MAX_NEIGHBOURS <= NS_SENDER_ID_MAX,
               "at most one neighbour per other sender id");
_Static_assert(NS_CFG_AUTH_MAX_ROSTER >= 1 && NS_CFG_AUTH_MAX_ROSTER <= NS_AUTH_MAX_ROSTER,
               "a roster lists at most every sender id");

_Static_assert(NS_CFG_DIGEST_MAX_ENTRIES >= 1 && NS_CFG_DIGEST_MAX_ENTRIES <= 255,
               "a digest section holds 1..255 entries");

_Static_assert(NS_CFG_EKF_MAX_UPDATES >= 1 && NS_CFG_EKF_MAX_UPDATES <= 360,
               "EkfConfig.k_max is at most 360");

#endif /* NS_CONFIG_H */
