/*
 * Host driver for the instruction count of one ns_tfc_command call under callgrind:
 *   valgrind --tool=callgrind --toggle-collect='bench_tfc_*' bench_tfc WARMUP CYCLES
 * A robot circles in a 4 m x 4 m room with a round pillar (bench_tick.c's world) and maps it
 * with 16 radial 80 cm IR beams on the default 25 x 25-tile node. Each measured cycle maps one
 * tick, then calls the controller twice on that map with the default TfcConfig:
 * bench_tfc_replan() at a tick where the replanning period has elapsed (two frontier
 * searches at most: clear cells, then any free cell) and bench_tfc_steer() one tick later
 * (target still a frontier: no search, only the forces). Two neighbours are reported.
 * Floats in the world model are the simulator's; the controller's are its own.
 * With a third argument "open" the whole 4 m x 4 m map is first carved free (no frontier
 * anywhere: every search runs to the bfs_max_cells bound twice, the worst case).
 * Usage: bench_tfc WARMUP_TICKS MEASURED_CYCLES [open]; prints the searches and path lengths.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define BENCH_PROG "bench_tfc"
#include "bench_driver.h"
#include "bench_room.h"
#include "ns_nbr.h"
#include "ns_tfc.h"

#define N_BEAMS 16
#define PI_D 3.14159265358979

static ns_node_t node;
static uint64_t node_arena[NS_NODE_STATIC_ARENA_WORDS];
static ns_tfc_t tfc;
static uint64_t tfc_arena[NS_TFC_STATIC_ARENA_WORDS];
static uint8_t tx[NS_CFG_MAX_FRAME_BYTES];

typedef struct {
    ns_tfc_pose_t pose;
    ns_tfc_real_t ranges_m[N_BEAMS]; /* Q16.16 (ns_tfc.h) */
    uint8_t hits[N_BEAMS];
    ns_tfc_real_t angles_rad[N_BEAMS];
    ns_tfc_point_t nbrs[2];
    ns_tfc_real_t v;
    ns_tfc_real_t omega;
} call_t;

/* Tick k: the robot on a 120 cm circle about the centre, heading along the tangent; map the
 * beams into the node and fill the controller's inputs. */
static void world_tick(int k, call_t *c)
{
    ns_beam_t beams[N_BEAMS];
    ns_pose_t pose;
    size_t len;
    double t = 0.01 * k;
    double x = 200.0 + 120.0 * cos(t);
    double y = 200.0 + 120.0 * sin(t);
    double th = t + PI_D / 2.0;
    int i;
    for (i = 0; i < N_BEAMS; i++) {
        int hit;
        double a = 2.0 * PI_D * i / N_BEAMS;
        double d = cast_cm(x, y, th + a, &hit);
        beams[i].x0 = (int32_t)x;
        beams[i].y0 = (int32_t)y;
        beams[i].x1 = (int32_t)(x + d * cos(th + a));
        beams[i].y1 = (int32_t)(y + d * sin(th + a));
        beams[i].hit = (uint8_t)hit;
        c->ranges_m[i] = q16(d / 100.0);
        c->hits[i] = (uint8_t)hit;
        c->angles_rad[i] = q16(a);
    }
    pose.x_cm = (int32_t)x;
    pose.y_cm = (int32_t)y;
    pose.heading = (int32_t)(th / (2.0 * PI_D) * 256.0) & 255;
    check(ns_node_tick(&node, 0, &pose, beams, N_BEAMS, tx, sizeof tx, &len), "node tick");
    c->pose.x_m = q16(x / 100.0);
    c->pose.y_m = q16(y / 100.0);
    c->pose.heading_rad = q16(th);
    c->nbrs[0].x_m = c->pose.x_m + q16(0.3);
    c->nbrs[0].y_m = c->pose.y_m - q16(0.5);
    c->nbrs[1].x_m = q16(2.0);
    c->nbrs[1].y_m = q16(2.0);
}

