"""The progress-bar flag the long-running commands share (`run`, `sweep`, `compare`).

A tqdm bar redraws itself with carriage returns; in a CI log or a file (stderr not a terminal)
each redraw is one more line, thousands for a sweep. So the bar is on by default only when
stderr is a terminal; `--progress` forces it, `--no-progress` turns it off (decision 0848).
"""

from __future__ import annotations

import argparse
import sys


def add_progress_flag(parser: argparse.ArgumentParser) -> None:
    """Add `--progress` / `--no-progress` (default: only when stderr is a terminal)."""
    parser.add_argument(
        "--progress", action=argparse.BooleanOptionalAction, default=None,
        help="progress bar on stderr (default: only when stderr is a terminal, so CI logs "
        "and redirected output stay free of redraws)",
    )


def progress_wanted(args: argparse.Namespace) -> bool:
    """Whether to draw the bar: the flag when given, else whether stderr is a terminal."""
    if args.progress is not None:
        return bool(args.progress)
    isatty = getattr(sys.stderr, "isatty", None)
    return bool(isatty and isatty())
