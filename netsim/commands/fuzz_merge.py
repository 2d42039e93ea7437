"""`netsim fuzz-merge`: check a merge rule's lattice laws with hypothesis; exit 0 all hold, 1 not.

Exit 1 means a law is broken (with a checked, minimised counterexample); exit 0 means no
counterexample was found in the examples tried, which is evidence, not a proof.

A user's rule is given as PACKAGE.MODULE:FUNCTION (found on PYTHONPATH or in the current folder)
with the signature
`merge(local: bytes, remote: bytes) -> bytes` on 64-byte blocks (cell i = y*8 + x, cell byte =
occupied evidence << 4 | free evidence; bottom = 64 zero bytes); it must return 64 bytes.
"""

from __future__ import annotations

import argparse
from typing import Any

from netsim import api
from netsim.commands._common import add_json_flag, emit_json, positive_int
from netsim.reports.merge_laws import format_replay, format_text


def register(sub: Any) -> None:
    """Add the `fuzz-merge` command."""
    p = sub.add_parser(
        "fuzz-merge",
        help="check a merge rule's laws (idempotence, commutativity, ...) with hypothesis",
        description=(
            "Check idempotence, commutativity, associativity, identity, monotonicity "
            "(inflation: a merge never forgets evidence), convergence under "
            "loss/duplication/reordering/partitions, and version wrap on a merge rule. Each law "
            "is tried on a fixed list of small examples, then searched by hypothesis; a law is "
            "BROKEN with a minimal counterexample (hex bytes and a replay command in --json), or "
            "has no counterexample in the examples tried (a search, not a proof). A user rule is "
            "MODULE:FUNCTION, the module found on PYTHONPATH or in the current folder "
            "(mymodule.py beside you: --rule mymodule:merge), with merge(local: bytes, remote: "
            "bytes) -> bytes on 64-byte blocks (cell byte = occ << 4 | free, bottom = 64 zero "
            "bytes). Nothing is written to the current folder. "
            "Exit 0 if no law broke, 1 otherwise, 2 on bad input."
        ),
    )
    p.add_argument(
        "--rule",
        default="scc",
        help="scc | mean | lww (a known-broken last-writer-wins baseline) | "
        "MODULE:FUNCTION, MODULE from PYTHONPATH or the current folder (default: scc)",
    )
    p.add_argument("--examples", type=positive_int, default=200, help="examples per law")
    p.add_argument("--seed", type=int, default=0, help="seed of the search (deterministic)")
    p.add_argument(
        "--replay",
        metavar="JSON",
        help="check one law on one example instead of searching: the JSON object of a "
        "counterexample's `counterexample_data` (--json prints the whole command as `replay`); "
        "exit 1 if the law breaks on it, 0 if not",
    )
    add_json_flag(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the law checks (or one replay) and print the report."""
    if args.replay is not None:
        rep = api.fuzz_merge(args.rule, replay=args.replay)
        if args.json:
            emit_json(rep)
        else:
            print(format_replay(rep))
        return 1 if rep["broken"] else 0
    rep = api.fuzz_merge(args.rule, examples=args.examples, seed=args.seed)
    if args.json:
        emit_json(rep)
    else:
        print(format_text(rep))
    return 0 if rep["all_hold"] else 1
