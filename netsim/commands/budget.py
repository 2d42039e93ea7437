"""`netsim budget`: does a scenario's traffic fit its radio? Exit 0 fits, 1 not, 2 bad input."""

from __future__ import annotations

import argparse
from pathlib import Path

from netsim import api
from netsim.commands._common import add_json_flag, emit_json
from netsim.commands._overrides import Shorthand, add_scenario_args, overrides_of
from netsim.engine.radio import radio_names
from netsim.reports.budget import DEFAULT_MAX_UTILISATION, format_text
from netsim.scenario import DISSEMINATIONS

NAME = "budget"
HELP = "packet budget: packet sizes vs MTU, airtime vs capacity, firmware size"
DESCRIPTION = (
    "Work out from the radio's frame layout whether the scenario's traffic fits: "
    "packet sizes vs MTU, per-robot bytes/s, airtime utilisation vs capacity, the share "
    "of ticks whose packet is deferred, and (when built) firmware flash and static RAM "
    "vs an ESP32-S3; then the channel load of each dissemination policy while exploring "
    "and at consistency, beacons included (decision 0870). The report names the "
    "collision domain it assumed and where that came from. Exit 0 fits, 1 does not (any "
    "cause, the MTU included), 2 bad input."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the scenario and its overrides, the PHY rate, the fit threshold, measured sizes, auth."""
    add_scenario_args(p, "robots", "rate", "budget")
    p.add_argument(
        "--radio", default=None, help=f"one of {radio_names()} (default: the scenario's)"
    )
    p.add_argument("--dissemination", choices=DISSEMINATIONS, default=None, action=Shorthand,
                   help="the policy marked * in the per-policy table (= --set "
                        "stack.dissemination=NAME; the verdict is the exploring worst case, the "
                        "same for all)")
    p.add_argument(
        "--phy-mbps", type=float, default=1.0, help="802.11b PHY rate for ESP-NOW (1, 2, 5.5, 11)"
    )
    p.add_argument(
        "--max-utilisation", type=float, default=None,
        help=f"load/capacity that still fits (default {DEFAULT_MAX_UTILISATION:g}: below "
             "saturation, where CSMA broadcasts collide often)",
    )
    p.add_argument(
        "--domain-robots", type=int, default=None,
        help="robots in one collision domain (default: from radio.range_m and the arena)",
    )
    p.add_argument(
        "--all-in-range", action="store_true",
        help="every robot hears every other: one collision domain (the paper's lab hall)",
    )
    p.add_argument(
        "--packets",
        type=Path,
        default=None,
        help="packets.parquet from `netsim run`: use its measured packet sizes",
    )
    p.add_argument(
        "--auth",
        action="store_true",
        help="authenticated frames: count the 14 B counter + tag inside the budget",
    )
    add_json_flag(p)


def run(args: argparse.Namespace) -> int:
    """Print the budget report; exit 0 when it fits, 1 when it does not."""
    rep = api.budget(
        args.scenario,
        radio=args.radio,
        robots=args.robots,
        rate_hz=args.rate,
        budget_bytes=args.budget,
        map_path=args.map,
        phy_mbps=args.phy_mbps,
        max_utilisation=args.max_utilisation,
        packets_path=args.packets,
        domain_robots=args.domain_robots,
        all_in_range=args.all_in_range,
        auth=args.auth,
        sets=overrides_of(args),
    )
    if args.json:
        emit_json(rep)
    else:
        print(format_text(rep))
    return 0 if rep["fits"] else 1
