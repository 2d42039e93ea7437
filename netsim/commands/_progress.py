"""The progress-bar and verbosity flags the long-running commands share.

A tqdm bar redraws itself with carriage returns; in a CI log or a file (stderr not a terminal)
each redraw is one more line, thousands for a sweep. So the bar is on by default only when
stderr is a terminal; `--progress` forces it, `--no-progress` turns it off (decision 0848).
`-q` prints only what was written (and no bar unless `--progress`), `-v` everything measured.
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


def add_verbosity_flags(parser: argparse.ArgumentParser) -> None:
    """Add `-q/--quiet` and `-v/--verbose` (text output only; --json is unchanged)."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument("-q", "--quiet", action="store_true",
                       help="print only the files written (and no progress bar unless "
                       "--progress)")
    group.add_argument("-v", "--verbose", action="store_true",
                       help="print every figure measured, not only the headline table")


def progress_wanted(args: argparse.Namespace) -> bool:
    """Whether to draw the bar: the flag when given, else whether stderr is a terminal."""
    if args.progress is not None:
        return bool(args.progress)
    if getattr(args, "quiet", False):
        return False
    isatty = getattr(sys.stderr, "isatty", None)
    return bool(isatty and isatty())
