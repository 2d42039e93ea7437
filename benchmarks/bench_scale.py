"""Scale benchmark (issue 13): clutter_40's density from 40 to 1000 robots, three stacks.

Every case is `clutter_40` (2.5 robots per m^2: 40 robots in 4 m x 4 m, 48 obstacles and 24
thin poles) with the arena side grown by sqrt(N / 40) and the obstacles with the area, so
1000 robots run in 20 m x 20 m. What is timed is `duration` simulated seconds after the
start-up: the build (world, swarm, engine) and the first `--startup` simulated seconds (the
gyro calibration, robots holding still) are run but not counted; the result tables and the
summary after the last sample are not counted either. Times are the process's CPU time
(steadier than wall time on a shared host), each case in its own child process so that its
peak RSS is its own.

Per case it prints simulated seconds per CPU second; for the full stacks the CPU per robot-tick
(every robot's 20 Hz tick in the timed window), split into the robots' own C calls
(`ns_robot_tick`, `ns_robot_on_packet`, `ns_bind_deliver`: the thread's CPU time,
`thread_time_ns`, read around each call; the two reads cost about 1.4 us of CPU per call
here, half of it counted as C) and everything else, the simulator's share; frames delivered
per simulated second; peak RSS. Per stack, alpha: the least-squares slope of log(CPU per
simulated second) against log(N). The stacks:

- `firmware`: `--stack firmware` (the C robot through cffi);
- `python`: `--stack python` (the reference stack);
- `engine`: the bare engine (`netsim.engine.Simulation`): the scenario's world as the
  geometry (the same placement and walls), radio, MAC, timing and range; the robots hold
  still at their deployment poses, and each tick sends one frame of the stack's
  `budget_bytes` and counts what it hears.

A case the run's own limits refuse (e.g. a map larger than the firmware binding holds) is
printed as skipped with the reason; it does not stop the others. Figures only, nothing
asserted (never a timed test).

    PYTHONPATH=. python benchmarks/bench_scale.py                       # everything (hours)
    PYTHONPATH=. python benchmarks/bench_scale.py --sizes 40 160 --duration 10 \
        --stacks firmware engine
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
BASE_ROBOTS = 40
BASE_SIDE_M = 4.0  # clutter_40: 40 robots in 4 m x 4 m
STACKS = ("firmware", "python", "engine")
SIZES = (40, 160, 640, 1000)
#: The C entry points a robot's own code runs in (the firmware stack's robot code).
C_CALLS = ("ns_robot_tick", "ns_robot_on_packet", "ns_bind_deliver", "ns_bind_tick")


def scenario(n: int, stack: str, sim_s: float, seed: int = 1) -> Any:
    """clutter_40 with n robots at its density, for sim_s simulated seconds."""
    from netsim.scenario import build_config, load_scenario

    impl = "python" if stack == "engine" else stack
    cfg = load_scenario("clutter_40", robots=n, duration=sim_s, stack=impl, seed=seed)
    data = cfg.to_dict()
    scale = n / BASE_ROBOTS
    arena = data["arena"]
    arena["width_m"] = arena["height_m"] = round(BASE_SIDE_M * math.sqrt(scale), 3)
    arena["obstacles"] = max(1, round(arena["obstacles"] * scale))
    arena["thin_obstacles"] = max(0, round(arena["thin_obstacles"] * scale))
    return build_config(data, f"bench_scale n={n}")


class _Timed:
    """A cffi lib seen through a proxy that sums the CPU time spent inside chosen calls."""

    def __init__(self, lib: Any, names: tuple[str, ...]) -> None:
        self._lib = lib
        self.ns = 0
        self.calls = 0
        for name in names:
            if hasattr(lib, name):
                setattr(self, name, self._wrap(getattr(lib, name)))

    def _wrap(self, fn: Any) -> Any:
        # CPU time, not wall time: on a shared host a call's wall time includes the time the
        # process waited for a core.
        clock = time.thread_time_ns

        def timed(*args: Any) -> Any:
            t0 = clock()
            r = fn(*args)
            self.ns += clock() - t0
            self.calls += 1
            return r
        return timed

    def __getattr__(self, name: str) -> Any:
        return getattr(self._lib, name)


def _instrument() -> _Timed | None:
    """Route the firmware agents' C calls through a timing proxy (None: no binding)."""
    import importlib

    try:
        from netsim.cstack import binding
    except ImportError:
        return None
    if not binding.available():
        return None
    timed = _Timed(binding.need_lib(), C_CALLS)
    for mod_name in ("netsim.agents.firmware", "netsim.cstack.reception"):
        try:
            mod = importlib.import_module(mod_name)
        except ImportError:
            continue
        if hasattr(mod, "need_lib"):
            mod.need_lib = lambda: timed  # type: ignore[attr-defined]
        if hasattr(mod, "lib"):
            mod.lib = timed  # type: ignore[attr-defined]
    return timed


