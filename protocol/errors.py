"""The two ways a protocol call can fail: the peer sent garbage, or the caller misused the API.

As in h11, the split tells the caller what to do: a `RemoteProtocolError` is counted and the
frame dropped (a peer can always send junk, so it is never a bug here); a
`LocalProtocolError` is a bug or a bad parameter in the calling code and names the argument.
"""

from __future__ import annotations

from netsim_protocol._generated import ERROR_CODES


class ProtocolError(Exception):
    """Base class of every error the protocol package raises on purpose."""


class RemoteProtocolError(ProtocolError):
    """A received frame was rejected; `reason` is one of the `[errors]` keys of the spec.

    Attributes:
        reason: "short", "crc", "bad_version", "bad_flags", "range", "non_canonical",
            "trailing" or "oversize".
        code: the matching negative code (the C decoder's `ns_err_t`).
    """

    __slots__ = ("reason", "code")

    def __init__(self, reason: str, detail: str = "") -> None:
        if reason not in ERROR_CODES:
            raise LocalProtocolError(
                f"reason must be one of {sorted(ERROR_CODES)}, got {reason!r}")
        self.reason = reason
        self.code = ERROR_CODES[reason]
        super().__init__(f"{reason}: {detail}" if detail else reason)


class LocalProtocolError(ProtocolError, ValueError):
    """The caller passed an impossible value; the message names the argument and its range."""
