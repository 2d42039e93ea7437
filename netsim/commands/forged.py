"""`netsim forged`: the forged-robot study (issue 7, docs/auth.md): a scenario with forgers."""

from __future__ import annotations

import argparse
from pathlib import Path

from netsim import api
from netsim.commands._common import add_json_flag, emit_json
from netsim.runs.forged import ATTACKS


def _robot_ids(text: str) -> tuple[int, ...]:
    """Parse comma-separated robot ids (an argparse type); range checks are the spec's."""
    try:
        return tuple(int(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"got {text!r}; allowed comma-separated robot ids, e.g. 0,3") from None


NAME = "forged"
HELP = "run a scenario with forging, replaying and garbage-sending transmitters"
DESCRIPTION = (
    "Put a forging transmitter on each of the --forgers robots; each tick it adds one "
    "attack frame (cycling the --attacks: saturate, replay, garbage) to its robot's "
    "own. Prints the run's headline figures and, per honest robot, the worst share "
    "of map tiles blacked out (>= 60 of 64 cells at occ 15). The scenario schema has "
    "no adversary section: the forgers and defences are given here. docs/auth.md has "
    "the attacks and the measured figures."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the scenario, the forgers and their attacks, the defences, the run's length and seed."""
    p.add_argument("scenario", nargs="?", default="forged_robot",
                   help="built-in name or .toml path (default forged_robot)")
    p.add_argument("--forgers", type=_robot_ids, default=(0,),
                   help="comma-separated robot ids (default 0)")
    p.add_argument("--attacks", default=",".join(ATTACKS), help=f"subset of {ATTACKS}")
    p.add_argument("--auth", choices=("on", "off"), default="off",
                   help="every honest node seals and checks frames (default off)")
    p.add_argument("--clip", choices=("on", "off"), default="off",
                   help="receive-side plausibility caps (netsim_protocol.plausibility defaults)")
    p.add_argument("--insider", action="store_true",
                   help="the forger holds the key (needs --auth on)")
    p.add_argument("--duration", type=float, default=None, help="simulated seconds")
    p.add_argument("--seed", type=int, default=None, help="the run's seed (>= 0)")
    p.add_argument("--out", type=Path, default=None, help="write the summary JSON here too")
    add_json_flag(p)


def run(args: argparse.Namespace) -> int:
    """Run the study and print its summary."""
    rep = api.forged(args.scenario, forgers=args.forgers,
                     attacks=tuple(a for a in args.attacks.split(",") if a),
                     auth=args.auth == "on", clip=args.clip == "on", insider=args.insider,
                     duration_s=args.duration, seed=args.seed, out_file=args.out)
    if args.json:
        emit_json(rep)
    else:
        for key in sorted(rep):
            print(f"{key}: {rep[key]}")
    return 0
