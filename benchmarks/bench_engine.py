"""Engine throughput: N robots at 20 Hz, each broadcasting a 110-byte frame every tick.

Fixed density (one robot per 4 m^2 on a jittered 2 m grid, so the area grows with N), unit
disk 4 m (about 12 neighbours inside the swarm), non-persistent CSMA (sense delay 20 us) on
ESP-NOW v1, placeholder compute costs, a stub protocol that sends zeros and counts what it
hears, receptions not traced (counters only). Prints simulated seconds per wall second,
engine timers (decision 0954) per wall second, and a profile summary of the N = 40 run.

    PYTHONPATH=. python benchmarks/bench_engine.py [--quick]
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import time

import numpy as np

from netsim.engine import ArrayGeometry, EngineConfig, MacConfig, Simulation, UnitDisk


class StubAgent:
    """A trivial protocol: one 110-byte frame per tick, count what arrives."""

    def __init__(self) -> None:
        self.heard = 0

    def on_tick(self, now_us: int) -> list[bytes]:
        return [bytes(110)]

    def on_frame(self, frame: bytes, now_us: int, rssi_dbm: float) -> None:
        self.heard += 1


def build(n: int, mac: str = "csma", seed: int = 1) -> Simulation:
    side = int(np.ceil(np.sqrt(n)))
    rng = np.random.default_rng(seed)
    grid = np.array([(2.0 * (i % side), 2.0 * (i // side)) for i in range(n)])
    pos = grid + rng.uniform(-0.5, 0.5, (n, 2))
    cfg = EngineConfig(
        mac=MacConfig(kind=mac, sense_delay_us=20),
        loss=UnitDisk(range_m=4.0),
        seed=seed,
        trace_receptions=False,
    )
    return Simulation(cfg, ArrayGeometry(pos), [StubAgent() for _ in range(n)])


def measure(n: int, sim_s: float, mac: str, repeat: int) -> dict[str, float]:
    # Best of `repeat` identical runs (same seed, same trace): the host is shared, and the
    # minimum is the least disturbed measurement. CPU time is printed next to wall time.
    wall = cpu = float("inf")
    for _ in range(repeat):
        sim = build(n, mac)
        eid0 = next(sim.env._eid)
        t0, c0 = time.perf_counter(), time.process_time()
        sim.run(int(sim_s * 1e6))
        wall = min(wall, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
        events = next(sim.env._eid) - eid0 - 1
    s = sim.summary()
    rx = s["rx_delivered"] + s["rx_collided"] + s["rx_rx_busy_tx"]
    return {
        "n": n,
        "sim_s": sim_s,
        "wall_s": wall,
        "speed": sim_s / wall,
        "cpu_speed": sim_s / cpu,
        "events": events,
        "events_per_s": events / wall,
        "frames": s["frames_sent"],
        "rx_per_frame": rx / max(1, s["frames_sent"]),
        "delivered_frac": s["rx_delivered"] / max(1, rx),
        "us_per_robot_s": wall / sim_s / n * 1e6,
    }


def profile_summary(n: int, sim_s: float, mac: str) -> None:
    sim = build(n, mac)
    prof = cProfile.Profile()
    prof.enable()
    sim.run(int(sim_s * 1e6))
    prof.disable()
    st = pstats.Stats(prof)
    groups: dict[str, float] = {}
    total = 0.0
    for (file, _line, func), (_cc, _nc, tt, _ct, _callers) in st.stats.items():  # type: ignore[attr-defined]
        total += tt
        if "simpy" in file:
            key = "simpy event loop (step/heap)"
        elif file.endswith("engine/events.py"):
            key = "engine event scheduling (call_at)"
        elif file.endswith("engine/medium.py"):
            key = f"medium.{func}"
        elif file.endswith("engine/mac.py"):
            key = "MAC state machines"
        elif file.endswith("engine/clock.py"):
            key = "robot tasks (tick, compute)"
        elif file.endswith("engine/simulation.py") or file.endswith("engine/trace.py"):
            key = "frame hand-over + trace lists"
        elif file.endswith("bench_engine.py"):
            key = "stub agent (on_tick/on_frame)"
        else:
            key = "other (builtins, numpy, lists)"
        groups[key] = groups.get(key, 0.0) + tt
    print(f"profile (N={n}, {mac}, {sim_s:g} s simulated; share of profiled self time):")
    for key, tt in sorted(groups.items(), key=lambda kv: -kv[1]):
        print(f"  {100.0 * tt / total:5.1f} %  {key}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter runs")
    ap.add_argument("--mac", default="csma")
    ap.add_argument("--repeat", type=int, default=3, help="best of this many runs")
    args = ap.parse_args()
    plan = [(40, 20.0), (160, 5.0), (640, 2.0)]
    if args.quick:
        plan = [(40, 4.0), (160, 1.0), (640, 0.5)]
    print(f"engine benchmark: {args.mac}, ESP-NOW v1, 110 B / 50 ms, 4 m unit disk, 4 m^2/robot")
    print(
        f"{'N':>5} {'sim s':>6} {'wall s':>7} {'sim s/wall s':>12} {'(cpu)':>8} {'events':>8} "
        f"{'events/s':>9} {'frames':>7} {'rx/frame':>8} {'deliv':>6} {'us wall/robot/sim s':>20}"
    )
    for n, sim_s in plan:
        r = measure(n, sim_s, args.mac, args.repeat)
        print(
            f"{r['n']:>5} {r['sim_s']:>6g} {r['wall_s']:>7.2f} {r['speed']:>11.1f}x "
            f"{r['cpu_speed']:>7.1f}x {r['events']:>8.0f} {r['events_per_s']:>9.0f} "
            f"{r['frames']:>7.0f} {r['rx_per_frame']:>8.1f} {r['delivered_frac']:>6.1%} "
            f"{r['us_per_robot_s']:>20.0f}"
        )
    profile_summary(40, 2.0 if args.quick else 5.0, args.mac)


if __name__ == "__main__":
    main()
