"""The C TFC controller (ns_tfc.c, ns_tfc_plan.c) and neighbour table (ns_nbr.c) behind tfc's API.

`FirmwareTfc(node, config)` drives `ns_tfc_command` with `command(tick, pose_q, cls, ranges_q,
hits, beam_angles_q, neighbours_q)`, the signature of `netsim_protocol.tfc.Tfc.command` (raw
Q16.16 in and out; `command_si`, SI floats, is Tfc's own, inherited from `SiCommand`). The C
controller reads the map of the `FirmwareNode` it was given (the node's merged map, the view
`node.classify()` returns), so `cls` is accepted for the signature and not read: pass the
node's own classify() (as netsim/agents/robot.py does) and both controllers see the same map.
The commands are bit-identical to Python's (tests/firmware/test_tfc_differential.py;
docs/decisions/0890-tfc-in-q16.md).

`FirmwareNeighbourTable(own_id, max_age_ms)` is `netsim_protocol.tfc.NeighbourTable` in C.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from netsim_protocol import fixed as fx
from netsim_protocol.errors import LocalProtocolError
from netsim_protocol.tfc import REAL_FIELDS, SiCommand, TfcConfig

from netsim.cstack.binding import ffi, lib, need_lib
from netsim.cstack.fields import CField, fill
from netsim.cstack.node import FirmwareNode

_INT_FIELDS = ("k_neighbours", "replan_every_ticks", "bfs_max_cells", "lookahead_cells",
               "min_known_cells", "done_after_plans", "cell_budget", "queue_cells")


def tfc_config_c(config: TfcConfig) -> Any:
    """Convert a TfcConfig to the C controller's config (the reals as TfcConfig.q, Q16.16)."""
    cfg = ffi.new("ns_tfc_config_t *")
    fill(cfg, config, REAL_FIELDS, fx.from_float)
    fill(cfg, config, _INT_FIELDS)
    return cfg


class TfcReads:
    """The reads observers make of `Tfc`, on the ns_tfc_t at `_tfc`.

    Shared by `FirmwareTfc` (its own controller) and the C robot's `FirmwareTfcView` (the
    controller inside an ns_robot_t).
    """

    __slots__ = ()
    _tfc: Any

    done = CField("_tfc", bool, "True once exploration found no frontier left (the robot "
                  "then stops).")
    searches = CField("_tfc", int, "Frontier searches run so far.")
    search_cells = CField("_tfc", int, "Search work done so far (Tfc.search_cells).")

    @property
    def searching(self) -> bool:
        """True while a search is spread over ticks (Tfc.searching)."""
        return bool(self._tfc.search.active)

    @property
    def target(self) -> tuple[int, int] | None:
        """The current frontier cell (cx, cy), or None."""
        t = self._tfc
        return (int(t.target_cx), int(t.target_cy)) if t.has_target else None


