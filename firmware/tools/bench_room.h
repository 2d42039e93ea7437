/*
 * The benchmark world bench_tick.c and bench_tfc.c share: a 4 m x 4 m room with a round pillar
 * (radius 30 cm at (200, 250) cm) and 80 cm IR beams. Host-only (doubles and libm), included
 * by the two drivers so that both measure the same room.
 */
#ifndef NS_BENCH_ROOM_H
#define NS_BENCH_ROOM_H

#include <math.h>

#define RANGE_CM 80.0
#define SIDE_CM 400.0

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

#endif /* NS_BENCH_ROOM_H */
