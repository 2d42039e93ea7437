"""The Trickle timer of decision 0810 (RFC 6206), counted in ticks; pure.

The jitter inside an interval is a pure function of the robot id and the interval number
(CRC-32 over robot_id u16 LE, m u32 LE): the protocol owns no random source.
"""

from __future__ import annotations

import zlib

from netsim_protocol.errors import LocalProtocolError

TRICKLE_MAX_DOUBLINGS = 16


def check_trickle(imin_ticks: int, imax_ticks: int, k: int, owner: str = "Trickle") -> None:
    """Raise LocalProtocolError naming the field when the parameters are out of range."""
    for name, value in (("imin_ticks", imin_ticks), ("imax_ticks", imax_ticks), ("k", k)):
        if type(value) is not int:
            raise LocalProtocolError(f"{owner}.{name} must be an int, got {value!r}")
    if imin_ticks < 1:
        raise LocalProtocolError(f"{owner}.imin_ticks must be >= 1, got {imin_ticks}")
    ratio, rest = divmod(imax_ticks, imin_ticks)
    if (imax_ticks < imin_ticks or rest or ratio & (ratio - 1)
            or ratio.bit_length() - 1 > TRICKLE_MAX_DOUBLINGS):
        raise LocalProtocolError(
            f"{owner}.imax_ticks must be imin_ticks * 2^d for d in 0..{TRICKLE_MAX_DOUBLINGS} "
            f"(imin_ticks = {imin_ticks}), got {imax_ticks}")
    if not 1 <= k <= 255:
        raise LocalProtocolError(f"{owner}.k must be in 1..255, got {k}")


def jitter(robot_id: int, m: int) -> int:
    """J of decision 0810: CRC-32 over (robot_id u16 LE, m u32 LE)."""
    return zlib.crc32(robot_id.to_bytes(2, "little") + (m & 0xFFFFFFFF).to_bytes(4, "little"))


class Trickle:
    """One robot's Trickle state.

    Attributes:
        interval_ticks: I.
        start_tick: s, the tick the current interval started.
        fire_offset: t, ticks after s at which the interval fires.
        counter: c, consistent root digests heard this interval.
        interval_number: m, intervals started so far.
        reset_pending: an inconsistency was heard since the last tick.
    """

    __slots__ = ("robot_id", "imin_ticks", "imax_ticks", "k", "interval_ticks", "start_tick",
                 "fire_offset", "counter", "interval_number", "reset_pending")

    def __init__(self, robot_id: int, imin_ticks: int, imax_ticks: int, k: int) -> None:
        check_trickle(imin_ticks, imax_ticks, k)
        self.robot_id = robot_id
        self.imin_ticks = imin_ticks
        self.imax_ticks = imax_ticks
        self.k = k
        self.interval_ticks = imin_ticks
        self.start_tick = 0
        self.fire_offset = 0
        self.counter = 0
        self.interval_number = 0
        self.reset_pending = False
        self._start(0)

    def _start(self, n: int) -> None:
        i = self.interval_ticks
        half = i // 2
        self.start_tick = n
        self.counter = 0
        self.fire_offset = half + jitter(self.robot_id, self.interval_number) % (i - half)
        self.interval_number += 1

    def begin_tick(self, n: int) -> bool:
        """Advance to tick n (before packing); return True when the root digest fires."""
        if self.reset_pending and self.interval_ticks > self.imin_ticks:
            self.reset_pending = False
            self.interval_ticks = self.imin_ticks
            self._start(n)
        else:
            # A reset heard at I = imin does nothing (RFC 6206 4.2, rule 6).
            self.reset_pending = False
            if n >= self.start_tick + self.interval_ticks:
                self.interval_ticks = min(2 * self.interval_ticks, self.imax_ticks)
                self._start(n)
        return n == self.start_tick + self.fire_offset and self.counter < self.k

    def hear_consistent(self) -> None:
        """Count a received root entry equal to our root hash."""
        self.counter += 1

    def hear_inconsistent(self) -> None:
        """Note a received entry that differs from our hash of the same node."""
        self.reset_pending = True
