"""`netsim scenarios`: list the built-in scenarios with a one-line description each."""

from __future__ import annotations

import argparse
from typing import Any

from netsim import api
from netsim.commands._common import add_json_flag, emit_json


def register(sub: Any) -> None:
    """Add the `scenarios` command."""
    p = sub.add_parser(
        "scenarios",
        help="list the built-in scenarios",
        description="List the built-in scenarios (scenarios/*.toml), one line each.",
    )
    p.add_argument("--schema", action="store_true", help="also print every scenario key")
    add_json_flag(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """List scenarios (and the schema with --schema)."""
    items = api.list_scenarios()
    if args.json:
        out: dict[str, Any] = {"scenarios": [{"name": n, "description": d} for n, d in items]}
        if args.schema:
            out["schema"] = api.scenario_schema()
        emit_json(out)
        return 0
    width = max(len(n) for n, _ in items)
    for name, desc in items:
        print(f"{name:<{width}}  {desc}")
    if args.schema:
        print()
        for line in api.scenario_schema():
            print(line)
    return 0
