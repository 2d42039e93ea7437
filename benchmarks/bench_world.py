"""Time per 20 Hz tick of the world (IR scan of every robot + one physics step).

Usage: PYTHONPATH=. python benchmarks/bench_world.py [--ticks N] [--no-profile]

(The full stack on the engine is timed by benchmarks/bench_full.py.)

Arena: the rebuilt 40-robot lab hall (6 m x 4 m + vestibule, 1 cm raster); robots deployed
as a cluster at 8 cm pitch around the centre, each driving at 8 cm/s with a seeded turn rate
that changes every second. Sensor: 8 beams, 30 cm range (the defaults). Figures are wall
clock on this machine (``cpu ms``: process CPU time per tick, less sensitive to other load);
the profile shows where the time goes for the largest swarm.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import platform
import pstats
import statistics
import time
from pathlib import Path

import numpy as np

from netsim.world.arena import lab_hall_arena
from netsim.world.world import World, place_robots

# Profile lines name files relative to the repository root.
REPO = Path(__file__).resolve().parent.parent

TICK_S = 0.05


def run(n_robots: int, ticks: int, seed: int = 1) -> dict[str, float]:
    arena = lab_hall_arena()
    world = World(arena, place_robots(arena, n_robots, seed), seed)
    rng = np.random.default_rng(seed)
    commands = np.column_stack([np.full(n_robots, 0.08), rng.uniform(-1.5, 1.5, n_robots)])
    scan_s, step_s = [], []
    cpu0 = time.process_time()
    for k in range(ticks):
        if k % 20 == 0:
            commands[:, 1] = rng.uniform(-1.5, 1.5, n_robots)
        t0 = time.perf_counter()
        world.scan_all()
        t1 = time.perf_counter()
        world.step(TICK_S, commands)
        t2 = time.perf_counter()
        scan_s.append(t1 - t0)
        step_s.append(t2 - t1)
    cpu_s = time.process_time() - cpu0
    total = [a + b for a, b in zip(scan_s, step_s, strict=True)]
    return {
        "robots": n_robots,
        "ticks": ticks,
        "tick_ms_mean": 1e3 * statistics.fmean(total),
        "tick_ms_median": 1e3 * statistics.median(total),
        "scan_ms_mean": 1e3 * statistics.fmean(scan_s),
        "step_ms_mean": 1e3 * statistics.fmean(step_s),
        "cpu_ms_mean": 1e3 * cpu_s / ticks,
        "realtime_factor": TICK_S / statistics.fmean(total),
        "collisions": int(world.collision_counts.sum()),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=100)
    parser.add_argument("--no-profile", action="store_true")
    args = parser.parse_args()
    print(f"bench_world: python {platform.python_version()}, numpy {np.__version__}, "
          f"{platform.machine()}")
    print(f"{'robots':>6} {'ticks':>5} {'tick ms':>8} {'median':>8} {'scan ms':>8} "
          f"{'step ms':>8} {'cpu ms':>8} {'x realtime':>10} {'collisions':>10}")
    for n in (40, 160, 640):
        r = run(n, args.ticks)
        print(f"{r['robots']:>6} {r['ticks']:>5} {r['tick_ms_mean']:>8.2f} "
              f"{r['tick_ms_median']:>8.2f} {r['scan_ms_mean']:>8.2f} {r['step_ms_mean']:>8.2f} "
              f"{r['cpu_ms_mean']:>8.2f} {r['realtime_factor']:>10.1f} {r['collisions']:>10}")
    if not args.no_profile:
        prof = cProfile.Profile()
        prof.enable()
        run(640, max(10, args.ticks // 4))
        prof.disable()
        out = io.StringIO()
        pstats.Stats(prof, stream=out).sort_stats("tottime").print_stats(10)
        lines = [ln for ln in out.getvalue().splitlines() if ln.strip()]
        print("profile, 640 robots (top 10 by own time):")
        start = next(i for i, ln in enumerate(lines) if ln.lstrip().startswith("ncalls"))
        for ln in lines[start:start + 11]:
            print("  " + ln.replace(str(REPO) + "/", ""))


if __name__ == "__main__":
    main()
