/*
 * The TFC controller (tri-force frontier-cohesion): the C twin of protocol/tfc.py (`Tfc`,
 * `TfcConfig`; the neighbour table it reads, `NeighbourTable`, is ns_nbr.h). Two units
 * implement it: ns_tfc.c the controller, ns_tfc_plan.c the frontier planner. On the host the
 * commands are bit-identical to Python's for identical inputs
 * (tests/firmware/test_tfc_differential.py): the arithmetic is ns_tfc_real_t = double by
 * default, in Python's operation order, with CPython's float floor division and modulo
 * reproduced and the project's own sin, cos, atan2 and hypot (ns_detmath.h, the same as
 * netsim_protocol.detmath), so the commands are also the same on every CPU.
 * docs/decisions/0310-firmware-tfc-doubles.md gives the choice and its cost on the ESP32-S3
 * (no double-precision FPU); 0801-determinism-rule.md the functions.
 *
 * The controller reads the robot's merged map straight from the node (ns_node_t.map) through
 * ns_map_cell_class, the same classification netsim_protocol.node.Node.classify() returns for the
 * atop/bresenham mappers. Call ns_tfc_command once per tick with the map as it stands at the
 * start of the tick (before ns_node_tick adds this tick's beams), as netsim/agents/robot.py does.
 *
 * Memory: ns_tfc_t (caller-owned, one per robot) holds the plan state and the current path as
 * 2-bit steps. The breadth-first search's scratch (visited bitset, 2-bit parent directions,
 * the bounded queue) is one static block inside ns_tfc_plan.c, the neighbour sort's another
 * inside ns_tfc.c, both shared by all controllers: calls must not run concurrently (the
 * firmware has one robot, the simulator calls robots in turn).
 * Nothing is allocated and nothing recurses.
 */
#ifndef NS_TFC_H
#define NS_TFC_H

#include "ns_common.h"
#include "ns_node.h"

/* The controller's real type: double by default (host-identical to Python). A port may
 * define NS_CFG_TFC_FLOAT to use float (the ESP32-S3 FPU is single precision); the commands
 * then only approximate Python's. */
#ifdef NS_CFG_TFC_FLOAT
typedef float ns_tfc_real_t;
#else
typedef double ns_tfc_real_t;
#endif

/* Pose and neighbour coordinates beyond this many metres are rejected (NS_ERR_ARG): it keeps
 * cell coordinates in int64 arithmetic (Python's ints are unbounded). */
#define NS_TFC_COORD_LIMIT_M 1e9

/* Gains and limits (SI units), the fields and defaults of netsim_protocol.tfc.TfcConfig. */
typedef struct {
    ns_tfc_real_t v_max_m_s;        /* cruise speed, (0, 1000] */
    ns_tfc_real_t omega_max_rad_s;  /* turn-rate limit, (0, 1000] */
    ns_tfc_real_t heading_gain;     /* omega per radian of heading error, (0, 1000] */
    ns_tfc_real_t w_frontier;       /* weights, [0, 1000] */
    ns_tfc_real_t w_repulse;
    ns_tfc_real_t w_separation;
    ns_tfc_real_t w_cohesion;
    ns_tfc_real_t repulse_range_m;  /* IR returns closer than this repel, (0, 1000] */
    ns_tfc_real_t separation_m;     /* neighbours closer than this repel, (0, 1000] */
    ns_tfc_real_t safety_slow_m;    /* speed starts to drop, (0, 1000] */
    ns_tfc_real_t safety_stop_m;    /* speed is zero, [0, safety_slow_m) */
    ns_tfc_real_t radio_range_m;    /* (0, 1000] */
    ns_tfc_real_t cohesion_frac;    /* (0, 1] */
    uint32_t k_neighbours;          /* 0..254 */
    uint32_t replan_every_ticks;    /* 1..10^6 */
    uint32_t bfs_max_cells;         /* 1..10^7; see NS_CFG_TFC_BFS_MAX_CELLS */
    uint32_t lookahead_cells;       /* 1..10^4 */
    uint32_t min_known_cells;       /* 1..10^7 */
    uint32_t done_after_plans;      /* 1..10^6 */
} ns_tfc_config_t;

/* A pose estimate in the map frame: metres and radians. */
typedef struct {
    ns_tfc_real_t x_m;
    ns_tfc_real_t y_m;
    ns_tfc_real_t heading_rad;
} ns_tfc_pose_t;

/* A neighbour's reported position in the map frame, metres. */
typedef struct {
    ns_tfc_real_t x_m;
    ns_tfc_real_t y_m;
} ns_tfc_point_t;