def run_stack(n: int, stack: str, sim_s: float, startup_s: float) -> dict[str, Any]:
    """One full-stack case, in this process: the timed window's figures."""
    from netsim.runs.engine_run import run_simulation

    cfg = scenario(n, stack, startup_s + sim_s)
    timed = _instrument() if stack == "firmware" else None
    marks: dict[str, float] = {}

    def progress(t_s: float, _wall_s: float) -> None:
        # Samples come every simulated second: the one at startup_s opens the window, the
        # last one (at the run's end) closes it, before the result tables are made.
        if abs(t_s - startup_s) < 1e-9:
            marks["cpu0"] = time.process_time()
            if timed is not None:
                marks["c0"] = timed.ns
        if abs(t_s - (startup_s + sim_s)) < 1e-9:
            marks["cpu1"] = time.process_time()
            if timed is not None:
                marks["c1"] = timed.ns

    t_build = time.process_time()
    result = run_simulation(cfg, progress=progress)
    total_cpu = time.process_time() - t_build
    if "cpu0" not in marks or "cpu1" not in marks:
        raise RuntimeError("the run's samples did not fall on the window's ends "
                           "(--startup and --duration must be whole seconds)")
    cpu_s = marks["cpu1"] - marks["cpu0"]
    ticks = result.ticks
    t0_us, t1_us = startup_s * 1e6, (startup_s + sim_s) * 1e6
    in_window = ticks[(ticks["start_us"] >= t0_us) & (ticks["start_us"] < t1_us)]
    robot_ticks = int(len(in_window))
    c_s = (marks["c1"] - marks["c0"]) / 1e9 if timed is not None else None
    rx = result.receptions
    rx_ok = rx[rx["outcome"] == "delivered"]
    pk = result.packets[["frame_id", "start_us"]]
    ok = rx_ok.merge(pk, on="frame_id")
    delivered = int(((ok["start_us"] >= t0_us) & (ok["start_us"] < t1_us)).sum())
    return {
        "cpu_s": cpu_s, "total_cpu_s": total_cpu, "robot_ticks": robot_ticks,
        "c_s": c_s, "delivered_per_s": delivered / sim_s,
        "side_m": cfg.arena.width_m,
    }


class _StubAgent:
    """The bare engine's robot: one frame of `size` bytes per tick, counts what it hears."""

    def __init__(self, size: int) -> None:
        self.frame = bytes(size)
        self.heard = 0

    def on_tick(self, now_us: int) -> list[bytes]:
        return [self.frame]

    def on_frame(self, frame: bytes, now_us: int, rssi_dbm: float) -> None:
        self.heard += 1


def run_engine(n: int, sim_s: float, startup_s: float) -> dict[str, Any]:
    """One bare-engine case: the scenario's world (placement, walls), radio, MAC and timing."""
    from netsim.engine import Simulation
    from netsim.runs.engine_run import engine_config
    from netsim.runs.swarm import build_world

    cfg = scenario(n, "engine", startup_s + sim_s)
    # The world is the geometry provider (positions and walls) as in a run; it is never
    # stepped, so the robots stay at their deployment poses.
    _arena, world = build_world(cfg)
    agents = [_StubAgent(cfg.stack.budget_bytes) for _ in range(n)]
    sim = Simulation(engine_config(cfg, n), world, agents)
    t_build = time.process_time()
    sim.run(int(startup_s * 1e6))
    d0 = sum(a.heard for a in agents)
    c0 = time.process_time()
    sim.run(int((startup_s + sim_s) * 1e6))
    cpu_s = time.process_time() - c0
    d1 = sum(a.heard for a in agents)
    return {
        "cpu_s": cpu_s, "total_cpu_s": time.process_time() - t_build,
        "robot_ticks": n * int(round(cfg.swarm.rate_hz * sim_s)), "c_s": None,
        "delivered_per_s": (d1 - d0) / sim_s, "side_m": cfg.arena.width_m,
    }


