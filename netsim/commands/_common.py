"""Shared bits of the command modules: the --json flag and printing exactly one JSON object."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any


def add_json_flag(parser: argparse.ArgumentParser) -> None:
    """Add `--json`: print exactly one JSON object on stdout instead of text."""
    parser.add_argument(
        "--json", action="store_true", help="print exactly one JSON object on stdout"
    )


def _clean(obj: Any) -> Any:
    # JSON has no NaN/Infinity: write them as null so any parser reads the object.
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if hasattr(obj, "item") and callable(obj.item):  # numpy scalars
        return _clean(obj.item())
    return obj


def json_text(obj: dict[str, Any], indent: int | None = None) -> str:
    """Return one JSON object as text, as `emit_json` prints it (sorted keys, strict: no NaN)."""
    return json.dumps(_clean(obj), sort_keys=True, allow_nan=False, indent=indent)


def emit_json(obj: dict[str, Any]) -> None:
    """Print one JSON object (sorted keys, strict: no NaN) on stdout."""
    sys.stdout.write(json_text(obj) + "\n")
    sys.stdout.flush()


def positive_int(text: str) -> int:
    """Parse an integer >= 1 (an argparse type)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"got {text!r}; allowed an integer >= 1") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"got {value}; allowed an integer >= 1")
    return value
