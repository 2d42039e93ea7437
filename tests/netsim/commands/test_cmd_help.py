"""Every command's parser against a recorded description: names, help texts, flags, defaults.

The record (cli_help.json beside this file) was taken from the parsers as each command module
built them itself, before one function (`netsim.commands.add_command`) made every subcommand;
it holds what `--help` prints (the texts, in order) and what parsing yields (defaults, types,
choices), without argparse's line wrapping, which varies with the terminal and Python version.
When a command's arguments change on purpose, re-record with
`.venv/bin/python tests/netsim/commands/test_cmd_help.py` and say why in the commit.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path, PurePath
from typing import Any

from netsim.cli import build_parser

RECORD = Path(__file__).with_name("cli_help.json")


def _value(obj: Any) -> Any:
    if isinstance(obj, PurePath):  # PosixPath / WindowsPath: the same default on any machine
        return f"Path({obj.as_posix()!r})"
    return repr(obj)


def describe() -> dict[str, Any]:
    """Return every subcommand's parser as plain data, in the order `netsim --help` lists them."""
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    helps = {a.dest: a.help for a in sub._choices_actions}
    out: dict[str, Any] = {"commands": list(sub.choices), "description": parser.description}
    for name, sp in sub.choices.items():
        out[name] = {
            "prog": sp.prog,
            "help": helps.get(name),
            "description": sp.description,
            "func": sp.get_default("func").__module__,
            "actions": [
                {
                    "option_strings": list(a.option_strings),
                    "dest": a.dest,
                    "nargs": a.nargs,
                    "default": _value(a.default),
                    "type": getattr(a.type, "__name__", repr(a.type)),
                    "choices": list(a.choices) if a.choices is not None else None,
                    "required": a.required,
                    "help": a.help,
                    "metavar": a.metavar,
                    "action": type(a).__name__,
                }
                for a in sp._actions
            ],
        }
    return out


def test_every_command_parses_and_helps_as_recorded():
    recorded = json.loads(RECORD.read_text(encoding="utf-8"))
    now = describe()
    assert now["commands"] == recorded["commands"]
    for name in recorded["commands"]:
        assert now[name] == recorded[name], name
    assert now == recorded


def test_the_record_is_not_empty():
    # A record that lost its commands would make the test above vacuous.
    recorded = json.loads(RECORD.read_text(encoding="utf-8"))
    assert len(recorded["commands"]) >= 8
    assert all(recorded[n]["help"] and recorded[n]["description"] for n in recorded["commands"])


if __name__ == "__main__":
    RECORD.write_text(json.dumps(describe(), indent=1, sort_keys=True) + "\n", encoding="utf-8")
    sys.stdout.write(f"wrote {RECORD}\n")
