/*
 * Host driver for benchmarks/bench_firmware.py: one robot's 20 Hz tick under callgrind.
 * Two robots circle in a 4 m x 4 m room with a round pillar; each tick casts 16 radial IR
 * beams (range 80 cm). After a warm-up, every measured call of bench_one_tick() runs one
 * fused ns_robot_tick (a BA-EKF step with the default EkfConfig: predict, beam marches and up
 * to K = 4 gated updates against the robot's own map; sensing of the 16 beams from the
 * estimate; ATOP + one encode) and merges the two frames the peer sent since the last tick
 * (ns_robot_on_packet, which also notes the peer in the neighbour table). The fused tick
 * also runs the TFC controller (ns_tfc_command); bench_firmware.py reports it apart, as
 * issue #4's tick does not include it. The robot's odometry and gyro are the true motion,
 * so the estimate follows the truth up to its own corrections. Floats appear only here, in
 * the world.
 *
 * Worst-case mode (third argument "worst", fourth the TFC's cell_budget): the robot's map is
 * first made known and free everywhere (no frontier anywhere, so every search runs its whole
 * budget each tick and the EKF's marches run long), the controller replans as soon as a
 * search ends and is never done, and each tick merges N_DENSE = 20 frames from 20 peers (a
 * dense neighbourhood). The tick is then the worst case: a replan at its budget, 16
 * beams, an EKF step, one encode and 20 merges.
 * Usage: bench_tick WARMUP_TICKS MEASURED_TICKS [worst CELL_BUDGET]; prints sizes of the
 * node's parts and the search work of the measured ticks.
 */
#include <string.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#define BENCH_PROG "bench_tick"
#include "bench_driver.h"
#include "bench_room.h"
#include "ns_node.h"
#include "ns_robot.h"

#define N_BEAMS 16

static ns_node_t self_node;
static uint64_t self_arena[NS_NODE_STATIC_ARENA_WORDS];
static ns_robot_t self_robot;
static uint64_t self_tfc_arena[NS_TFC_STATIC_ARENA_WORDS];
static ns_node_t peer_node;
static uint64_t peer_arena[NS_NODE_STATIC_ARENA_WORDS];
static uint8_t tx[NS_CFG_MAX_FRAME_BYTES];
#define N_DENSE 20
static ns_node_t dense_peers[N_DENSE];
static uint64_t dense_arenas[N_DENSE][NS_NODE_STATIC_ARENA_WORDS];
static uint8_t rx[N_DENSE][NS_CFG_MAX_FRAME_BYTES];
static size_t rx_len[N_DENSE];
static int n_rx = 2;

static void scan(int k, double phase, ns_beam_t *beams, ns_pose_t *pose)
{
    double t = phase + 0.01 * k;
    double x = 200.0 + 120.0 * cos(t);
    double y = 200.0 + 120.0 * sin(t);
    int i;
    for (i = 0; i < N_BEAMS; i++) {
        int hit;
        double a = t + 2.0 * 3.14159265358979 * i / N_BEAMS;
        double d = cast_cm(x, y, a, &hit);
        beams[i].x0 = (int32_t)x;
        beams[i].y0 = (int32_t)y;
        beams[i].x1 = (int32_t)(x + d * cos(a));
        beams[i].y1 = (int32_t)(y + d * sin(a));
        beams[i].hit = (uint8_t)hit;
    }
    pose->x_cm = (int32_t)x;
    pose->y_cm = (int32_t)y;
    pose->heading = (int32_t)(t / (2.0 * 3.14159265358979) * 256.0) & 255;
}

/* The peer's two frames (it ticks twice per our tick only in the sense of two senders'
 * worth of input: we take its last two frames); in worst-case mode one frame from each of
 * the 20 dense peers, each on its own circle phase. */
static void peer_ticks(int k)
{
    ns_beam_t beams[N_BEAMS];
    ns_pose_t pose;
    int j;
    if (n_rx == N_DENSE) {
        for (j = 0; j < N_DENSE; j++) {
            scan(k, 0.3 * j, beams, &pose);
            check(ns_node_tick(&dense_peers[j], 0, &pose, beams, N_BEAMS, rx[j], sizeof rx[j],
                               &rx_len[j]),
                  "dense peer tick");
        }
        return;
    }
    for (j = 0; j < 2; j++) {
        scan(2 * k + j, 3.0, beams, &pose);
        check(ns_node_tick(&peer_node, 0, &pose, beams, N_BEAMS, rx[j], sizeof rx[j],
                           &rx_len[j]),
              "peer tick");
    }
}

