"""Errors a user can cause: bad parameters, bad files, bad scenarios; the text-file reader."""

from __future__ import annotations

from pathlib import Path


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
