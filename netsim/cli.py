"""The `netsim` command line: a thin dispatcher over netsim.commands.<name> modules.

Each command module declares its name, help, description, arguments and `run`; one function,
`netsim.commands.add_command`, makes its subcommand (netsim/commands/__init__.py lists the
names). Errors a user can cause raise `UsageError`; they print one line on stderr and exit
with code 2, never a traceback. Ctrl-C (SIGINT) prints one line and exits with 130 (128 +
SIGINT, as shells do).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from netsim import __version__
from netsim.commands import add_command
from netsim.errors import UsageError

# Listed explicitly (not discovered) so that the command set is visible and deterministic.
COMMAND_MODULES: tuple[str, ...] = (
    "scenarios", "budget", "channel", "fuzz_merge", "run", "sweep", "compare", "forged"
)


def build_parser() -> argparse.ArgumentParser:
    """Build the top-level parser with every registered command."""
    parser = argparse.ArgumentParser(prog="netsim", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"netsim {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        add_command(sub, importlib.import_module(f"netsim.commands.{name}"))
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line and return its exit code."""
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if getattr(args, "func", None) is None:
            parser.print_help()
            return 2
        return int(args.func(args))
    except UsageError as exc:
        print(f"netsim {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        # A command that knows what was kept says so in the exception (netsim.runs.sweep).
        command = _command_name(argv)
        print(f"netsim{command}: {exc or 'interrupted'}", file=sys.stderr)
        return 130


def _command_name(argv: Sequence[str] | None) -> str:
    """Return " COMMAND" for messages, from the arguments (the parser may not have finished)."""
    args = sys.argv[1:] if argv is None else list(argv)
    names = {n.replace("_", "-") for n in COMMAND_MODULES}
    return next((f" {a}" for a in args if a in names), "")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
