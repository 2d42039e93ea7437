"""`netsim channel`: the channel-only experiment (N Poisson senders, one sink, one MAC)."""

from __future__ import annotations

import argparse
import json

from netsim import provenance
from netsim.engine.channel import ChannelConfig, run_channel
from netsim.engine.mac import mac_names
from netsim.engine.radio import radio_names

NAME = "channel"
HELP = "channel-only MAC experiment (throughput vs offered load)"
DESCRIPTION = (
    "N Poisson senders offering G frames per frame time in total, all in range "
    "of each other and of one passive sink. Load counts new frames only."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the MAC, the senders, the offered load, the frame and the run's length and seed."""
    p.add_argument("--mac", required=True, help=f"one of {mac_names()}")
    p.add_argument("--nodes", type=int, default=50, help="number of senders (default 50)")
    p.add_argument("--load", type=float, required=True, help="offered load G (frames/frame time)")
    p.add_argument("--frame-bytes", type=int, default=110, help="payload bytes (default 110)")
    p.add_argument("--sense-delay-us", type=int, default=20, help="CSMA sensing delay (20)")
    p.add_argument("--duration", type=float, default=10.0, help="simulated seconds (default 10)")
    p.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    p.add_argument(
        "--radio",
        default=None,
        help=f"one of {radio_names()} (default: the MAC's own radio, else espnow-v1)",
    )
    p.add_argument("--engine", action="store_true", help="force the event engine (no fast path)")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")


def run(args: argparse.Namespace) -> int:
    """Run the channel experiment and print its figures."""
    cfg = ChannelConfig(
        mac=args.mac,
        nodes=args.nodes,
        load=args.load,
        frame_bytes=args.frame_bytes,
        sense_delay_us=args.sense_delay_us,
        duration_s=args.duration,
        seed=args.seed,
        radio=args.radio,
        fast=not args.engine,
    )
    res = run_channel(cfg)
    if args.json:
        # the channel-only experiment runs no protocol stack: "stack" is null
        print(json.dumps({**res, **provenance(None)}, sort_keys=True))
    else:
        th = res["theory_throughput"]
        th_s = f" (theory {th:.4f})" if th is not None else ""
        print(
            f"{res['mac']}: G={res['offered_load']:g} S={res['throughput']:.4f}{th_s} "
            f"frames sent {res['frames_sent']} ok {res['frames_ok']} "
            f"collided {res['collision_fraction']:.1%} [{res['radio']}, {res['path']} path, "
            f"frame {res['frame_time_us']} us, {res['nodes']} nodes]"
        )
    return 0
