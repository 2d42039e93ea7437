/* The update meter's per-read work in C (decision 0966): measurement code, not robot code.
 *
 * The same state and the same results as the pure-Python reference meter
 * (netsim/metrics/consensus.py, PyUpdateMeter): every robot's kept coarse view, the
 * agreement count per tile, the tracked updates (a deterministic sample thinned by doubling
 * the stride), and per (tile, origin) the chain of open updates with each robot's place in
 * it. Integer arithmetic only, robots and tiles in id order; nothing is allocated here: the
 * caller passes one zeroed arena of nm_meter_arena_bytes() and the views buffer.
 */
#ifndef NM_METER_H
#define NM_METER_H

#include <stddef.h>
#include <stdint.h>

typedef enum { NM_OK = 0, NM_ERR_ARG = -1, NM_ERR_TILE = -2 } nm_err_t;
/* The views buffer's layout (decision 1006: tile-major). Python checks this constant, so a
 * module built before the change is never handed a buffer it would read the wrong way. */
enum { NM_VIEWS_TILE_MAJOR = 1 };

typedef struct {
    uint32_t n_robots;
    uint32_t n_tiles;
    uint32_t max_tracked;
    uint32_t cap_updates;   /* max_tracked + 1: the tracked set before a thinning */
    uint32_t cap_chains;    /* chains hold >= 1 open update each */
    uint64_t updates_seen;  /* updates numbered 0, 1, ... as they happen */
    uint64_t stride;        /* update k is tracked when k % stride == 0 */
    uint32_t n_differing;   /* tiles whose views differ between robots */
    uint32_t n_open;        /* tracked updates not yet reached by every robot */
    uint32_t n_tracked;
    uint8_t agreed;         /* 1: every view identical since agreed_since_us */
    int64_t agreed_since_us;

    uint8_t *views;          /* (tiles, robots, 64), the caller's buffer: tile-major, so
                              * a tile's views of every robot are adjacent (decision 1006) */
    int64_t *same0;          /* per tile: robots j >= 1 whose view equals robot 0's */
    uint8_t *differing;      /* per tile: same0 < n - 1 */
    int64_t *last_update_us; /* per origin, -1 = none */
    /* tracked updates, by slot */
    int64_t *u_key;
    int64_t *u_t0;
    int64_t *u_reach; /* (slots, robots): when reached, -1 = not yet */
    uint8_t *u_state; /* (slots, 64): the update's state (kept while open) */
    int32_t *u_origin;
    int32_t *u_tile;
    int32_t *u_missing; /* robots not reached yet */
    int32_t *u_next;    /* the next update of its chain, -1 = none */
    int32_t *u_prev;
    int32_t *u_chain;   /* its chain while open, -1 once closed */
    int32_t *order;     /* tracked slots by key, n_tracked of them */
    int32_t *free_u;
    uint32_t n_free_u;
    /* chains of open updates, by slot */
    int32_t *c_head;
    int32_t *c_tail;
    int32_t *c_len;
    int32_t *c_origin;
    int32_t *c_next;  /* the next chain of its tile, -1 = none */
    int32_t *c_ptr;   /* (chains, robots): the first update robot j has not passed, -1 = end */
    int32_t *free_c;
    uint32_t n_free_c;
    int32_t *tile_chains; /* per tile: its first chain, -1 = none */
    /* scratch of one read */
    int32_t *changed; /* the read's changed tiles */
    int32_t *done;    /* updates a reach test completed */
    int32_t *pick_chain; /* a reach test's chains of the tile */
    int32_t *pick_ptr;   /* and the robot's place in each */
    uint64_t *pick_word; /* and the first 8 cells of the state of the update it stands on */
    uint8_t *held;    /* per robot: holds the new update's state already */
} nm_meter_t;

size_t nm_meter_arena_bytes(uint32_t n_robots, uint32_t n_tiles, uint32_t max_tracked);
nm_err_t nm_meter_init(nm_meter_t *m, uint32_t n_robots, uint32_t n_tiles, uint32_t max_tracked,
                       uint8_t *views, uint64_t *arena, size_t arena_bytes);
/* One read of robot's view at t_us: `tiles` (n_given, strictly ascending) with their views,
 * or tiles NULL: `views` is the whole view. after != 0: the robot's own tick wrote the
 * changes, so they become updates. Returns NM_ERR_TILE (state unchanged) for a tile out of
 * range or out of order. */
nm_err_t nm_meter_read(nm_meter_t *m, uint32_t robot, int64_t t_us, int after,
                       const uint32_t *tiles, size_t n_given, const char *views);
/* The tracked updates in key order (n_tracked each). */
nm_err_t nm_meter_tracked(const nm_meter_t *m, int64_t *keys, int32_t *slots, int64_t *origin,
                          int64_t *tile, int64_t *t0_us);
/* The reach rows (n_robots each) of `n` slots, into out (n x n_robots). */
nm_err_t nm_meter_reach_rows(const nm_meter_t *m, const int32_t *slots, size_t n, int64_t *out);

#endif