def child(stack: str, n: int, sim_s: float, startup_s: float) -> dict[str, Any]:
    """Run one case and return its figures, or the reason it cannot run."""
    from netsim_protocol.errors import LocalProtocolError

    from netsim.errors import UsageError

    out: dict[str, Any] = {"stack": stack, "n": n, "sim_s": sim_s}
    try:
        r = run_engine(n, sim_s, startup_s) if stack == "engine" else \
            run_stack(n, stack, sim_s, startup_s)
    except (UsageError, LocalProtocolError, MemoryError) as exc:
        out["skipped"] = f"{type(exc).__name__}: {exc}"
        return out
    out.update(r)
    # Linux: ru_maxrss is in KiB.
    out["peak_rss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return out


def alpha(rows: list[dict[str, Any]]) -> float | None:
    """Least-squares slope of log(CPU per simulated second) against log(N)."""
    pts = [(math.log(r["n"]), math.log(r["cpu_s"] / r["sim_s"])) for r in rows
           if "cpu_s" in r and r["cpu_s"] > 0]
    if len({x for x, _ in pts}) < 2:
        return None
    mx = sum(x for x, _ in pts) / len(pts)
    my = sum(y for _, y in pts) / len(pts)
    sxx = sum((x - mx) ** 2 for x, _ in pts)
    return sum((x - mx) * (y - my) for x, y in pts) / sxx


def _row(r: dict[str, Any]) -> str:
    ticks = r["robot_ticks"] or 1
    per_tick = 1e6 * r["cpu_s"] / ticks
    c = r.get("c_s")
    c_us = f"{1e6 * c / ticks:9.1f}" if c is not None else f"{'-':>9s}"
    out_us = f"{1e6 * (r['cpu_s'] - c) / ticks:9.1f}" if c is not None else f"{'-':>9s}"
    if r["stack"] == "python":
        out_us = f"{'(all)':>9s}"
    return (f"{r['stack']:>8s} {r['n']:5d} {r['side_m']:7.2f} {r['sim_s']:6.1f} "
            f"{r['cpu_s']:8.2f} {r['sim_s'] / r['cpu_s']:9.2f}x {per_tick:9.1f} {c_us} "
            f"{out_us} {r['delivered_per_s']:10.0f} {r['peak_rss_mib']:9.0f}")


def main(argv: list[str] | None = None) -> int:
    """Run the chosen cases, each in a child process, and print the table and alpha."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=list(SIZES),
                    help=f"robot counts (default {' '.join(map(str, SIZES))})")
    ap.add_argument("--stacks", nargs="+", choices=STACKS, default=list(STACKS))
    ap.add_argument("--duration", type=int, default=60,
                    help="timed simulated seconds after the start-up (whole seconds)")
    ap.add_argument("--startup", type=int, default=1,
                    help="simulated seconds run before the timing starts (whole seconds; "
                         "the gyro calibration is the first 1 s)")
    ap.add_argument("--child", nargs=2, metavar=("STACK", "N"), help=argparse.SUPPRESS)
    ap.add_argument("--json", action="store_true", help="also print one JSON line per case")
    args = ap.parse_args(argv)
    if args.duration < 1 or args.startup < 1:
        ap.error("--duration and --startup: whole simulated seconds >= 1 (the run samples "
                 "every second and the window's ends are samples)")
    if args.child:
        stack, n = args.child[0], int(args.child[1])
        print(json.dumps(child(stack, n, float(args.duration), float(args.startup))))
        return 0
    print(f"scale benchmark: clutter_40's density ({BASE_ROBOTS} robots per {BASE_SIDE_M:g} m x "
          f"{BASE_SIDE_M:g} m), {args.duration} s timed after {args.startup} s of start-up, "
          "CPU time")
    print(f"{'stack':>8s} {'N':>5s} {'side m':>7s} {'sim s':>6s} {'CPU s':>8s} "
          f"{'sim/CPU':>10s} {'us/tick':>9s} {'C us':>9s} {'sim us':>9s} {'rx/sim s':>10s} "
          f"{'RSS MiB':>9s}")
    done: dict[str, list[dict[str, Any]]] = {s: [] for s in args.stacks}
    skipped: list[str] = []
    for stack in args.stacks:
        for n in args.sizes:
            cmd = [sys.executable, str(Path(__file__).resolve()), "--child", stack, str(n),
                   "--duration", str(args.duration), "--startup", str(args.startup)]
            p = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
            lines = [ln for ln in p.stdout.splitlines() if ln.startswith("{")]
            if p.returncode != 0 or not lines:
                tail = (p.stderr.strip().splitlines() or [f"exit {p.returncode}"])[-1]
                skipped.append(f"{stack} N={n}: the child failed (exit {p.returncode}): {tail}")
                print(f"{stack:>8s} {n:5d}  failed: {tail}", flush=True)
                continue
            r = json.loads(lines[-1])
            if args.json:
                print(lines[-1])
            if "skipped" in r:
                skipped.append(f"{stack} N={n}: {r['skipped']}")
                print(f"{stack:>8s} {n:5d}  skipped: {r['skipped']}", flush=True)
                continue
            done[stack].append(r)
            print(_row(r), flush=True)
    print("\nus/tick: CPU per robot-tick in the window; C us: inside the robots' own C calls; "
          "sim us: the rest (the simulator's share; the Python stack's robots are Python)")
    for stack, rows in done.items():
        a = alpha(rows)
        sizes = " ".join(str(r["n"]) for r in rows)
        print(f"alpha ({stack}, CPU per sim s against N over N = {sizes or 'none'}): "
              + ("needs two sizes" if a is None else f"{a:.3f}"))
    not_run = [n for n in SIZES if n not in args.sizes]
    if not_run or set(args.stacks) != set(STACKS):
        print("not run: " + ", ".join(
            [f"N={n}" for n in not_run] + [f"stack {s}" for s in STACKS if s not in args.stacks]))
    for line in skipped:
        print(f"skipped: {line}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
