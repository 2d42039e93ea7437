"""`netsim fuzz-merge`: check a merge rule's lattice laws with hypothesis; exit 0 all hold, 1 not.

A user's rule is given as PACKAGE.MODULE:FUNCTION with the signature
`merge(local: bytes, remote: bytes) -> bytes` on 64-byte blocks (cell i = y*8 + x, cell byte =
occupied evidence << 4 | free evidence; bottom = 64 zero bytes); it must return 64 bytes.
"""

from __future__ import annotations

import argparse
from typing import Any

from netsim import api
from netsim.commands._common import add_json_flag, emit_json, positive_int
from netsim.reports.merge_laws import format_text


def register(sub: Any) -> None:
    """Add the `fuzz-merge` command."""
    p = sub.add_parser(
        "fuzz-merge",
        help="check a merge rule's laws (idempotence, commutativity, ...) with hypothesis",
        description=(
            "Check idempotence, commutativity, associativity, identity, convergence under "
            "loss/duplication/reordering/partitions, and version wrap on a merge rule, printing "
            "each law held or broken with the shrunk minimal counterexample. A user rule is "
            "PACKAGE.MODULE:FUNCTION with merge(local: bytes, remote: bytes) -> bytes on 64-byte "
            "blocks (cell byte = occ << 4 | free, bottom = 64 zero bytes). "
            "Exit 0 if all laws hold, 1 otherwise, 2 on bad input."
        ),
    )
    p.add_argument(
        "--rule",
        default="scc",
        help="scc | mean | lww (a known-broken last-writer-wins baseline) | "
        "PACKAGE.MODULE:FUNCTION (default: scc)",
    )
    p.add_argument("--examples", type=positive_int, default=200, help="examples per law")
    p.add_argument("--seed", type=int, default=0, help="seed of the search (deterministic)")
    add_json_flag(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the law checks and print the report."""
    rep = api.fuzz_merge(args.rule, examples=args.examples, seed=args.seed)
    if args.json:
        emit_json(rep)
    else:
        print(format_text(rep))
    return 0 if rep["all_hold"] else 1
