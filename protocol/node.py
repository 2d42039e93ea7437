"""The sans-IO robot node: beams and received frames in, frames to broadcast out.

Time and observations come in as arguments; the node owns no clock, radio or random source.
Per tick: the mapper writes the beams into the map, then PDE packs exactly one frame.
Per received frame: the whole frame is decoded and checked (codec, then tile ids against
this map) before any record is merged, so a rejected frame changes nothing.

The `logodds` baseline keeps OctoMap-style float log-odds for its own beams and still takes
part in the exchange: after each tick, every observed cell of a touched tile is joined into
the node's `grid` as a quantised classified view, 0x20 (occ 2: occupied) where its log-odds
is > 0 and 0x01 (free 1) otherwise. Received records are merged into `grid` with the merge
rule. `classify()` shows the node's own log-odds where it has observed a cell and the merged
grid elsewhere, so the log-odds robot keeps its native ability to clear cells it sees.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from netsim_protocol._generated import (
    ATOP_REFINE_SLOTS,
    ERROR_CODES,
    GEOMETRY_MAX_TILES,
    GEOMETRY_TILE_SIDE_CELLS,
    LIMITS_BUDGET_DEFAULT_BYTES,
    LIMITS_BUDGET_MIN_BYTES,
    LIMITS_MAX_FRAME_BYTES,
    LIMITS_REFRESH_EVERY_TICKS,
)
from netsim_protocol.atop import Beam
from netsim_protocol.codec import decode_packet_cached, encode_packet
from netsim_protocol.errors import LocalProtocolError, RemoteProtocolError
from netsim_protocol.grid import Grid
from netsim_protocol.lattice import MERGES, apply_record, block_join
from netsim_protocol.mappers import MAPPERS, LogOddsMap, make_mapper
from netsim_protocol.pde import PacketBuilder
from netsim_protocol.records import Pose

SIDE = GEOMETRY_TILE_SIDE_CELLS
LOGODDS_OCCUPIED_CELL = 0x20
LOGODDS_FREE_CELL = 0x01


def _check_int(name: str, value: object, lo: int, hi: int) -> None:
    if type(value) is not int or not lo <= value <= hi:
        raise LocalProtocolError(f"NodeConfig.{name} must be an int in {lo}..{hi}, got {value!r}")


@dataclass(frozen=True, slots=True)
class NodeConfig:
    """One robot's protocol configuration.

    Attributes:
        robot_id: 0..254 (255 is reserved on the wire).
        tiles_x, tiles_y: map size in tiles, >= 1, product <= 65535.
        budget_bytes: frame budget, limits.budget_min_bytes..limits.max_frame_bytes.
        mapper: "atop", "bresenham" or "logodds".
        merge: "scc" or "mean".
        refresh_every_ticks: one anti-entropy refresh record every N ticks, 1..65535.
        refine_slots: tiles stored fine (atop.refine_slots by default), 0..65535.
    """

    robot_id: int
    tiles_x: int
    tiles_y: int
    budget_bytes: int = LIMITS_BUDGET_DEFAULT_BYTES
    mapper: str = "atop"
    merge: str = "scc"
    refresh_every_ticks: int = LIMITS_REFRESH_EVERY_TICKS
    refine_slots: int = ATOP_REFINE_SLOTS

    def __post_init__(self) -> None:
        _check_int("robot_id", self.robot_id, 0, 254)
        _check_int("tiles_x", self.tiles_x, 1, GEOMETRY_MAX_TILES)
        _check_int("tiles_y", self.tiles_y, 1, GEOMETRY_MAX_TILES)
        if self.tiles_x * self.tiles_y > GEOMETRY_MAX_TILES:
            raise LocalProtocolError(
                f"NodeConfig.tiles_x * tiles_y must be <= {GEOMETRY_MAX_TILES}, "
                f"got {self.tiles_x * self.tiles_y}")
        _check_int("budget_bytes", self.budget_bytes, LIMITS_BUDGET_MIN_BYTES,
                   LIMITS_MAX_FRAME_BYTES)
        if self.mapper not in MAPPERS:
            raise LocalProtocolError(
                f"NodeConfig.mapper must be one of {sorted(MAPPERS)}, got {self.mapper!r}")
        if self.merge not in MERGES:
            raise LocalProtocolError(
                f"NodeConfig.merge must be one of {sorted(MERGES)}, got {self.merge!r}")
        _check_int("refresh_every_ticks", self.refresh_every_ticks, 1, 0xFFFF)
        _check_int("refine_slots", self.refine_slots, 0, GEOMETRY_MAX_TILES)


class Node:
    """A robot's protocol stack (sans-IO).

    Attributes:
        config: the frozen configuration.
        grid: the map (the lattice state); observers read it, never write it.
        rejected: frames rejected, by reason (the codec's reasons; "range" also counts
            frames naming a tile outside this map).
        tick_index: ticks run so far.
        frames_applied: frames accepted and merged.
        observing: True (the default) maps each tick's beams; False is the settle phase:
            `on_tick` ignores its beams but still packs and returns a frame, and received
            frames are still merged (the C twin: `ns_node_set_observing`).
    """

    __slots__ = ("config", "grid", "mapper", "logodds", "pde", "rejected", "tick_index",
                 "frames_applied", "observing", "_rule")

    def __init__(self, config: NodeConfig) -> None:
        if not isinstance(config, NodeConfig):
            raise LocalProtocolError(f"config must be a NodeConfig, got {config!r}")
        self.config = config
        self.grid = Grid(config.tiles_x, config.tiles_y, config.refine_slots)
        self.mapper = make_mapper(config.mapper)
        self.logodds: LogOddsMap | None = None
        if config.mapper == "logodds":
            self.logodds = LogOddsMap(config.tiles_x, config.tiles_y)
        rule = MERGES[config.merge]
        self._rule = None if rule is block_join else rule
        self.pde = PacketBuilder(config.robot_id, config.budget_bytes,
                                 config.refresh_every_ticks)
        self.rejected: dict[str, int] = dict.fromkeys(ERROR_CODES, 0)
        self.tick_index = 0
        self.frames_applied = 0
        self.observing = True

    def on_tick(self, now_ms: int, pose: Pose, beams: Sequence[Beam]) -> list[bytes]:
        """Map this tick's beams (not while `observing` is False); return the frame to send."""
        grid = self.grid
        grid.tick = self.tick_index
        if not self.observing:
            pass  # settle phase: the beams are not written; the frame still goes out
        elif self.logodds is not None:
            touched = self.mapper.apply(self.logodds, beams)
            self._publish_logodds(touched)
        else:
            self.mapper.apply(grid, beams)
        packet = self.pde.build(grid, self.tick_index, pose)
        self.tick_index += 1
        # Changes merged before the next tick are dated to that tick.
        grid.tick = self.tick_index
        return [encode_packet(packet)]

    def on_packet(self, frame: bytes, now_ms: int) -> None:
        """Validate a received frame whole, then merge its records; count any rejection."""
        try:
            # One broadcast reaches many receivers in a simulation: decoding is pure and a
            # Packet immutable, so the memoised decode is invisible except in speed.
            packet = decode_packet_cached(bytes(frame))
        except RemoteProtocolError as err:
            self.rejected[err.reason] += 1
            return
        n = self.grid.n_tiles
        records = packet.records
        for r in records:
            if r.tile_id >= n:
                self.rejected["range"] += 1
                return
        grid = self.grid
        rule = self._rule
        for r in records:
            apply_record(grid, r, rule)
        self.frames_applied += 1

    def classify(self) -> np.ndarray:
        """Return the node's map view, int8 [cy, cx]: -1 free, 0 unknown, +1 occupied."""
        merged = self.grid.classify()
        if self.logodds is None:
            return merged
        own = self.logodds.classify()
        return np.where(self.logodds.seen, own, merged).astype(np.int8)

    def _publish_logodds(self, touched: set[int]) -> None:
        assert self.logodds is not None
        grid = self.grid
        lo, seen = self.logodds.logodds, self.logodds.seen
        tx_n = grid.tiles_x
        for t in sorted(touched):
            ty, tx = divmod(t, tx_n)
            ys, xs = slice(ty * SIDE, ty * SIDE + SIDE), slice(tx * SIDE, tx * SIDE + SIDE)
            view = np.where(lo[ys, xs] > 0, LOGODDS_OCCUPIED_CELL, LOGODDS_FREE_CELL)
            view[~seen[ys, xs]] = 0
            for i, v in enumerate(view.ravel().tolist()):
                if v:
                    grid.join_coarse_cell(t, i, v)
