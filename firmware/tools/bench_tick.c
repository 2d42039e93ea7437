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
 * the world (and in the controller's doubles).
 * Usage: bench_tick WARMUP_TICKS MEASURED_TICKS; prints sizes of the node's parts.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "bench_room.h"
#include "ns_node.h"
#include "ns_robot.h"

#define N_BEAMS 16

static ns_node_t self_node;
static uint64_t self_arena[NS_NODE_STATIC_ARENA_WORDS];
static ns_robot_t self_robot;
static ns_node_t peer_node;
static uint64_t peer_arena[NS_NODE_STATIC_ARENA_WORDS];
static uint8_t tx[NS_CFG_MAX_FRAME_BYTES];
static uint8_t rx[2][NS_CFG_MAX_FRAME_BYTES];
static size_t rx_len[2];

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

static void check(ns_err_t err, const char *what)
{
    if (err != NS_OK) {
        fprintf(stderr, "bench_tick: %s failed: %d\n", what, (int)err);
        exit(1);
    }
}

/* The peer's two frames (it ticks twice per our tick only in the sense of two senders'
 * worth of input: we take its last two frames). */
static void peer_ticks(int k)
{
    ns_beam_t beams[N_BEAMS];
    ns_pose_t pose;
    int j;
    for (j = 0; j < 2; j++) {
        scan(2 * k + j, 3.0, beams, &pose);
        check(ns_node_tick(&peer_node, 0, &pose, beams, N_BEAMS, rx[j], sizeof rx[j],
                           &rx_len[j]),
              "peer tick");
    }
}

/* One tick's sensor read of the measured robot: it moves along a circle of radius 120 cm
 * about the room centre, heading along the tangent; ranges are measured from its true pose. */
typedef struct {
    int32_t cm_q[N_BEAMS];
    int32_t mm[N_BEAMS];
    double m[N_BEAMS];
    uint8_t hit[N_BEAMS];
    int32_t ds_q;
    int32_t dth_q;
} sensors_t;

#define PI_D 3.14159265358979
#define STEP_RAD 0.01

static int32_t q16(double v) { return (int32_t)lround(v * 65536.0); }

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
        s->m[i] = d / 100.0;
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
    double v = 0.0;
    double w = 0.0;
    check(ns_robot_tick(&self_robot, 0, s->ds_q, s->ds_q, s->dth_q, s->cm_q, s->mm, s->m, s->hit,
                        NULL, tx, sizeof tx, &len, &v, &w),
          "tick");
    check(ns_robot_on_packet(&self_robot, rx[0], rx_len[0], 0), "merge 0");
    check(ns_robot_on_packet(&self_robot, rx[1], rx_len[1], 0), "merge 1");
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
    int warm = argc > 1 ? atoi(argv[1]) : 200;
    int measured = argc > 2 ? atoi(argv[2]) : 50;
    int k;
    uint32_t updates_before = 0;
    check(ns_node_config_default(&cfg, 1, 25, 25), "config");
    check(ns_node_init(&self_node, &cfg, self_arena, sizeof self_arena), "init");
    cfg.robot_id = 2;
    check(ns_node_init(&peer_node, &cfg, peer_arena, sizeof peer_arena), "init peer");
    rcfg.n_beams = N_BEAMS;
    for (k = 0; k < N_BEAMS; k++) {
        rcfg.ekf_angles_crad_q[k] = q16(2.0 * PI_D * k / N_BEAMS * 100.0);
        rcfg.sense_angles_crad_q[k] = rcfg.ekf_angles_crad_q[k];
        rcfg.tfc_angles_rad[k] = 2.0 * PI_D * k / N_BEAMS;
    }
    rcfg.max_range_mm = (int32_t)(RANGE_CM * 10.0);
    rcfg.envelope_cm = 5;
    rcfg.calibration_ticks = 0;
    rcfg.nbr_max_age_ms = 2000;
    /* EkfConfig(max_range_cm=80) with the default CostModel, as netsim.cstack converts it. */
    check(ns_ekf_config_default(&ecfg, q16(RANGE_CM)), "ekf config");
    check(ns_tfc_config_default(&tcfg), "tfc config");
    read_sensors(0, &sens, &x, &y, &th);
    /* sd 0.5 cm, 0.01 rad: FixedEkf's defaults (variances 0.25 cm^2, 1 crad^2). */
    check(ns_robot_init(&self_robot, &rcfg, &ecfg, &tcfg, &self_node, q16(x), q16(y), q16(th * 100.0),
                        q16(0.25), q16(1.0)),
          "robot init");
    for (k = 0; k < warm + measured; k++) {
        peer_ticks(k);
        read_sensors(k, &sens, &x, &y, &th);
        if (k == warm) {
            updates_before = self_robot.ekf.updates_applied;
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
           "\"ekf_rejected\": %u, \"pose_error_cm\": %.2f}\n",
           sizeof(ns_node_t), ns_node_arena_bytes(self_node.cfg.tiles_x, self_node.cfg.tiles_y),
           sizeof(ns_map_t), sizeof(ns_mapper_t), sizeof(ns_pde_t),
           sizeof(ns_ekf_t), sizeof(ns_tfc_t), sizeof(ns_robot_t), (unsigned)self_node.map.n_stored, measured,
           (unsigned)(self_robot.ekf.updates_applied - updates_before),
           (unsigned)self_robot.ekf.updates_rejected,
           hypot(self_robot.ekf.x_q / 65536.0 - x, self_robot.ekf.y_q / 65536.0 - y));
    return 0;
}
