"""`netsim sweep`: a resumable parameter sweep on Dask; see netsim/runs/sweep.py for the format."""

from __future__ import annotations

import argparse
from pathlib import Path

from netsim import api
from netsim.commands._common import add_json_flag, emit_json, positive_int
from netsim.commands._overrides import add_set_flag, overrides_of
from netsim.commands._progress import add_progress_flag, add_verbosity_flags, progress_wanted
from netsim.runs.sweep import resolve_sweep

NAME = "sweep"
HELP = "run a parameter sweep (product of lists x seeds) on Dask, resumable"
DESCRIPTION = (
    "Run every combination of the sweep file's parameter lists for every seed on Dask "
    "distributed (a LocalCluster, or --scheduler ADDRESS). Each finished run is written "
    "at once to OUT/runs/<hash>.parquet; re-running skips finished runs, also after a "
    "kill or Ctrl-C. Ends with OUT/table.csv and OUT/figure.png. Exit 0 if every run "
    "succeeded, 1 if some failed, 2 on bad input, 130 when interrupted."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the sweep file, the output folder, and where the runs go (workers or a scheduler)."""
    p.add_argument("sweep_file", metavar="SWEEP.toml",
                   help="the sweep file, or a built-in sweep's name (see `netsim scenarios`)")
    p.add_argument("--out", type=Path, default=None, help="results folder (default out/<name>)")
    p.add_argument("--workers", type=positive_int, default=2, help="local worker processes")
    p.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler")
    add_set_flag(p)
    add_progress_flag(p)
    add_verbosity_flags(p)
    add_json_flag(p)


def run(args: argparse.Namespace) -> int:
    """Run or resume the sweep and print what happened."""
    sweep_file = resolve_sweep(args.sweep_file)
    out = args.out or Path("out") / sweep_file.stem
    rep = api.sweep(sweep_file, out, workers=args.workers, scheduler=args.scheduler,
                    progress=progress_wanted(args), sets=overrides_of(args))
    if args.json:
        emit_json(rep)
    else:
        print(f"sweep {rep['sweep']}: {rep['runs_total']} runs, {rep['runs_skipped']} already "
              f"done, {rep['runs_ran']} ran, {rep['runs_failed']} failed in {rep['wall_s']} s")
        for e in rep["errors"]:
            print(f"  failed {e['run_id']}: {e['error']}")
        if args.verbose and "table.csv" in rep["files"]:
            import pandas as pd

            print(pd.read_csv(Path(rep["out"]) / "table.csv").to_string(index=False))
        elif rep.get("table") and not args.quiet:
            print(rep["table"])
        print(f"wrote {', '.join(rep['files'])} in {rep['out']}")
    return 1 if rep["runs_failed"] else 0
