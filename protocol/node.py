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
    DIGEST_ANSWER_BLOCKS_PER_TICK,
    DIGEST_ENTRIES_PER_TICK,
    DIGEST_IMAX_TICKS,
    DIGEST_IMIN_TICKS,
    DIGEST_K,
    DISSEMINATION_DEFAULT,
    ERROR_CODES,
    GEOMETRY_MAX_TILES,
    GEOMETRY_TILE_SIDE_CELLS,
    LIMITS_BUDGET_DEFAULT_BYTES,
    LIMITS_BUDGET_MIN_BYTES,
    LIMITS_MAX_FRAME_BYTES,
    LIMITS_REFRESH_EVERY_TICKS,
    SENDER_ID_MAX,
)
from netsim_protocol.atop import Beam
from netsim_protocol.codec import decode_packet, encode_packet, memo_on_bytes
from netsim_protocol.digest_tree import level_sizes
from netsim_protocol.dissemination import DISSEMINATIONS, Entry
from netsim_protocol.errors import LocalProtocolError, RemoteProtocolError
from netsim_protocol.grid import Grid
from netsim_protocol.lattice import MERGES, apply_record, block_join
from netsim_protocol.mappers import MAPPERS, LogOddsMap, make_mapper
from netsim_protocol.records import DigestEntry, Packet, Pose, TileRecord, _check_bool
from netsim_protocol.trickle import check_trickle

SIDE = GEOMETRY_TILE_SIDE_CELLS
LOGODDS_OCCUPIED_CELL = 0x20
LOGODDS_FREE_CELL = 0x01


def _check_int(name: str, value: object, lo: int, hi: int) -> None:
    if type(value) is not int or not lo <= value <= hi:
        raise LocalProtocolError(f"NodeConfig.{name} must be an int in {lo}..{hi}, got {value!r}")


@dataclass(frozen=True, slots=True)
class DigestConfig:
    """The `digest` policy's parameters (decision 0810).

    Attributes:
        imin_ticks: Trickle's shortest interval, >= 1.
        imax_ticks: Trickle's longest interval, imin_ticks * 2^d for d in 0..16.
        k: Trickle's redundancy constant, 1..255.
        answer_blocks_per_tick: at most this many answer records per frame, 1..255.
        entries_per_tick: at most this many digest entries per frame, 1..255.
        difference_answers: decision 1018's prototype (Python stack only, off by default):
            answer each merged record's cells that are below ours with a masked record.
    """

    imin_ticks: int = DIGEST_IMIN_TICKS
    imax_ticks: int = DIGEST_IMAX_TICKS
    k: int = DIGEST_K
    answer_blocks_per_tick: int = DIGEST_ANSWER_BLOCKS_PER_TICK
    entries_per_tick: int = DIGEST_ENTRIES_PER_TICK
    difference_answers: bool = False

    def __post_init__(self) -> None:
        for name in ("imin_ticks", "imax_ticks", "k"):
            if type(getattr(self, name)) is not int:
                raise LocalProtocolError(
                    f"DigestConfig.{name} must be an int, got {getattr(self, name)!r}")
        check_trickle(self.imin_ticks, self.imax_ticks, self.k, owner="DigestConfig")
        for name in ("answer_blocks_per_tick", "entries_per_tick"):
            value = getattr(self, name)
            if type(value) is not int or not 1 <= value <= 255:
                raise LocalProtocolError(
                    f"DigestConfig.{name} must be an int in 1..255, got {value!r}")
        _check_bool("DigestConfig", "difference_answers", self.difference_answers)


@dataclass(frozen=True, slots=True)
class NodeConfig:
    """One robot's protocol configuration.

    Attributes:
        robot_id: 0..65534 (65535 is reserved on the wire).
        tiles_x, tiles_y: map size in tiles, >= 1, product <= 65535.
        budget_bytes: frame budget, limits.budget_min_bytes..limits.max_frame_bytes.
        mapper: "atop", "bresenham" or "logodds".
        merge: "scc" or "mean".
        refresh_every_ticks: one anti-entropy refresh record every N ticks, 1..65535.
        refine_slots: tiles stored fine (atop.refine_slots by default), 0..65535.
        dissemination: "paper", "refresh" or "digest" (netsim_protocol.dissemination).
        digest: the digest policy's parameters (used by "digest" only).
    """

    robot_id: int
    tiles_x: int
    tiles_y: int
    budget_bytes: int = LIMITS_BUDGET_DEFAULT_BYTES
    mapper: str = "atop"
    merge: str = "scc"
    refresh_every_ticks: int = LIMITS_REFRESH_EVERY_TICKS
    refine_slots: int = ATOP_REFINE_SLOTS
    dissemination: str = DISSEMINATION_DEFAULT
    digest: DigestConfig = DigestConfig()

    def __post_init__(self) -> None:
        _check_int("robot_id", self.robot_id, 0, SENDER_ID_MAX)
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
        if self.dissemination not in DISSEMINATIONS:
            raise LocalProtocolError(
                f"NodeConfig.dissemination must be one of {sorted(DISSEMINATIONS)}, "
                f"got {self.dissemination!r}")
        if type(self.digest) is not DigestConfig:
            raise LocalProtocolError(
                f"NodeConfig.digest must be a DigestConfig, got {self.digest!r}")


