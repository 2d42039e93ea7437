"""`netsim run`: run one scenario; write summary, traces, figures (and a GIF for short runs)."""

from __future__ import annotations

import argparse
from pathlib import Path

from netsim import api, provenance
from netsim.commands._common import add_json_flag, emit_json
from netsim.commands._overrides import Shorthand, add_scenario_args, overrides_of
from netsim.commands._progress import add_progress_flag, add_verbosity_flags, progress_wanted
from netsim.reports.summary_text import format_summary
from netsim.scenario import DISSEMINATIONS, FIRMWARE_SUPPORTS, MAPPERS, MERGES, STACKS

NAME = "run"
HELP = "run one scenario and write its results and figures"
DESCRIPTION = (
    "Run one scenario (default randomized_clutter) with a progress bar on stderr; "
    "write summary.json, timeseries.parquet, packets.parquet, maps.png (ground truth "
    "beside the merged maps), disagreement.png, curves.png (IoU, disagreement, bytes on "
    "air, energy), contact_graph.png, and run.gif for short runs. "
    f"Stacks: {FIRMWARE_SUPPORTS} (another pair exits 2 before anything runs). "
    "Ctrl-C stops the run (exit 130)."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the scenario and its overrides, the stack's choices and the outputs."""
    add_scenario_args(p, "robots", "duration", "seed")
    p.add_argument("--stack", choices=STACKS, default=None, action=Shorthand,
                   help="protocol implementation (firmware: mapper atop or bresenham, merge scc)")
    p.add_argument("--mapper", choices=MAPPERS, default=None, action=Shorthand, help="mapper")
    p.add_argument("--merge", choices=MERGES, default=None, action=Shorthand, help="merge rule")
    p.add_argument("--dissemination", choices=DISSEMINATIONS, default=None, action=Shorthand,
                   help="dissemination policy")
    p.add_argument("--out", type=Path, default=Path("out/run"), help="output folder")
    p.add_argument("--gif", action=argparse.BooleanOptionalAction, default=None,
                   help=f"write run.gif (default: for runs <= {api.GIF_MAX_SIM_S:g} sim-s)")
    p.add_argument("--pcap", type=Path, default=None, metavar="FILE",
                   help="also write every frame on air as pcapng (simulated time from 0, each "
                   "receiver's outcome as a packet comment) in its radio's framing; open it in "
                   "Wireshark with protocol/wireshark/netsim.lua (decision 0850)")
    add_progress_flag(p)
    add_verbosity_flags(p)
    add_json_flag(p)


def run(args: argparse.Namespace) -> int:
    """Run the scenario and print its summary."""
    cfg = api.load(args.scenario, map=args.map, robots=args.robots, duration=args.duration,
                   seed=args.seed, stack=args.stack, mapper=args.mapper, merge=args.merge,
                   dissemination=args.dissemination, sets=overrides_of(args))
    try:
        rep = api.run(cfg, args.out, progress=progress_wanted(args), gif=args.gif,
                      pcap=args.pcap)
    except KeyboardInterrupt:
        raise KeyboardInterrupt(
            f"interrupted before the run finished; {args.out} may hold an incomplete set of "
            "files (run again to redo it)"
        ) from None
    if args.json:
        emit_json({**rep, **provenance(cfg.stack.impl)})
        return 0
    if not args.quiet:
        # A map arena says which map and scale the run used (the scenario's name alone hides it).
        where = f" on {rep['arena']}" if cfg.arena.kind == "map" else ""
        print(format_summary(rep["summary"], f"{cfg.name}{where}", every_key=args.verbose))
    print(f"wrote {', '.join(rep['files'])} to {rep['out']}")
    if "pcap" in rep:
        print(f"wrote {rep['pcap_frames']} frames to {rep['pcap']}")
    return 0
