"""`netsim compare`: mappers (ATOP, log-odds, Bresenham) and merges (SCC, mean) beside the paper."""

from __future__ import annotations

import argparse
from pathlib import Path

from netsim import api
from netsim.commands._common import add_json_flag, emit_json, positive_int
from netsim.commands._overrides import add_scenario_args, overrides_of
from netsim.commands._progress import add_progress_flag, progress_wanted
from netsim.reports.compare import format_text

NAME = "compare"
HELP = "ATOP/log-odds/Bresenham and SCC/mean on the same seeds, beside the paper"
DESCRIPTION = (
    "Run the scenario with each mapper (ATOP, log-odds, Bresenham; SCC merge) and with "
    "the mean merge (ATOP) on the same seeds; print TFRR, IoU, disagreement and "
    "consensus time beside the paper's (TFRR 98.2 % vs 58.4 %; mean never stabilises) "
    "and write compare.png + compare.json. --figures also draws the paper's Fig. 8 and "
    "Fig. 9 (IoU, disagreement, load, energy over time; coverage against normalised time "
    "with a logistic fit), each beside the value the paper states. On the firmware stack "
    "(--set stack.impl=firmware) log-odds and the mean merge, which the firmware lacks, run "
    "on the Python stack; compare.json's `stacks` says which ran where."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the scenario and its overrides, the seeds per variant and the output folder."""
    # no --seed: the runs take seeds 0 .. --seeds - 1
    add_scenario_args(p, "robots", "duration")
    p.add_argument("--seeds", type=positive_int, default=1, help="seeds per variant")
    p.add_argument("--out", type=Path, default=Path("out/compare"), help="output folder")
    p.add_argument("--figures", action="store_true",
                   help="also write the paper's Fig. 8/9 (fig9a_iou.png ... fig8_coverage.png) "
                        "and the coverage curve's logistic fit (needs --duration >= 6)")
    add_progress_flag(p)
    add_json_flag(p)


def run(args: argparse.Namespace) -> int:
    """Run the comparison and print the table."""
    rep = api.compare(args.out, seeds=args.seeds, scenario=args.scenario, robots=args.robots,
                      duration_s=args.duration, map_path=args.map,
                      progress=progress_wanted(args), sets=overrides_of(args),
                      figures=args.figures)
    if args.json:
        emit_json(rep)
    else:
        print(format_text(rep))
        print(f"wrote {', '.join(rep['files'])} to {rep['out']}")
    return 0