@dataclass(frozen=True, slots=True)
class Received:
    """A received frame as far as its bytes alone decide: the same for every receiver.

    `decode_received(frame)` makes it; `Node.on_received` does the rest per receiver. One
    broadcast reaches many receivers in a simulation, so this part is done once per frame
    (`decode_received_cached`) and the per-receiver work keeps only what depends on the
    receiver's state (decision 1012).

    Attributes:
        frame: the frame's bytes.
        packet: the decoded packet, or None when the codec refused the frame.
        reason: the codec's rejection reason (docs/protocol.md), or None when decoded.
        entries: the digest entries as (level, index, hash), in wire order; () for none.
        max_tile_id: the largest record tile id; -1 without records.
        entry_tops: (level, the largest index at that level) per level present, ascending.
    """

    frame: bytes
    packet: Packet | None
    reason: str | None
    entries: tuple[Entry, ...]
    max_tile_id: int
    entry_tops: tuple[tuple[int, int], ...]


def decode_received(frame: bytes) -> Received:
    """Decode `frame` (`codec.decode_packet`) into what every receiver shares.

    Never raises RemoteProtocolError: a refused frame gives a `Received` with its reason.

    Raises:
        LocalProtocolError: `frame` is not bytes-like (API misuse, as decode_packet).
    """
    try:
        packet = decode_packet(frame)
    except RemoteProtocolError as err:
        return Received(bytes(frame), None, err.reason, (), -1, ())
    entries = tuple((e.level, e.index, e.hash) for e in packet.digest)
    tops: dict[int, int] = {}
    for level, index, _h in entries:  # wire order is ascending (level, index)
        tops[level] = index
    max_tile = max((r.tile_id for r in packet.records), default=-1)
    return Received(bytes(frame), packet, None, entries, max_tile, tuple(sorted(tops.items())))


# Refused frames are cached too: decode_received returns them as values. (1012)
decode_received_cached = memo_on_bytes(decode_received)
"""`decode_received(frame)` memoised on the frame's bytes (`codec.memo_on_bytes`): one
broadcast is decoded once for all its receivers."""


