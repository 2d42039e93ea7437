/*
 * Host driver for benchmarks/bench_firmware.py: one robot's 20 Hz tick under callgrind.
 * Two robots circle in a 4 m x 4 m room with a round pillar; each tick casts 16 radial IR
 * beams (range 80 cm, fine-cell units). After a warm-up, every measured call of
 * bench_one_tick() runs one ns_node_tick (16 beams + one encode) and merges the two frames
 * the peer sent since the last tick. Floats appear only here, in the simulated world.
 * Usage: bench_tick WARMUP_TICKS MEASURED_TICKS; prints sizes of the node's parts.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "ns_node.h"

#define N_BEAMS 16
#define RANGE_CM 80.0
#define SIDE_CM 400.0

static ns_node_t self_node;
static ns_node_t peer_node;
static uint8_t tx[NS_CFG_MAX_FRAME_BYTES];
static uint8_t rx[2][NS_CFG_MAX_FRAME_BYTES];
static size_t rx_len[2];

/* Distance from (x, y) along angle a to the room's walls or the pillar, capped at RANGE_CM. */
static double cast_cm(double x, double y, double a, int *hit)
{
    double d;
    for (d = 0.0; d < RANGE_CM; d += 0.5) {
        double px = x + d * cos(a);
        double py = y + d * sin(a);
        double cx = px - 200.0;
        double cy = py - 250.0;
        if (px < 5.0 || py < 5.0 || px > SIDE_CM - 5.0 || py > SIDE_CM - 5.0 ||
            cx * cx + cy * cy < 30.0 * 30.0) {
            *hit = 1;
            return d;
        }
    }
    *hit = 0;
    return RANGE_CM;
}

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

void bench_one_tick(const ns_beam_t *beams, const ns_pose_t *pose);

/* What callgrind measures: exactly one tick of the robot's protocol pipeline. */
__attribute__((noinline)) void bench_one_tick(const ns_beam_t *beams, const ns_pose_t *pose)
{
    size_t len = 0;
    check(ns_node_tick(&self_node, 0, pose, beams, N_BEAMS, tx, sizeof tx, &len), "tick");
    check(ns_node_on_packet(&self_node, rx[0], rx_len[0], 0), "merge 0");
    check(ns_node_on_packet(&self_node, rx[1], rx_len[1], 0), "merge 1");
}

int main(int argc, char **argv)
{
    ns_node_config_t cfg;
    ns_beam_t beams[N_BEAMS];
    ns_pose_t pose;
    int warm = argc > 1 ? atoi(argv[1]) : 200;
    int measured = argc > 2 ? atoi(argv[2]) : 50;
    int k;
    check(ns_node_config_default(&cfg, 1, 25, 25), "config");
    check(ns_node_init(&self_node, &cfg), "init");
    cfg.robot_id = 2;
    check(ns_node_init(&peer_node, &cfg), "init peer");
    for (k = 0; k < warm + measured; k++) {
        size_t len = 0;
        peer_ticks(k);
        scan(k, 0.0, beams, &pose);
        if (k < warm) {
            check(ns_node_tick(&self_node, 0, &pose, beams, N_BEAMS, tx, sizeof tx, &len),
                  "warm tick");
            check(ns_node_on_packet(&self_node, rx[0], rx_len[0], 0), "warm merge");
            check(ns_node_on_packet(&self_node, rx[1], rx_len[1], 0), "warm merge");
        } else {
            bench_one_tick(beams, &pose);
        }
    }
    printf("{\"sizeof_node\": %zu, \"sizeof_map\": %zu, \"sizeof_mapper\": %zu, "
           "\"sizeof_pde\": %zu, \"refined_stored\": %u, \"measured_ticks\": %d}\n",
           sizeof(ns_node_t), sizeof(ns_map_t), sizeof(ns_mapper_t), sizeof(ns_pde_t),
           (unsigned)self_node.map.n_stored, measured);
    return 0;
}
