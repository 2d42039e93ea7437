"""Errors a user can cause: bad parameters, bad files, bad scenarios; the text-file reader.

Also the one range check of the engine's, the world's and the meters' configuration
dataclasses and of the world's scalar arguments (`Limit`, `check_limits`, `check_arg`; the
scenario schema has its own `Field`, which names TOML keys).
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple


class UsageError(ValueError):
    """A parameter, file or scenario value is impossible; the message names it and the range.

    The command line turns it into exit code 2 and one line on stderr.
    """


def read_text_file(path: Path, what: str, allowed: str) -> str:
    """Return a UTF-8 text file's contents as they are (no newline translation).

    `what` names the file in errors ("scenario", "the map YAML"), `allowed` says what would do
    ("a UTF-8 TOML file").

    Raises:
        UsageError: one line naming the file when it cannot be read or is not UTF-8 text (with
            the first bad byte and its offset).
    """
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise UsageError(f"{path}: cannot read {what} ({exc.strerror})") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise UsageError(
            f"{path}: {what} is not UTF-8 text (byte 0x{exc.object[exc.start]:02x} at offset "
            f"{exc.start}); allowed {allowed}"
        ) from None


class Limit(NamedTuple):
    """One row of a configuration's limits: these fields must lie in lo..hi.

    Attributes:
        names: the fields (attributes of the checked object) sharing this range.
        lo: the lower bound (inclusive unless `lo_open`).
        hi: the upper bound, inclusive (math.inf: none).
        integer: the fields must be `int` too (a float 8.0 is refused).
        lo_open: the lower bound itself is refused (``> lo``).
    """

    names: tuple[str, ...]
    lo: float
    hi: float
    integer: bool = False
    lo_open: bool = False

    def allowed(self) -> str:
        """Return the range as the error message says it: "an integer in 0..8", "a number > 0"."""
        what = "an integer" if self.integer else "a number"
        if self.hi == float("inf"):
            return f"{what} {'>' if self.lo_open else '>='} {self.lo}"
        if self.lo_open:
            return f"{what} in ({self.lo}, {self.hi}]"
        return f"{what} in {self.lo}..{self.hi}"


def check_arg(name: str, value: Any, limit: Limit) -> None:
    """Refuse `value` outside `limit` (its `names` are not read); `name` names it in the error.

    NaN lies in no range; a bool counts as an integer (as `isinstance` has it).

    Raises:
        UsageError: ``{name} = {value!r}; allowed: {limit.allowed()}``.
    """
    if limit.integer:
        ok = isinstance(value, int)
    else:
        ok = isinstance(value, numbers.Real)  # numpy scalars too
    if ok:
        ok = (limit.lo < value if limit.lo_open else limit.lo <= value) and value <= limit.hi
    if not ok:
        raise UsageError(f"{name} = {value!r}; allowed: {limit.allowed()}")


def check_limits(obj: Any, limits: Sequence[Limit], prefix: str = "") -> None:
    """Refuse the first field of `obj` outside its `Limit` (rows in order, names in order).

    Raises:
        UsageError: ``{prefix}{name} = {value!r}; allowed: {limit.allowed()}`` (`check_arg`).
    """
    for limit in limits:
        for name in limit.names:
            check_arg(prefix + name, getattr(obj, name), limit)