class FirmwareTfc(TfcReads, SiCommand):
    """One robot's C controller; the API of netsim_protocol.tfc.Tfc with the node it reads.

    Args:
        node: the robot's FirmwareNode (its map is what the controller plans on).
        config: gains and limits (TfcConfig's defaults when None).

    Attributes:
        config: the configuration.
        node: the node whose map is read.
    """

    __slots__ = ("config", "node", "_tfc", "_arena", "_v", "_omega", "_pose")

    def __init__(self, node: FirmwareNode, config: TfcConfig | None = None) -> None:
        c = need_lib()
        if not isinstance(node, FirmwareNode):
            raise LocalProtocolError(f"node must be a FirmwareNode, got {node!r}")
        config = config or TfcConfig()
        if not isinstance(config, TfcConfig):
            raise LocalProtocolError(f"config must be a TfcConfig, got {config!r}")
        cfg = tfc_config_c(config)
        self._tfc = ffi.new("ns_tfc_t *")
        # The search's arrays for this node's map only (decision 0905): 24 B per tile.
        n_bytes = c.ns_tfc_arena_bytes(node.config.tiles_x, node.config.tiles_y)
        self._arena = ffi.new("uint64_t[]", max(1, n_bytes // 8))
        if c.ns_tfc_init(self._tfc, cfg, self._arena, n_bytes) != c.NS_OK:
            raise LocalProtocolError(f"ns_tfc_init rejected {config!r}")
        self.config = config
        self.node = node
        self._v = ffi.new("int32_t *")
        self._omega = ffi.new("int32_t *")
        self._pose = ffi.new("ns_tfc_pose_t *")

    @property
    def wander(self) -> bool:
        """Tfc.wander: the settle phase's drive without a frontier goal (decision 0900)."""
        return bool(self._tfc.wander)

    @wander.setter
    def wander(self, value: bool) -> None:
        if lib.ns_tfc_set_wander(self._tfc, 1 if value else 0) != lib.NS_OK:
            raise LocalProtocolError("ns_tfc_set_wander failed")

    empty_plans = CField("_tfc", int, "Consecutive exhausted searches without a frontier "
                         "(Tfc._empty_plans).")
    last_plan = CField("_tfc", int, "Tick of the last search (Tfc._last_plan).")

    @property
    def path(self) -> list[tuple[int, int]]:
        """The remaining path to the target (Tfc._path), a fresh list."""
        n = int(self._tfc.path_len)
        xy = ffi.new("int32_t[]", max(2, 2 * n))
        got = ffi.new("size_t *")
        if lib.ns_tfc_path(self._tfc, xy, n, got) != lib.NS_OK:
            raise LocalProtocolError("ns_tfc_path failed")
        return [(int(xy[2 * i]), int(xy[2 * i + 1])) for i in range(got[0])]

    def plan(self, cls: Any, start: tuple[int, int]) -> None:
        """Tfc.plan on the node's map from coarse cell ``start``; ``cls`` is not read."""
        sx, sy = start
        if lib.ns_tfc_plan(self._tfc, self.node._node, int(sx), int(sy)) != lib.NS_OK:
            raise LocalProtocolError("ns_tfc_plan failed: the map is larger than the "
                                     "controller's arena")

    def command(self, tick: int, pose_q: tuple[int, int, int], cls: Any,
                ranges_q: Sequence[int], hits: Sequence[bool], beam_angles_q: Sequence[int],
                neighbours_q: Sequence[tuple[int, int]] = ()) -> tuple[int, int]:
        """Return (v, omega) for this tick, Q16.16, as Tfc.command (``cls`` is not read).

        Raises:
            LocalProtocolError: inputs the C controller refuses (lengths differ, more than
                NS_CFG_MAX_BEAMS beams or NS_CFG_TFC_MAX_NEIGHBOURS neighbours, coordinates
                beyond +-2^30, negative ranges, values outside int32, tick outside 0..2^32-1).
        """
        c = lib
        n = len(ranges_q)
        if len(hits) != n or len(beam_angles_q) != n:
            raise LocalProtocolError("ranges_q, hits and beam_angles_q must have one length")
        if type(tick) is not int or not 0 <= tick <= 0xFFFFFFFF:
            raise LocalProtocolError(f"tick must be an int in 0..2^32-1, got {tick!r}")
        try:
            x, y, th = pose_q
            p = self._pose
            p.x_m, p.y_m, p.heading_rad = x, y, th
            ranges = ffi.new("int32_t[]", list(ranges_q)) if n else ffi.NULL
            hit_arr = ffi.new("uint8_t[]", [1 if h else 0 for h in hits]) if n else ffi.NULL
            angles = ffi.new("int32_t[]", list(beam_angles_q)) if n else ffi.NULL
            k = len(neighbours_q)
            nbrs = ffi.new("ns_tfc_point_t[]", [(a, b) for a, b in neighbours_q]) if k else ffi.NULL
        except (OverflowError, TypeError) as e:
            raise LocalProtocolError(f"FirmwareTfc.command: inputs must be int32 Q16.16 ({e})"
                                     ) from e
        err = c.ns_tfc_command(self._tfc, self.node._node, tick, p, ranges, hit_arr, angles, n,
                               nbrs, k, self._v, self._omega)
        if err != c.NS_OK:
            raise LocalProtocolError(f"ns_tfc_command refused its inputs ({err})")
        return int(self._v[0]), int(self._omega[0])


class FirmwareNeighbourTable:
    """netsim_protocol.tfc.NeighbourTable run by the C core (ns_nbr_*).

    Args:
        own_id: this robot's id, 0..65534 (its own frames are ignored).
        max_age_ms: entries older than this are not reported, 1..10^9.
    """

    __slots__ = ("own_id", "max_age_ms", "capacity", "_table", "_out", "_n")

    def __init__(self, own_id: int, max_age_ms: int = 2000) -> None:
        c = need_lib()
        if type(own_id) is not int or not 0 <= own_id <= 0xFFFE:
            raise LocalProtocolError(f"own_id must be an int in 0..65534, got {own_id!r}")
        if type(max_age_ms) is not int or not 1 <= max_age_ms <= 10**9:
            raise LocalProtocolError(f"max_age_ms must be an int in 1..10^9, got {max_age_ms!r}")
        self._table = ffi.new("ns_nbr_table_t *")
        if c.ns_nbr_init(self._table, own_id, max_age_ms) != c.NS_OK:
            raise LocalProtocolError("ns_nbr_init failed")
        self.own_id = own_id
        self.max_age_ms = max_age_ms
        self.capacity = int(c.NS_CFG_TFC_MAX_NEIGHBOURS)  # NeighbourTable's capacity twin
        self._out = ffi.new("ns_nbr_pos_t[]", self.capacity)
        self._n = ffi.new("size_t *")

    def note(self, sender_id: int, x_cm: int, y_cm: int, heading: int, now_ms: int) -> None:
        """Record a pose heard from ``sender_id`` at ``now_ms`` (header-sized fields)."""
        if lib.ns_nbr_note(self._table, sender_id, x_cm, y_cm, heading,
                           now_ms & 0xFFFFFFFF) != lib.NS_OK:
            raise LocalProtocolError("ns_nbr_note failed")

    def note_frame(self, frame: bytes, now_ms: int) -> bool:
        """Record the sender's pose from a raw frame's header; False if the frame is bad."""
        data = bytes(frame)
        return bool(lib.ns_nbr_note_frame(self._table, data, len(data),
                                          now_ms & 0xFFFFFFFF) == lib.NS_OK)

    def positions_cm(self, now_ms: int) -> list[tuple[int, int, int]]:
        """Return (sender_id, x_cm, y_cm) of fresh entries, in id order."""
        if lib.ns_nbr_positions(self._table, now_ms & 0xFFFFFFFF, self._out, self.capacity,
                                self._n) != lib.NS_OK:
            raise LocalProtocolError("ns_nbr_positions failed")
        out = self._out
        return [(int(out[i].id), int(out[i].x_cm), int(out[i].y_cm)) for i in range(self._n[0])]
