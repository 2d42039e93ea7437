"""Coverage over time on clutter_40 with the firmware stack, and the controller's search work.

Runs the scenario (40 robots, 4 m x 4 m randomized clutter) with `--stack firmware` for a
short simulated time and prints the mean per-robot coverage at fixed times, the union
coverage at the end. Issue 17 asks that the budgeted, incremental search
explore no slower than the unbudgeted one: run this on both trees with the same seeds and
compare the rows (decision 0891 records the figures). Nothing is asserted.

`--cell-budget N` runs the controllers with TfcConfig.cell_budget = N instead of the default
(an experiment knob: the scenario files have no key for it), e.g. 10000000 for a search that
never spreads over ticks, to tell the budget's effect from the other changes.

Usage: python benchmarks/bench_tfc_coverage.py [--duration S] [--seeds K] [--first-seed S]
       [--cell-budget N] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from netsim.runs.engine_run import run_simulation
from netsim.scenario import load_scenario, with_overrides

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "clutter_40.toml"
TIMES_S = (15.0, 30.0, 45.0, 60.0, 90.0, 120.0)


def _at(ts: Any, col: str, t_s: float) -> float | None:
    rows = ts[ts["t_s"] <= t_s + 1e-9]
    return None if rows.empty else float(rows[col].iloc[-1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0, help="simulated seconds (60)")
    ap.add_argument("--seeds", type=int, default=1, help="seeds 1..K (1)")
    ap.add_argument("--first-seed", type=int, default=1, help="the first seed (1)")
    ap.add_argument("--cell-budget", type=int, default=None,
                    help="TfcConfig.cell_budget for every robot (default: TfcConfig's)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)
    if args.cell_budget is not None:
        import dataclasses
        import functools

        from netsim.runs import swarm
        if "cell_budget" not in {f.name for f in dataclasses.fields(swarm.TfcConfig)}:
            ap.error("--cell-budget: this tree's TfcConfig has no cell_budget")
        swarm.TfcConfig = functools.partial(swarm.TfcConfig,  # type: ignore[misc]
                                            cell_budget=args.cell_budget)
    base = load_scenario(str(SCENARIO), duration=args.duration)
    rows = []
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        cfg = with_overrides(base, seed=seed, stack="firmware")
        t0 = time.perf_counter()
        r = run_simulation(cfg)
        wall = time.perf_counter() - t0
        ts = r.timeseries
        row: dict[str, Any] = {
            "seed": seed, "wall_s": round(wall, 1), "cell_budget": args.cell_budget,
            "coverage": {str(t): _at(ts, "coverage", t) for t in TIMES_S if t <= args.duration},
            "coverage_final": float(r.summary["coverage"]),
            "coverage_union_final": float(r.summary.get("coverage_union", float("nan")))}
        rows.append(row)
        if not args.json:
            cov = "  ".join(f"t={t}s {v:.3f}" for t, v in row["coverage"].items()
                            if v is not None)
            print(f"seed {seed}: {cov}  final {row['coverage_final']:.3f} "
                  f"(union {row['coverage_union_final']:.3f})  {wall:.0f} s wall",
                  flush=True)
    if args.json:
        print(json.dumps({"scenario": "clutter_40", "stack": "firmware",
                          "duration_s": args.duration, "runs": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