/* Every fine row of the map swept by a max-range beam: all cells known free. */
static void carve_open(void)
{
    ns_beam_t beams[NS_CFG_MAX_BEAMS];
    ns_pose_t pose = {0, 0, 0};
    size_t len;
    int32_t side = NS_CFG_MAP_TILES_X * 16;
    int32_t y = 0;
    while (y < NS_CFG_MAP_TILES_Y * 16) {
        size_t n = 0;
        for (; y < NS_CFG_MAP_TILES_Y * 16 && n < NS_CFG_MAX_BEAMS; y++, n++) {
            beams[n].x0 = 0;
            beams[n].y0 = y;
            beams[n].x1 = side - 1;
            beams[n].y1 = y;
            beams[n].hit = 0;
        }
        check(ns_node_tick(&node, 0, &pose, beams, n, tx, sizeof tx, &len), "carve");
    }
}

__attribute__((noinline)) void bench_tfc_replan(uint32_t tick, call_t *c);
__attribute__((noinline)) void bench_tfc_steer(uint32_t tick, call_t *c);

__attribute__((noinline)) void bench_tfc_replan(uint32_t tick, call_t *c)
{
    check(ns_tfc_command(&tfc, &node, tick, &c->pose, c->ranges_m, c->hits, c->angles_rad,
                         N_BEAMS, c->nbrs, 2, &c->v, &c->omega),
          "command (replan)");
}

__attribute__((noinline)) void bench_tfc_steer(uint32_t tick, call_t *c)
{
    check(ns_tfc_command(&tfc, &node, tick, &c->pose, c->ranges_m, c->hits, c->angles_rad,
                         N_BEAMS, c->nbrs, 2, &c->v, &c->omega),
          "command (steer)");
}

int main(int argc, char **argv)
{
    ns_node_config_t ncfg;
    ns_tfc_config_t tcfg;
    call_t c;
    int warmup = arg_count(argc, argv, 1, 200, "WARMUP_TICKS");
    int cycles = arg_count(argc, argv, 2, 20, "MEASURED_CYCLES");
    int k;
    int i;
    uint32_t tick = 0;
    unsigned long path_sum = 0;
    unsigned steer_searches = 0;
    size_t scratch = 0;
    check(ns_node_config_default(&ncfg, 1, NS_CFG_MAP_TILES_X, NS_CFG_MAP_TILES_Y), "config");
    check(ns_node_init(&node, &ncfg, node_arena, sizeof node_arena), "node init");
    check(ns_tfc_config_default(&tcfg), "tfc config");
    check(ns_tfc_init(&tfc, &tcfg, tfc_arena, sizeof tfc_arena), "tfc init");
    for (k = 0; k < warmup; k++) {
        world_tick(k, &c);
    }
    if (argc > 3 && strcmp(argv[3], "open") == 0) {
        carve_open();
    }
    for (i = 0; i < cycles; i++, k++) {
        uint32_t before;
        world_tick(k, &c);
        tick += tcfg.replan_every_ticks;
        bench_tfc_replan(tick, &c);
        path_sum += tfc.path_len;
        before = tfc.searches;
        bench_tfc_steer(tick + 1u, &c);
        steer_searches += tfc.searches - before;
    }
    check(ns_tfc_scratch_bytes(&scratch), "scratch");
    printf("bench_tfc: %d cycles after %d warm-up ticks: %u searches in replan calls, %u in "
           "steer calls, mean path %.1f cells, done %u\n",
           cycles, warmup, (unsigned)tfc.searches - steer_searches, steer_searches,
           cycles ? (double)path_sum / cycles : 0.0, (unsigned)tfc.done);
    printf("bench_tfc: sizeof(ns_tfc_t) %zu B, search scratch %zu B, sizeof(ns_nbr_table_t) "
           "%zu B\n",
           sizeof(ns_tfc_t), scratch, sizeof(ns_nbr_table_t));
    return 0;
}
