"""Sweep throughput with 1 and 2 Dask workers (goal: >= 1.8x with 2).

Runs the same sweep of real, short simulations (randomized_clutter, 4 robots, 4 sim-s, 8
seeds) into a fresh folder once with --workers 1 and once with --workers 2, and prints
runs per second for each and the speed-up. Cluster start-up is excluded: the timer covers
the runs only (`wall_s` of `netsim.runs.sweep.run_sweep`). Usage:

    PYTHONPATH=. python benchmarks/bench_sweep.py [--runs 8] [--duration 4]
"""

import argparse
import os
import tempfile
import time
from pathlib import Path

from netsim.runs.sweep import read_rows, run_sweep

SWEEP = """
[sweep]
scenario = "randomized_clutter"
seeds = {runs}
[sweep.grid]
"swarm.robots" = [4]
"run.duration_s" = [{duration}]
"""


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--duration", type=float, default=4.0)
    args = ap.parse_args()
    print(f"bench_sweep: {args.runs} runs of randomized_clutter, 4 robots, {args.duration:g} sim-s;"
          f" {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f} at start")
    rates = {}
    with tempfile.TemporaryDirectory() as tmp:
        sweep_file = Path(tmp) / "bench.toml"
        sweep_file.write_text(SWEEP.format(runs=args.runs, duration=args.duration))
        for workers in (1, 2):
            t0 = time.perf_counter()
            rep = run_sweep(sweep_file, Path(tmp) / f"w{workers}", workers=workers,
                            progress=False)
            total = time.perf_counter() - t0
            assert rep["runs_ran"] == args.runs and rep["runs_failed"] == 0, rep
            rates[workers] = rep["runs_per_s"]
            cpu_s = float(read_rows(Path(tmp) / f"w{workers}" / "runs")["run_cpu_s"].sum())
            print(f"  workers={workers}: {rep['runs_ran']} runs in {rep['wall_s']:.2f} s of "
                  f"runs ({total:.2f} s with cluster start/stop and aggregation): "
                  f"{rep['runs_per_s']:.3f} runs/s; run CPU {cpu_s:.2f} s, "
                  f"effective parallelism {cpu_s / rep['wall_s']:.2f}")
    print(f"  speed-up 2 vs 1 workers: {rates[2] / rates[1]:.2f}x (goal >= 1.8x); "
          f"load average {os.getloadavg()[0]:.2f} at end")


if __name__ == "__main__":
    main()
