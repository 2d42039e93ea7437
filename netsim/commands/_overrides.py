"""`--set section.key=value` and the shorthand flags (`--robots`, ...), in command-line order.

Every scenario key can be set from the command line with `--set` (repeatable); the older flags
are shorthands of it. Both append to one list, `args.overrides`, in the order they were given,
and `load_scenario(..., sets=args.overrides)` applies it after the file, validated like the
file (decision 0849): `--robots 4 --set swarm.robots=6` runs 6 robots, the other way round 4.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from typing import Any

from netsim.errors import UsageError
from netsim.scenario import OVERRIDE_FLAGS, split_set
from netsim.world.rosmap import MAP_LOADERS


class _SetAction(argparse.Action):
    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: Any, option_string: str | None = None) -> None:
        try:
            dotted, text = split_set(str(values))
        except UsageError as exc:
            parser.error(str(exc))
        _overrides(namespace).append((dotted, text, f"--set {dotted}"))


class Shorthand(argparse.Action):
    """A flag that is `--set` of one scenario key (`OVERRIDE_FLAGS`); it keeps its own dest."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: Any, option_string: str | None = None) -> None:
        setattr(namespace, self.dest, values)
        section, key = OVERRIDE_FLAGS[self.dest]
        _overrides(namespace).append((f"{section}.{key}", values, option_string or self.dest))


def _overrides(namespace: argparse.Namespace) -> list[tuple[str, Any, str]]:
    if getattr(namespace, "overrides", None) is None:
        namespace.overrides = []
    out: list[tuple[str, Any, str]] = namespace.overrides
    return out


def add_set_flag(parser: argparse.ArgumentParser) -> None:
    """Add the repeatable `--set SECTION.KEY=VALUE`."""
    parser.add_argument(
        "--set", action=_SetAction, metavar="SECTION.KEY=VALUE", dest="overrides",
        default=None,
        help="set any scenario key (see `netsim scenarios --schema`), e.g. --set "
        "radio.loss_p=0.2 --set contacts.schedule=ring; repeatable; applied after the file, in "
        "command-line order together with the shorthand flags (--robots, ...); a TOML value "
        "or a bare word, none for a key that may be left out",
    )


# The shorthand flags' types, help and metavar (their keys are OVERRIDE_FLAGS'), declared once
# for every command that takes them.
_SHORTHANDS: dict[str, tuple[Callable[[str], Any], str, str]] = {
    "robots": (int, "number of robots", "N"),
    "duration": (float, "simulated seconds", "S"),
    "seed": (int, "the run's seed (>= 0)", "K"),
    "rate": (float, "ticks per second of every robot", "HZ"),
    "budget": (int, "packet budget in bytes", "BYTES"),
}


def add_scenario_args(parser: argparse.ArgumentParser, *shorthands: str) -> None:
    """Add SCENARIO, `--map`/`--map-loader`, the named shorthand flags and `--set`.

    `shorthands` are keys of `_SHORTHANDS` (`robots`, `duration`, `seed`, `rate`, `budget`),
    each added as `--NAME`, the `--set` of its OVERRIDE_FLAGS key.
    """
    parser.add_argument("scenario", nargs="?", default=None,
                        help="built-in name (see `netsim scenarios`) or .toml path")
    add_map_flags(parser)
    for flag in shorthands:
        convert, text, metavar = _SHORTHANDS[flag]
        section, key = OVERRIDE_FLAGS[flag]
        parser.add_argument(f"--{flag}", type=convert, default=None, action=Shorthand,
                            metavar=metavar,
                            help=f"{text} (= --set {section}.{key}={metavar})")
    add_set_flag(parser)


def add_map_flags(parser: argparse.ArgumentParser) -> None:
    """Add `--map PATH` and `--map-loader NAME`, the shorthands of the arena's map keys."""
    parser.add_argument("--map", default=None, action=Shorthand,
                        help="ROS map_server YAML (for real_map; = --set arena.map=PATH)")
    parser.add_argument("--map-loader", choices=MAP_LOADERS, default=None, action=Shorthand,
                        help="whose pixel rules read the map (= --set arena.map_loader=NAME; "
                        "decision 0854)")


def overrides_of(args: argparse.Namespace) -> Sequence[tuple[str, Any, str]]:
    """Return the overrides in command-line order (empty when none was given)."""
    return list(getattr(args, "overrides", None) or [])