class Node:
    """A robot's protocol stack (sans-IO).

    Attributes:
        config: the frozen configuration.
        grid: the map (the lattice state); observers read it, never write it.
        rejected: frames rejected, by reason (the codec's reasons; "range" also counts
            frames naming a tile outside this map).
        tick_index: ticks run so far.
        frames_applied: frames accepted and merged.
        policy: the dissemination policy (its counters: entries_sent, entries_received,
            answers_sent).
        observing: True (the default) maps each tick's beams; False is the settle phase:
            `on_tick` ignores its beams but still packs and returns a frame, and received
            frames are still merged (the C twin: `ns_node_set_observing`).
    """

    __slots__ = ("config", "grid", "mapper", "logodds", "policy", "rejected", "tick_index",
                 "frames_applied", "seq", "observing", "_rule", "_tree_sizes")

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
        self.policy = DISSEMINATIONS[config.dissemination](config, self.grid)
        self.seq = 0
        self._tree_sizes = level_sizes(self.grid.n_tiles)
        self.rejected: dict[str, int] = dict.fromkeys(ERROR_CODES, 0)
        self.tick_index = 0
        self.frames_applied = 0
        self.observing = True

    # Observer counters (decision 0810): digest entries sent and received, answer records sent.
    @property
    def digest_entries_sent(self) -> int:
        """Digest entries this node put into frames."""
        return self.policy.entries_sent

    @property
    def digest_entries_received(self) -> int:
        """Digest entries in frames this node accepted."""
        return self.policy.entries_received

    @property
    def answer_records_sent(self) -> int:
        """Full-block records this node sent because a digest asked for them."""
        return self.policy.answers_sent

    def on_tick(self, now_ms: int, pose: Pose, beams: Sequence[Beam]) -> list[bytes]:
        """Map this tick's beams (in order), then return the one frame to broadcast."""
        records, entries = self.tick_content(beams)
        return [encode_packet(self._packet(pose, records, entries))]

    def tick_content(self, beams: Sequence[Beam]) -> tuple[list[TileRecord], list[Entry]]:
        """on_tick without the wire: the frame's records and digest entries.

        The beams are mapped first, except while `observing` is False (the settle phase).
        """
        grid = self.grid
        grid.tick = self.tick_index
        if not self.observing:
            pass  # settle phase: the beams are not written; the frame still goes out
        elif self.logodds is not None:
            touched = self.mapper.apply(self.logodds, beams)
            self._publish_logodds(touched)
        else:
            self.mapper.apply(grid, beams)
        records, entries = self.policy.select(grid, self.tick_index)
        self.tick_index += 1
        # Changes merged before the next tick are dated to that tick.
        grid.tick = self.tick_index
        return records, entries

    def _packet(self, pose: Pose, records: list[TileRecord], entries: list[Entry]) -> Packet:
        if entries:
            digest = tuple(DigestEntry(lv, i, h) for lv, i, h in entries)
            packet = Packet(self.config.robot_id, self.seq, pose, tuple(records), digest=digest)
        else:
            packet = Packet(self.config.robot_id, self.seq, pose, tuple(records))
        self.seq = (self.seq + 1) & 0xFFFF
        return packet

    def on_packet(self, frame: bytes, now_ms: int) -> None:
        """Validate a received frame whole, then merge its records; count any rejection."""
        self.on_received(decode_received_cached(bytes(frame)))

    def on_received(self, received: Received) -> bool:
        """on_packet for a frame already decoded (`decode_received`); True if merged.

        What depends only on the frame's bytes (CRC, header, records, digest) is in
        `received`, shared by every receiver of the frame; what depends on this node is done
        here, exactly as on_packet does it: the codec's rejection counted, then the tile ids
        and digest entries checked against this map ("range"), then the merge (`receive`).
        """
        packet = received.packet
        if packet is None:
            assert received.reason is not None  # decode_received names every refusal
            self.rejected[received.reason] += 1
            return False
        # The largest tile id and the largest index per level decide what receive's
        # per-record and per-entry range checks decide: any one out of range is "range".
        if received.max_tile_id >= self.grid.n_tiles:
            self.rejected["range"] += 1
            return False
        if received.entry_tops:
            sizes = self._tree_sizes
            for level, top in received.entry_tops:
                if level >= len(sizes) or top >= sizes[level]:
                    self.rejected["range"] += 1
                    return False
        self._merge(packet.records, received.entries, packet.sender_id)
        return True

    def receive(self, records: Sequence[TileRecord], entries: Sequence[Entry],
                sender_id: int = 0) -> bool:
        """Check a decoded frame against this map, merge its records, then hear its entries.

        on_packet after the codec: tile ids and digest entries must lie in this map (else
        "range", counted, nothing merged, False returned). sender_id is the frame's sender
        (the digest's hot list keeps who asked for a tile: decision 0947).
        """
        n = self.grid.n_tiles
        for r in records:
            if r.tile_id >= n:
                self.rejected["range"] += 1
                return False
        if entries:
            sizes = self._tree_sizes
            for level, index, _h in entries:
                if level >= len(sizes) or index >= sizes[level]:
                    self.rejected["range"] += 1
                    return False
        self._merge(records, entries, sender_id)
        return True

    def _merge(self, records: Sequence[TileRecord], entries: Sequence[Entry],
               sender_id: int) -> None:
        """Merge a frame that passed every check: records, then the sender, then entries."""
        grid = self.grid
        rule = self._rule
        for r in records:
            apply_record(grid, r, rule)
        if rule is not None and records:
            # A rule that may lower counters: the rank no longer reveals every change.
            self.policy.on_records([r.tile_id for r in records])
        elif records:
            self.policy.on_merged(grid, records)  # 1018: after every record is merged
        policy = self.policy
        policy.on_frame(sender_id)
        policy.on_entries(grid, entries, sender_id)
        self.frames_applied += 1

    def take_changed(self) -> list[int]:
        """Return (ascending) and empty the tiles whose coarse view rose since the last take.

        Own ticks and merged frames alike (`Grid.take_changed`; the C twin is
        `ns_node_take_changed`, decision 0910). For observers: no protocol rule reads it.
        """
        return self.grid.take_changed()

    def coarse_views(self, tiles: Sequence[int]) -> bytes:
        """Return the coarse views of `tiles`, 64 bytes each in that order (`Grid.coarse`)."""
        return self.grid.coarse_views(tiles)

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