/* One robot's controller state (caller-owned; read the fields, never write them). */
typedef struct {
    ns_tfc_config_t cfg;
    uint8_t done;          /* exploration found no frontier left: the robot stops */
    uint8_t has_target;    /* target_cx/target_cy hold the current frontier cell */
    int32_t target_cx;
    int32_t target_cy;
    uint32_t searches;     /* frontier searches run so far */
    uint32_t empty_plans;  /* consecutive exhausted searches without a frontier */
    int64_t last_plan;     /* tick of the last search (-10^9 before the first) */
    /* The path to the target: path_len cells, the first at (path_cx, path_cy), each next one
     * a 4-neighbour step of 2 bits (0 E, 1 N, 2 W, 3 S) in path_steps[(path_off + i - 1)]. */
    uint32_t path_len;
    uint32_t path_off;
    int32_t path_cx;
    int32_t path_cy;
    uint8_t path_steps[(NS_CFG_TFC_PATH_MAX_STEPS * 2u + 7u) / 8u];
} ns_tfc_t;

/* Fill *cfg with the defaults of netsim_protocol.tfc.TfcConfig. NS_ERR_ARG for NULL. */
NS_CHECK_RESULT ns_err_t ns_tfc_config_default(ns_tfc_config_t *cfg);

/*
 * Reset *tfc (caller-owned) to a fresh controller with configuration *cfg (copied).
 * NS_ERR_ARG for NULL or a field outside the ranges TfcConfig enforces (listed above);
 * non-finite reals are out of range.
 */
NS_CHECK_RESULT ns_err_t ns_tfc_init(ns_tfc_t *tfc, const ns_tfc_config_t *cfg);

/*
 * One tick of Tfc.command: *v_m_s and *omega_rad_s receive the command.
 * node: the robot's node, read only (its merged map). tick: the tick counter (drives the
 * replanning period). pose: the pose estimate. ranges_m[i], hits[i] (0 or 1), angles_rad[i]
 * for i < n_beams: this tick's IR ranges from the robot centre, whether each beam returned
 * and its direction relative to the heading (read only; NULL allowed when n_beams == 0;
 * n_beams <= NS_CFG_MAX_BEAMS). neighbours[0 .. n_neighbours-1]: neighbours' reported
 * positions in id order (read only; NULL allowed when n_neighbours == 0; n_neighbours <=
 * NS_CFG_TFC_MAX_NEIGHBOURS).
 * NS_ERR_ARG (nothing changes) for NULL pointers, too many beams or neighbours, a
 * non-finite pose, angle or neighbour coordinate, a pose or neighbour coordinate beyond
 * +-NS_TFC_COORD_LIMIT_M, a range that is negative or NaN, a hit flag other than 0/1, or a
 * map too large for the search scratch: min(bfs_max_cells, cells) + 4 above
 * NS_CFG_TFC_QUEUE_CELLS while the map has more cells than that.
 */
NS_CHECK_RESULT ns_err_t ns_tfc_command(ns_tfc_t *tfc, const ns_node_t *node, uint32_t tick,
                                        const ns_tfc_pose_t *pose, const ns_tfc_real_t *ranges_m,
                                        const uint8_t *hits, const ns_tfc_real_t *angles_rad,
                                        size_t n_beams, const ns_tfc_point_t *neighbours,
                                        size_t n_neighbours, ns_tfc_real_t *v_m_s,
                                        ns_tfc_real_t *omega_rad_s);

/*
 * Tfc.plan alone: search the nearest frontier from coarse cell (start_cx, start_cy) of the
 * node's map and keep the path to it (counts a search, may set done). NS_ERR_ARG for NULL
 * or a map too large for the scratch (as ns_tfc_command).
 */
NS_CHECK_RESULT ns_err_t ns_tfc_plan(ns_tfc_t *tfc, const ns_node_t *node, int64_t start_cx,
                                     int64_t start_cy);

/*
 * Copy the current path's cells (Tfc._path) into xy[0 .. 2*n-1] as (cx, cy) pairs
 * (caller-owned, cap_cells pairs); *n receives the path length. NS_ERR_ARG for NULL,
 * NS_ERR_SHORT when cap_cells is smaller than the path (nothing written past cap_cells).
 */
NS_CHECK_RESULT ns_err_t ns_tfc_path(const ns_tfc_t *tfc, int32_t *xy, size_t cap_cells,
                                     size_t *n);

/* hypot(x, y) as the controller computes it (detmath.hypot in double builds), for the
 * differential tests. NS_ERR_ARG for NULL or a non-finite argument. */
NS_CHECK_RESULT ns_err_t ns_tfc_hypot(ns_tfc_real_t x, ns_tfc_real_t y, ns_tfc_real_t *out);

/* Bytes of the static scratch inside ns_tfc_plan.c and ns_tfc.c (for size reports). */
NS_CHECK_RESULT ns_err_t ns_tfc_scratch_bytes(size_t *bytes);

#endif /* NS_TFC_H */
