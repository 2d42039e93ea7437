"""`netsim run`: run one scenario; write summary, traces, figures (and a GIF for short runs)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from netsim import api, provenance
from netsim.commands._common import add_json_flag, emit_json
from netsim.commands._progress import add_progress_flag, progress_wanted
from netsim.scenario import DISSEMINATIONS, FIRMWARE_SUPPORTS, MAPPERS, MERGES, STACKS


def add_scenario_args(p: argparse.ArgumentParser) -> None:
    """Add SCENARIO and the overrides `run` takes (compare has its own: --seeds, no --seed)."""
    p.add_argument("scenario", nargs="?", default=None,
                   help="built-in name (see `netsim scenarios`) or .toml path")
    p.add_argument("--map", default=None, help="ROS map_server YAML (for real_map)")
    p.add_argument("--robots", type=int, default=None, help="number of robots (1..255)")
    p.add_argument("--duration", type=float, default=None, help="simulated seconds")
    p.add_argument("--seed", type=int, default=None, help="the run's seed (>= 0)")


def register(sub: Any) -> None:
    """Add the `run` command."""
    p = sub.add_parser(
        "run",
        help="run one scenario and write its results and figures",
        description=(
            "Run one scenario (default randomized_clutter) with a progress bar on stderr; "
            "write summary.json, timeseries.parquet, packets.parquet, maps.png (ground truth "
            "beside the merged maps), disagreement.png, curves.png (IoU, disagreement, bytes on "
            "air, energy), contact_graph.png, and run.gif for short runs. "
            f"Stacks: {FIRMWARE_SUPPORTS} (another pair exits 2 before anything runs). "
            "Ctrl-C stops the run (exit 130)."
        ),
    )
    add_scenario_args(p)
    p.add_argument("--stack", choices=STACKS, default=None,
                   help="protocol implementation (firmware: mapper atop or bresenham, merge scc)")
    p.add_argument("--mapper", choices=MAPPERS, default=None, help="mapper")
    p.add_argument("--merge", choices=MERGES, default=None, help="merge rule")
    p.add_argument("--dissemination", choices=DISSEMINATIONS, default=None,
                   help="dissemination policy")
    p.add_argument("--out", type=Path, default=Path("out/run"), help="output folder")
    p.add_argument("--gif", action=argparse.BooleanOptionalAction, default=None,
                   help=f"write run.gif (default: for runs <= {api.GIF_MAX_SIM_S:g} sim-s)")
    add_progress_flag(p)
    add_json_flag(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the scenario and print its summary."""
    cfg = api.load(args.scenario, map=args.map, robots=args.robots, duration=args.duration,
                   seed=args.seed, stack=args.stack, mapper=args.mapper, merge=args.merge,
                   dissemination=args.dissemination)
    try:
        rep = api.run(cfg, args.out, progress=progress_wanted(args), gif=args.gif)
    except KeyboardInterrupt:
        raise KeyboardInterrupt(
            f"interrupted before the run finished; {args.out} may hold an incomplete set of "
            "files (run again to redo it)"
        ) from None
    if args.json:
        emit_json({**rep, **provenance(cfg.stack.impl)})
        return 0
    s = rep["summary"]
    print(f"run: {cfg.name}, {s.get('robots')} robots, {s.get('sim_s')} sim-s in "
          f"{s.get('wall_s')} s (x{s.get('real_time_factor')} real time)")
    for key in ("iou", "tfrr", "coverage", "disagreement_final", "consensus_time_s",
                "packet_bytes_p50", "packet_bytes_p95", "packet_bytes_max", "packets_sent",
                "packets_delivered", "collisions", "measured_B_s", "consensus_lower_bound_s",
                "state_consensus_time_s", "update_latency_p95_s", "update_latency_bound_p95_s"):
        print(f"  {key}: {s.get(key)}")
    for key in ("consensus_reason", "consensus_bound_note"):
        if s.get(key):
            print(f"  {key}: {s[key]}")
    print(f"wrote {', '.join(rep['files'])} to {rep['out']}")
    return 0
