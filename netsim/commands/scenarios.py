"""`netsim scenarios`: list the built-in scenarios with a one-line description each."""

from __future__ import annotations

import argparse
from typing import Any

from netsim import __version__, api
from netsim.commands._common import add_json_flag, emit_json
from netsim.scenario import builtin_sweeps

NAME = "scenarios"
HELP = "list the built-in scenarios"
DESCRIPTION = (
    "List the built-in scenarios, one line each, then the built-in sweeps "
    "(`netsim sweep NAME`)."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add --schema (print every scenario key too) and --json."""
    p.add_argument("--schema", action="store_true", help="also print every scenario key")
    add_json_flag(p)


def run(args: argparse.Namespace) -> int:
    """List scenarios (and the schema with --schema)."""
    items = api.list_scenarios()
    sweeps = list(builtin_sweeps())
    if args.json:
        out: dict[str, Any] = {
            "scenarios": [{"name": n, "description": d} for n, d in items],
            "sweeps": sweeps,
            "netsim_version": __version__,
        }
        if args.schema:
            out["schema"] = api.scenario_schema()
        emit_json(out)
        return 0
    width = max(len(n) for n, _ in items)
    for name, desc in items:
        print(f"{name:<{width}}  {desc}")
    print(f"sweeps (netsim sweep NAME): {', '.join(sweeps)}")
    if args.schema:
        print()
        for line in api.scenario_schema():
            print(line)
    return 0
