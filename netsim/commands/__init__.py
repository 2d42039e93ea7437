"""The `netsim` commands: one module each, made into a subcommand in one place (`add_command`).

A command module declares what its subcommand is and does:

- `NAME`: the subcommand (`fuzz-merge`, not the module's `fuzz_merge`);
- `HELP`: the one line `netsim --help` lists; `DESCRIPTION`: the text of `netsim NAME --help`;
- `add_arguments(parser)`: its own arguments, in the order `--help` lists them;
- `run(args) -> int`: the command itself, taking the parsed namespace, returning the exit code.

A new command is one module plus its name in `netsim.cli.COMMAND_MODULES`.
"""

from __future__ import annotations

import argparse
from types import ModuleType


def add_command(subparsers: argparse._SubParsersAction, module: ModuleType) -> None:
    """Add `module`'s subcommand to `subparsers`, its arguments and `func` (its `run`)."""
    register = getattr(module, "register", None)
    if register is not None:
        # A module that still adds its own parser (fuzz_merge, whose file another change holds).
        register(subparsers)
        return
    parser = subparsers.add_parser(module.NAME, help=module.HELP, description=module.DESCRIPTION)
    module.add_arguments(parser)
    parser.set_defaults(func=module.run)