/* Make every cell of the node's map known free: 40-cell free beams along every fine row. */
static void fill_free(ns_node_t *node)
{
    ns_beam_t beams[NS_CFG_MAX_BEAMS];
    ns_pose_t pose = {0, 0, 0};
    int32_t side = (int32_t)node->map.tiles_x * 16;
    int32_t y;
    int32_t x;
    size_t n = 0;
    size_t len;
    for (y = 0; y < side; y++) {
        for (x = 0; x < side; x += 40) {
            beams[n].x0 = x;
            beams[n].y0 = y;
            beams[n].x1 = x + 39 < side ? x + 39 : side - 1;
            beams[n].y1 = y;
            beams[n].hit = 0;
            if (++n == NS_CFG_MAX_BEAMS) {
                check(ns_node_tick(node, 0, &pose, beams, n, tx, sizeof tx, &len), "fill");
                n = 0;
            }
        }
    }
    if (n > 0u) {
        check(ns_node_tick(node, 0, &pose, beams, n, tx, sizeof tx, &len), "fill");
    }
}

/* One tick's sensor read of the measured robot: it moves along a circle of radius 120 cm
 * about the room centre, heading along the tangent; ranges are measured from its true pose. */
typedef struct {
    int32_t cm_q[N_BEAMS];
    int32_t mm[N_BEAMS];
    ns_tfc_real_t m[N_BEAMS]; /* Q16.16 metres */
    uint8_t hit[N_BEAMS];
    int32_t ds_q;
    int32_t dth_q;
} sensors_t;

#define PI_D 3.14159265358979
#define STEP_RAD 0.01


static void read_sensors(int k, sensors_t *s, double *x, double *y, double *th)
{
    double t = STEP_RAD * k;
    int i;
    *x = 200.0 + 120.0 * cos(t);
    *y = 200.0 + 120.0 * sin(t);
    *th = t + PI_D / 2.0;
    for (i = 0; i < N_BEAMS; i++) {
        int hit;
        double d = cast_cm(*x, *y, *th + 2.0 * PI_D * i / N_BEAMS, &hit);
        s->cm_q[i] = q16(d);
        s->mm[i] = (int32_t)lround(d * 10.0);
        s->m[i] = q16(d / 100.0);
        s->hit[i] = (uint8_t)hit;
    }
    s->ds_q = q16(120.0 * STEP_RAD); /* arc length per tick, cm */
    s->dth_q = q16(STEP_RAD * 100.0); /* crad */
}

void bench_one_tick(const sensors_t *s);

/* One tick of the robot's on-board pipeline (the warm-up calls it directly). */
static __attribute__((noinline)) void robot_tick(const sensors_t *s)
{
    size_t len = 0;
    ns_tfc_real_t v = 0;
    ns_tfc_real_t w = 0;
    int j;
    check(ns_robot_tick(&self_robot, 0, s->ds_q, s->ds_q, s->dth_q, s->cm_q, s->mm, s->m, s->hit,
                        NULL, tx, sizeof tx, &len, &v, &w),
          "tick");
    for (j = 0; j < n_rx; j++) {
        /* A refused frame (e.g. a stale sequence number) costs its checks all the same. */
        ns_err_t e = ns_robot_on_packet(&self_robot, rx[j], rx_len[j], 0);
        (void)e;
    }
}

/* What callgrind measures (--toggle-collect): exactly one tick, the measured ones only. */
__attribute__((noinline)) void bench_one_tick(const sensors_t *s)
{
    robot_tick(s);
}

