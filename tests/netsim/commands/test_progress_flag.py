"""The progress bar: on a terminal by default, never in a log unless asked for."""

import argparse
import io

import pytest

from netsim.commands._progress import add_progress_flag, add_verbosity_flags, progress_wanted


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.mark.parametrize(
    ("argv", "tty", "want"),
    [([], False, False), ([], True, True), (["--progress"], False, True),
     (["--no-progress"], True, False), (["-q"], True, False), (["-q", "--progress"], True, True),
     (["-v"], True, True)],
)
def test_progress_only_on_a_terminal_unless_asked(monkeypatch, argv, tty, want):
    p = argparse.ArgumentParser()
    add_progress_flag(p)
    add_verbosity_flags(p)
    monkeypatch.setattr("sys.stderr", _Tty() if tty else io.StringIO())
    assert progress_wanted(p.parse_args(argv)) is want
