"""Reception in one compiled call per frame for the firmware robots of a run (issue 13).

`FirmwareReception` holds the C robots (`ns_robot_t`) of the stations it serves, by station
index, and takes a finished frame with the medium's receivers and outcomes in one call:
`ns_bind_deliver` (firmware/binding/ns_binding.c) checks the frame once and merges it into
every delivered receiver in the medium's order, notes the sender in each neighbour table and
counts rejections, exactly as one `ns_robot_on_packet` per receiver would. No Python runs per
receiver. Decision 0842 says why this is identical to the per-receiver path.
"""

from __future__ import annotations

from typing import Any

from netsim_protocol.errors import LocalProtocolError

from netsim.cstack.binding import ffi, need_lib


class FirmwareReception:
    """The receiving side of many firmware robots: one C call per frame.

    Args:
        n_stations: the medium's station count (receiver indices are below it).
    """

    __slots__ = ("_robots", "_n", "_keep", "stations")

    def __init__(self, n_stations: int) -> None:
        need_lib()
        if not isinstance(n_stations, int) or n_stations < 1:
            raise LocalProtocolError(f"n_stations must be an int >= 1, got {n_stations!r}")
        self._n = n_stations
        self._robots = ffi.new("ns_robot_t *[]", n_stations)  # NULL: not served here
        self._keep: list[Any] = []  # the robots' owners, so the pointers stay valid
        self.stations: list[int] = []

    def add(self, station: int, robot: Any, owner: Any) -> None:
        """Serve `station` with the C robot `robot` (an `ns_robot_t *`, kept alive by owner)."""
        if not 0 <= station < self._n:
            raise LocalProtocolError(f"station must be in 0..{self._n - 1}, got {station}")
        if self._robots[station] != ffi.NULL:
            raise LocalProtocolError(f"station {station} is already served")
        self._robots[station] = robot
        self._keep.append(owner)
        self.stations.append(station)

    def on_frames(self, frame: bytes, now_us: int, receivers: list[int],
                  outcomes: bytearray) -> None:
        """Deliver `frame` to every served receiver whose outcome is 0 (delivered), in order."""
        c = need_lib()
        err = c.ns_bind_deliver(self._robots, self._n, frame, len(frame),
                                (now_us // 1000) & 0xFFFFFFFF, receivers,
                                ffi.from_buffer(outcomes), len(receivers))
        if err != c.NS_OK:
            raise LocalProtocolError(f"ns_bind_deliver refused the call (error {err}): "
                                     f"receivers {receivers} for {self._n} stations")