int main(int argc, char **argv)
{
    ns_node_config_t cfg;
    ns_robot_config_t rcfg;
    ns_ekf_config_t ecfg;
    ns_tfc_config_t tcfg;
    sensors_t sens;
    double x;
    double y;
    double th;
    int warm = arg_count(argc, argv, 1, 200, "WARMUP_TICKS");
    int measured = arg_count(argc, argv, 2, 50, "MEASURED_TICKS");
    int k;
    uint32_t updates_before = 0;
    uint64_t search_before = 0;
    uint32_t searches_before = 0;
    int worst = argc > 3 && strcmp(argv[3], "worst") == 0;
    check(ns_node_config_default(&cfg, 1, 25, 25), "config");
    check(ns_node_init(&self_node, &cfg, self_arena, sizeof self_arena), "init");
    cfg.robot_id = 2;
    check(ns_node_init(&peer_node, &cfg, peer_arena, sizeof peer_arena), "init peer");
    if (worst) {
        n_rx = N_DENSE;
        for (k = 0; k < N_DENSE; k++) {
            cfg.robot_id = (uint16_t)(10 + k);
            check(ns_node_init(&dense_peers[k], &cfg, dense_arenas[k], sizeof dense_arenas[k]), "init dense peer");
        }
        fill_free(&self_node);
    }
    rcfg.n_beams = N_BEAMS;
    for (k = 0; k < N_BEAMS; k++) {
        rcfg.ekf_angles_crad_q[k] = q16(2.0 * PI_D * k / N_BEAMS * 100.0);
        rcfg.sense_angles_crad_q[k] = rcfg.ekf_angles_crad_q[k];
        rcfg.tfc_angles_rad[k] = q16(2.0 * PI_D * k / N_BEAMS);
    }
    rcfg.max_range_mm = (int32_t)(RANGE_CM * 10.0);
    rcfg.envelope_cm = 5;
    rcfg.calibration_ticks = 0;
    rcfg.nbr_max_age_ms = 2000;
    /* EkfConfig(max_range_cm=80) with the default CostModel, as netsim.cstack converts it. */
    check(ns_ekf_config_default(&ecfg, q16(RANGE_CM)), "ekf config");
    check(ns_tfc_config_default(&tcfg), "tfc config");
    if (worst) {
        tcfg.replan_every_ticks = 1;         /* a new search as soon as one ends */
        tcfg.done_after_plans = 1000000;     /* never done */
        tcfg.cell_budget = (uint32_t)arg_count(argc, argv, 4, (int)tcfg.cell_budget,
                                                   "CELL_BUDGET");
    }
    read_sensors(0, &sens, &x, &y, &th);
    /* sd 0.5 cm, 0.01 rad: FixedEkf's defaults (variances 0.25 cm^2, 1 crad^2). */
    check(ns_robot_init(&self_robot, &rcfg, &ecfg, &tcfg, &self_node, self_tfc_arena,
                        sizeof self_tfc_arena, q16(x), q16(y), q16(th * 100.0), q16(0.25),
                        q16(1.0)),
          "robot init");
    for (k = 0; k < warm + measured; k++) {
        peer_ticks(k);
        read_sensors(k, &sens, &x, &y, &th);
        if (k == warm) {
            updates_before = self_robot.ekf.updates_applied;
            search_before = self_robot.tfc.search_cells;
            searches_before = self_robot.tfc.searches;
        }
        if (k < warm) {
            robot_tick(&sens);
        } else {
            bench_one_tick(&sens);
        }
    }
    printf("{\"sizeof_node\": %zu, \"node_arena_bytes\": %zu, \"sizeof_map\": %zu, \"sizeof_mapper\": %zu, "
           "\"sizeof_pde\": %zu, \"sizeof_ekf\": %zu, \"sizeof_tfc\": %zu, \"sizeof_robot\": %zu, "
           "\"refined_stored\": %u, \"measured_ticks\": %d, \"ekf_updates_measured\": %u, "
           "\"ekf_rejected\": %u, \"pose_error_cm\": %.2f, \"search_units_measured\": %llu, "
           "\"searches_measured\": %u, \"cell_budget\": %u, \"frames_per_tick\": %d, "
           "\"sizeof_search\": %zu, \"tfc_arena_bytes\": %zu}\n",
           sizeof(ns_node_t), ns_node_arena_bytes(self_node.cfg.tiles_x, self_node.cfg.tiles_y),
           sizeof(ns_map_t), sizeof(ns_mapper_t), sizeof(ns_pde_t),
           sizeof(ns_ekf_t), sizeof(ns_tfc_t), sizeof(ns_robot_t), (unsigned)self_node.map.n_stored, measured,
           (unsigned)(self_robot.ekf.updates_applied - updates_before),
           (unsigned)self_robot.ekf.updates_rejected,
           hypot(self_robot.ekf.x_q / 65536.0 - x, self_robot.ekf.y_q / 65536.0 - y),
           (unsigned long long)(self_robot.tfc.search_cells - search_before),
           (unsigned)(self_robot.tfc.searches - searches_before),
           (unsigned)self_robot.tfc.cfg.cell_budget, n_rx, ns_tfc_search_bytes(),
           ns_robot_arena_bytes(self_node.cfg.tiles_x, self_node.cfg.tiles_y));
    return 0;
}
