"""Full-stack simulation speed: N robots running the whole on-robot stack on the engine.

Each robot runs IR scan -> BA-EKF -> sensing -> protocol node (ATOP, PDE, SCC merge) -> TFC
at 20 Hz, with the radio delivering every frame to the robots in range (`run_simulation`,
default scenario). Density is fixed at the default's 40 robots per 2 m x 2 m room: the arena
side grows with sqrt(N), obstacles with the area. Robots hold still for the first second
(gyro calibration), so runs shorter than ~2 s under-state the moving cost. The largest case
is 254 robots, the most the protocol addresses (robot ids are one byte, 255 reserved).

Prints, per N: simulated seconds per wall second and per CPU second (the process's own CPU
time: steadier than wall time on a shared host), wall milliseconds per robot per simulated
second, frames delivered per simulated second; then a profile of one case (self time grouped
by module, and the top functions). Figures only; nothing is asserted.

    PYTHONPATH=. python benchmarks/bench_full.py [--stack firmware] [--quick]
    PYTHONPATH=. python benchmarks/bench_full.py --robots 40 160 --duration 3 2
"""

from __future__ import annotations

import argparse
import cProfile
import math
import pstats
import sys
import time
from pathlib import Path

from netsim.runs.engine_run import run_simulation
from netsim.scenario import SimConfig, build_config, load_scenario

BASE_ROBOTS = 40
BASE_SIDE_M = 2.0  # the default room: 40 robots in 2 m x 2 m is the density kept
# 640 robots cannot run: a robot id is one byte on the wire (0..254; 255 is reserved), so
# 254 robots is the largest swarm the protocol addresses.
DEFAULT_CASES = ((40, 3.0), (160, 2.0), (254, 1.5))
QUICK_CASES = ((40, 2.0), (160, 1.25))


def scenario(n: int, duration_s: float, stack: str, seed: int = 0) -> SimConfig:
    """Return the default scenario with n robots at the fixed density, for duration_s."""
    cfg = load_scenario(None, robots=n, duration=duration_s, stack=stack, seed=seed)
    data = cfg.to_dict()
    scale = n / BASE_ROBOTS
    side = round(BASE_SIDE_M * math.sqrt(scale), 2)
    arena = data["arena"]
    arena["width_m"] = arena["height_m"] = side
    arena["obstacles"] = max(1, round(arena["obstacles"] * scale))
    arena["thin_obstacles"] = max(0, round(arena["thin_obstacles"] * scale))
    return build_config(data, f"bench_full n={n}")


def run_case(n: int, duration_s: float, stack: str) -> dict[str, float]:
    """Run one case and return its speed figures."""
    cfg = scenario(n, duration_s, stack)
    cpu0 = time.process_time()
    wall0 = time.perf_counter()
    result = run_simulation(cfg)
    wall_s = time.perf_counter() - wall0
    cpu_s = time.process_time() - cpu0
    s = result.summary
    return {
        "robots": n, "sim_s": duration_s, "wall_s": wall_s, "cpu_s": cpu_s,
        "speed": duration_s / wall_s,
        "ms_per_robot_s": 1000 * wall_s / (n * duration_s),
        "delivered_per_s": s["packets_delivered"] / duration_s,
        "side_m": cfg.arena.width_m,
    }


def _module(filename: str) -> str:
    """Group a profile entry: repo modules by dotted path, others by package."""
    if filename.startswith("~") or filename.startswith("<"):
        return "builtins (C)"
    p = Path(filename)
    parts = p.with_suffix("").parts
    for root in ("protocol", "netsim"):
        if root in parts:
            i = len(parts) - 1 - parts[::-1].index(root)
            return ".".join(parts[i:])
    if "site-packages" in parts:
        return parts[parts.index("site-packages") + 1]
    return p.name


def profile_case(n: int, duration_s: float, stack: str, top: int = 20) -> None:
    """Profile one case and print self time by module and the top functions."""
    cfg = scenario(n, duration_s, stack)
    prof = cProfile.Profile()
    prof.enable()
    run_simulation(cfg)
    prof.disable()
    stats = pstats.Stats(prof)
    raw = stats.stats  # type: ignore[attr-defined]
    total = sum(v[2] for v in raw.values()) or 1.0
    by_module: dict[str, float] = {}
    for (filename, _line, _name), v in raw.items():
        key = _module(filename)
        by_module[key] = by_module.get(key, 0.0) + v[2]
    print(f"\nprofile: {n} robots, {duration_s} s simulated, stack {stack} "
          f"(cProfile, {total:.2f} s self time in all; profiling slows Python ~2x)")
    print(f"{'module':36s} {'self s':>8s} {'share':>7s}")
    for key, t in sorted(by_module.items(), key=lambda kv: -kv[1])[:top]:
        print(f"{key:36s} {t:8.2f} {100 * t / total:6.1f}%")
    print(f"\n{'function':60s} {'calls':>9s} {'self s':>8s} {'share':>7s}")
    rows = sorted(raw.items(), key=lambda kv: -kv[1][2])[:top]
    for (filename, line, name), v in rows:
        label = f"{_module(filename)}:{line}({name})"
        print(f"{label[:60]:60s} {v[1]:9d} {v[2]:8.2f} {100 * v[2] / total:6.1f}%")


def main(argv: list[str] | None = None) -> int:
    """Run the cases and print the table and the profile."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stack", choices=("python", "firmware"), default="python")
    ap.add_argument("--robots", type=int, nargs="+",
                    help="robot counts, 1..254 (default 40 160 254)")
    ap.add_argument("--duration", type=float, nargs="+",
                    help="simulated seconds, one per --robots entry (or one for all)")
    ap.add_argument("--quick", action="store_true", help="40 and 160 robots, shorter runs")
    ap.add_argument("--profile-robots", type=int, default=40,
                    help="robot count of the profiled case (0: no profile)")
    ap.add_argument("--profile-duration", type=float, default=3.0)
    args = ap.parse_args(argv)
    if args.stack == "firmware":
        try:
            import netsim._firmware  # noqa: F401
        except ImportError:
            print("--stack firmware: the binding netsim._firmware is not built "
                  "(python firmware/binding/build_ffi.py)", file=sys.stderr)
            return 2
    cases = list(QUICK_CASES if args.quick else DEFAULT_CASES)
    if args.robots:
        durations = args.duration or [c[1] for c in DEFAULT_CASES][:1] * len(args.robots)
        if len(durations) == 1:
            durations = durations * len(args.robots)
        if len(durations) != len(args.robots):
            ap.error("--duration: give one value, or one per --robots entry")
        cases = list(zip(args.robots, durations, strict=True))
    print(f"full stack ({args.stack}), default scenario at {BASE_ROBOTS} robots per "
          f"{BASE_SIDE_M:g} m x {BASE_SIDE_M:g} m")
    print(f"{'robots':>6s} {'arena m':>8s} {'sim s':>6s} {'wall s':>8s} {'sim s/wall s':>12s} "
          f"{'sim s/CPU s':>11s} {'ms/robot/sim s':>15s} {'frames rx/sim s':>16s}")
    for n, d in cases:
        r = run_case(n, d, args.stack)
        print(f"{n:6d} {r['side_m']:8.2f} {d:6.2f} {r['wall_s']:8.2f} {r['speed']:12.3f} "
              f"{d / r['cpu_s']:11.3f} {r['ms_per_robot_s']:15.2f} {r['delivered_per_s']:16.0f}",
              flush=True)
    if args.profile_robots:
        profile_case(args.profile_robots, args.profile_duration, args.stack)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
