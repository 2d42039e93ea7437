"""The C firmware stack behind the same API as `netsim_protocol.node.Node` (`--stack firmware`).

`FirmwareNode(NodeConfig)` drives the C core (firmware/src, compiled into the cffi module
`netsim._firmware` by `pip install -e .` or `python firmware/binding/build_ffi.py`):
`on_tick(now_ms, pose, beams) -> list[bytes]`, `on_packet(frame, now_ms)`, `rejected`,
`tick_index`, `frames_applied`, the dissemination counters `digest_entries_sent`,
`digest_entries_received` and `answer_records_sent`, `grid` and `classify()`. Every
dissemination policy (`paper`, `refresh`, `digest`, decision 0810) runs in C. The firmware
implements the ATOP and Bresenham mappers and the SCC merge; the `logodds` mapper, the `mean`
merge and a `refine_slots` other than the spec's are Python-only baselines and raise
LocalProtocolError.

`grid` is a snapshot: a `netsim_protocol.grid.Grid` rebuilt from the C state on each access (so
`fw.grid == py_node.grid` compares lattice states); observers read it, nobody writes it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from netsim_protocol._generated import (
    ATOP_REFINE_SLOTS,
    DIGEST_FLAG,
    DISSEMINATION_POLICIES,
    ERR_ARG,
    ERROR_CODES,
    PROTOCOL_VERSION,
)
from netsim_protocol.atop import Beam
from netsim_protocol.cells import CLASS_LUT, FULL_MASK, set_bits
from netsim_protocol.errors import LocalProtocolError, RemoteProtocolError
from netsim_protocol.grid import Grid
from netsim_protocol.node import NodeConfig
from netsim_protocol.records import DigestEntry, Packet, Pose, TileRecord

from netsim.cstack.binding import available, ffi, lib, need_lib
from netsim.cstack.fields import CField

# `available` is part of this module's face: callers ask it before building a FirmwareNode.
__all__ = [
    "FIRMWARE_DISSEMINATIONS", "FIRMWARE_MAPPERS", "FIRMWARE_MERGES", "FirmwareNode",
    "available", "crc16", "decode_frame", "encode_frame",
]

_REASON_OF_CODE = {code: reason for reason, code in ERROR_CODES.items()}
_NAME_OF_CODE = {**_REASON_OF_CODE, ERR_ARG: "arg"}  # NS_ERR_ARG: misuse, never a reason
#: What the C core implements of the stack's registries (netsim_protocol.mappers.MAPPERS and
#: netsim_protocol.lattice.MERGES): mapper name -> the C mapper id, and the merge rules.
FIRMWARE_MAPPERS: dict[str, int] = {"atop": 0, "bresenham": 1}
FIRMWARE_MERGES: tuple[str, ...] = ("scc",)
#: netsim_protocol.dissemination's policies -> the C core's NS_DISSEM_* ids: all of them; the
#: generator numbers them in the spec's [dissemination] order, in ns_spec.h as here.
FIRMWARE_DISSEMINATIONS: dict[str, int] = {name: i for i, name in enumerate(DISSEMINATION_POLICIES)}


def decode_frame(frame: bytes) -> Packet:
    """Decode a frame with the C decoder; raise RemoteProtocolError(reason) as Python does."""
    c = need_lib()
    if not isinstance(frame, (bytes, bytearray, memoryview)):
        raise LocalProtocolError(f"frame must be bytes, got {type(frame).__name__}")
    frame = bytes(frame)
    hdr = ffi.new("ns_header_t *")
    recs = ffi.new("ns_record_t[]", 256)
    n = ffi.new("size_t *")
    entries = ffi.new("ns_digest_entry_t[]", 256)
    n_digest = ffi.new("size_t *")
    err = c.ns_bind_decode(frame, len(frame), hdr, recs, 256, n, entries, 256, n_digest)
    if err == ERR_ARG:  # the call's fault, not the frame's
        raise LocalProtocolError("C decoder: NS_ERR_ARG")
    if err != c.NS_OK:
        raise RemoteProtocolError(_REASON_OF_CODE[err], "C decoder")
    records = []
    for i in range(n[0]):
        r = recs[i]
        cells = bytes(ffi.buffer(r.cells, 64))
        mask = int(r.cover)
        carried = cells if mask == FULL_MASK else bytes(cells[j] for j in set_bits(mask))
        records.append(TileRecord(r.tile_id, r.version, bool(r.fine), r.quadrant,
                                  bool(r.refined), mask, carried))
    pose = Pose(hdr.pose_x_cm, hdr.pose_y_cm, hdr.pose_heading)
    digest = tuple(DigestEntry(entries[i].level, entries[i].index, entries[i].hash)
                   for i in range(n_digest[0]))
    # The DIGEST flag is the section's presence (Packet.flags stays 0, decision 0811).
    return Packet(hdr.sender_id, hdr.seq, pose, tuple(records), flags=hdr.flags & ~DIGEST_FLAG,
                  digest=digest)


def encode_frame(packet: Packet) -> bytes:
    """Encode a packet with the C encoder (the twin of netsim_protocol.codec.encode_packet)."""
    c = need_lib()
    if not isinstance(packet, Packet):
        raise LocalProtocolError(f"packet must be a Packet, got {packet!r}")
    hdr = ffi.new("ns_header_t *")
    hdr.flags = packet.flags
    hdr.version = PROTOCOL_VERSION
    hdr.sender_id = packet.sender_id
    hdr.seq = packet.seq
    hdr.pose_x_cm = packet.pose.x_cm
    hdr.pose_y_cm = packet.pose.y_cm
    hdr.pose_heading = packet.pose.heading
    recs = ffi.new("ns_record_t[]", max(1, len(packet.records)))
    for i, r in enumerate(packet.records):
        c_rec = recs[i]
        c_rec.tile_id = r.tile_id
        c_rec.version = r.version
        c_rec.fine = int(r.fine)
        c_rec.quadrant = r.quadrant
        c_rec.refined = int(r.refined)
        c_rec.cover = r.mask
        block = bytearray(64)
        for k, j in enumerate(set_bits(r.mask)):
            block[j] = r.cells[k]
        ffi.memmove(c_rec.cells, bytes(block), 64)
    entries = ffi.new("ns_digest_entry_t[]", max(1, len(packet.digest)))
    for i, e in enumerate(packet.digest):
        entries[i].level = e.level
        entries[i].index = e.index
        entries[i].hash = e.hash
    out = ffi.new("uint8_t[]", c.NS_CFG_MAX_FRAME_BYTES)
    n = ffi.new("size_t *")
    err = c.ns_bind_encode(hdr, recs, len(packet.records), entries, len(packet.digest), out,
                           c.NS_CFG_MAX_FRAME_BYTES, n)
    if err != c.NS_OK:
        raise LocalProtocolError(f"C encoder refused the packet: {_NAME_OF_CODE[err]}")
    return bytes(ffi.buffer(out, n[0]))


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE of `data` computed by the C core."""
    c = need_lib()
    out = ffi.new("uint16_t *")
    if c.ns_crc16(bytes(data), len(data), out) != c.NS_OK:
        raise LocalProtocolError("ns_crc16 failed")
    return int(out[0])


#: The export buffers of the last map size pulled: (n_tiles, buffers). Shared by every node,
#: not one set per node (a set is as large as the node's coarse map): each reader below copies
#: what it needs out of them before the next pull.
_EXPORT: list[Any] = [0, None]


def _export_buffers(n_tiles: int) -> tuple[Any, Any, Any, Any, Any]:
    """Return the shared export buffers, made anew when the map size changes."""
    if _EXPORT[0] != n_tiles:
        slots = lib.NS_CFG_REFINE_SLOTS
        _EXPORT[1] = (ffi.new("uint8_t[]", n_tiles * 64), ffi.new("uint8_t[]", slots * 256),
                      ffi.new("uint16_t[]", slots), ffi.new("uint32_t *"),
                      ffi.new("uint8_t[]", (n_tiles + 7) // 8))
        _EXPORT[0] = n_tiles
    return _EXPORT[1]


#: The changed-set buffers of the last map size read: (n_tiles, (tile ids, views, count)),
#: shared by every node like _EXPORT (each reader copies out before the next call).
_CHANGE: list[Any] = [0, None]


#: (n_tiles, the ids 0 .. n_tiles-1 as uint16_t[]) of the last map size read whole
#: (`FirmwareNode._coarse`), shared by every node.
_ALL_TILES: list[Any] = [0, None]


def _change_buffers(n_tiles: int) -> tuple[Any, Any, Any]:
    """Return the shared tile-id, view and count buffers for a map of n_tiles tiles."""
    if _CHANGE[0] != n_tiles:
        _CHANGE[1] = (ffi.new("uint16_t[]", n_tiles), ffi.new("uint8_t[]", n_tiles * 64),
                      ffi.new("size_t *"))
        _CHANGE[0] = n_tiles
    return _CHANGE[1]


class FirmwareNode:
    """A robot's protocol stack run by the C firmware core; the API of netsim_protocol.node.Node.

    Args:
        config: the node configuration; mapper "atop" or "bresenham", merge "scc",
            refine_slots the spec's, and at most the binding's NS_CFG_MAX_TILES tiles.

    Raises:
        LocalProtocolError: a configuration the firmware does not implement, naming the field.
    """

    __slots__ = ("config", "_node", "_arena", "_out", "_cap", "_applied", "_robot", "_n_tiles",
                 "_change")

    def __init__(self, config: NodeConfig) -> None:
        c = need_lib()
        if not isinstance(config, NodeConfig):
            raise LocalProtocolError(f"config must be a NodeConfig, got {config!r}")
        if config.mapper not in FIRMWARE_MAPPERS:
            raise LocalProtocolError(
                f"NodeConfig.mapper must be one of {sorted(FIRMWARE_MAPPERS)} for the firmware "
                f"stack, got {config.mapper!r}")
        if config.merge not in FIRMWARE_MERGES:
            raise LocalProtocolError(
                f"NodeConfig.merge must be 'scc' for the firmware stack, got {config.merge!r}")
        if (config.dissemination == "digest"
                and config.digest.entries_per_tick > c.NS_CFG_DIGEST_MAX_ENTRIES):
            raise LocalProtocolError(
                f"NodeConfig.digest.entries_per_tick must be <= {c.NS_CFG_DIGEST_MAX_ENTRIES} "
                f"for the firmware binding, got {config.digest.entries_per_tick}")
        if config.refine_slots != ATOP_REFINE_SLOTS:
            raise LocalProtocolError(
                f"NodeConfig.refine_slots must be {ATOP_REFINE_SLOTS} for the firmware stack, "
                f"got {config.refine_slots}")
        if config.tiles_x * config.tiles_y > c.NS_CFG_MAX_TILES:
            raise LocalProtocolError(
                f"NodeConfig.tiles_x * tiles_y must be <= {c.NS_CFG_MAX_TILES} for the firmware "
                f"binding, got {config.tiles_x * config.tiles_y}")
        cfg = ffi.new("ns_node_config_t *")
        cfg.robot_id = config.robot_id
        cfg.tiles_x = config.tiles_x
        cfg.tiles_y = config.tiles_y
        cfg.budget_bytes = config.budget_bytes
        cfg.mapper = FIRMWARE_MAPPERS[config.mapper]
        cfg.refresh_every_ticks = config.refresh_every_ticks
        cfg.dissemination = FIRMWARE_DISSEMINATIONS[config.dissemination]
        d = config.digest  # NodeConfig checked every field: the C ranges are the same
        cfg.digest.imin_ticks = d.imin_ticks
        cfg.digest.imax_ticks = d.imax_ticks
        cfg.digest.k = d.k
        cfg.digest.answer_blocks_per_tick = d.answer_blocks_per_tick
        cfg.digest.entries_per_tick = d.entries_per_tick
        self._node = ffi.new("ns_node_t *")
        # The map's per-tile arrays: exactly what this map needs (decision 0885), 8-byte
        # words as ns_node_init wants them; kept alive as long as the node.
        arena_bytes = c.ns_node_arena_bytes(config.tiles_x, config.tiles_y)
        self._arena = ffi.new("uint64_t[]", arena_bytes // 8)
        err = c.ns_node_init(self._node, cfg, self._arena, arena_bytes)
        if err != c.NS_OK:
            raise LocalProtocolError(f"ns_node_init rejected {config!r}")
        self.config = config
        self._cap = config.budget_bytes
        self._out = ffi.new("uint8_t[]", self._cap)
        self._applied = 0  # frames this node's own on_packet accepted
        self._robot: Any = None  # the C robot that receives into this node, once attached
        self._n_tiles = config.tiles_x * config.tiles_y
        # this map size's changed-set buffers (shared with every node of the size; a node of
        # another size made later replaces _CHANGE's, not this reference)
        self._change = _change_buffers(self._n_tiles)

    @property
    def observing(self) -> bool:
        """Whether ticks write beams into the map (False: the settle phase; see Node)."""
        return bool(self._node.observing)

    @observing.setter
    def observing(self, value: bool) -> None:
        if not isinstance(value, bool):
            raise LocalProtocolError(f"observing must be a bool, got {value!r}")
        if lib.ns_node_set_observing(self._node, 1 if value else 0) != lib.NS_OK:
            raise LocalProtocolError("ns_node_set_observing failed")

    @property
    def frames_applied(self) -> int:
        """Frames accepted and merged: by `on_packet`, and by the C robot receiving into it."""
        robot = self._robot
        return self._applied + (int(robot.frames_accepted) if robot is not None else 0)

    def attach_robot(self, robot: Any) -> None:
        """Count the frames the C robot `robot` (an `ns_robot_t *` over this node) accepts."""
        if self._robot is not None:
            raise LocalProtocolError("attach_robot: this node already has a robot")
        self._robot = robot

    tick_index = CField("_node", int, "Ticks run so far.")

    @property
    def rejected(self) -> dict[str, int]:
        """Frames rejected, by reason (a fresh dict, like Node.rejected's contents)."""
        slots = lib.NS_REJECT_SLOTS
        return {reason: int(self._node.rejected[-code]) if -code < slots else 0
                for reason, code in ERROR_CODES.items()}

    digest_entries_sent = CField("_node", int, "Digest entries this node put into frames.")
    digest_entries_received = CField("_node", int,
                                     "Digest entries in frames this node accepted.")
    answer_records_sent = CField("_node", int,
                                 "Full-block records this node sent because a digest asked "
                                 "for them.")

    def on_tick(self, now_ms: int, pose: Pose, beams: Sequence[Beam]) -> list[bytes]:
        """Map this tick's beams (in order), then return the one frame to broadcast."""
        c = lib
        if len(beams) > c.NS_CFG_MAX_BEAMS:
            raise LocalProtocolError(
                f"beams must hold at most {c.NS_CFG_MAX_BEAMS} beams, got {len(beams)}")
        arr = ffi.new("ns_beam_t[]", max(1, len(beams)))
        for i, b in enumerate(beams):
            arr[i] = (b.x0, b.y0, b.x1, b.y1, 1 if b.hit else 0)
        p = ffi.new("ns_pose_t *", (pose.x_cm, pose.y_cm, pose.heading))
        n = ffi.new("size_t *")
        err = c.ns_node_tick(self._node, now_ms & 0xFFFFFFFF, p, arr, len(beams), self._out,
                             self._cap, n)
        if err != c.NS_OK:
            raise LocalProtocolError(f"ns_node_tick failed: {_NAME_OF_CODE[err]}")
        return [bytes(ffi.buffer(self._out, n[0]))]

    def on_packet(self, frame: bytes, now_ms: int) -> None:
        """Validate a received frame whole, then merge its records; count any rejection."""
        data = bytes(frame)
        if lib.ns_node_on_packet(self._node, data, len(data), now_ms & 0xFFFFFFFF) == lib.NS_OK:
            self._applied += 1

    @property
    def grid(self) -> Grid:
        """A snapshot of the C map as a netsim_protocol.grid.Grid (lattice state; no masks)."""
        tx, ty = self.config.tiles_x, self.config.tiles_y
        n_tiles = tx * ty
        slots = lib.NS_CFG_REFINE_SLOTS
        coarse, fine, fine_tiles, n_stored, refined = self._pull()
        bits = bytes(ffi.buffer(refined, (n_tiles + 7) // 8))
        g = Grid.from_state(
            tx, ty, slots, [t for t in range(n_tiles) if bits[t >> 3] >> (t & 7) & 1],
            bytes(ffi.buffer(coarse, n_tiles * 64)),
            {int(fine_tiles[k]): bytes(ffi.buffer(fine + k * 256, 256))
             for k in range(n_stored[0])})
        g.tick = self.tick_index
        return g

    def _pull(self) -> tuple[Any, Any, Any, Any, Any]:
        """Copy the C map state into the export buffers and return them."""
        n_tiles = self.config.tiles_x * self.config.tiles_y
        slots = lib.NS_CFG_REFINE_SLOTS
        coarse, fine, fine_tiles, n_stored, refined = _export_buffers(n_tiles)
        err = lib.ns_bind_export(self._node, coarse, n_tiles * 64, fine, slots * 256, fine_tiles,
                                 slots, n_stored, refined, (n_tiles + 7) // 8)
        if err != lib.NS_OK:
            raise LocalProtocolError(f"ns_bind_export failed: {_NAME_OF_CODE[err]}")
        return coarse, fine, fine_tiles, n_stored, refined

    def take_changed(self) -> list[int]:
        """Return (ascending) and empty the tiles whose coarse view rose since the last take.

        `ns_node_take_changed`: own ticks and merged frames alike (decision 0910).
        """
        return self.take_views()[0]

    def take_views(self) -> tuple[list[int], bytes]:
        """Take the changed set and read those tiles' coarse views, in one C call.

        Returns (tiles ascending, their views: 64 bytes each in that order).
        """
        tiles, views, n = self._change
        err = lib.ns_bind_take_views(self._node, tiles, self._n_tiles, n, views)
        if err:  # NS_OK is 0
            raise LocalProtocolError(f"ns_bind_take_views failed: {_NAME_OF_CODE[err]}")
        k = n[0]
        if not k:
            return [], b""
        # ffi.unpack of an integer array is a new list already
        return ffi.unpack(tiles, k), ffi.buffer(views, 64 * k)[:]

    def coarse_views(self, tiles: Sequence[int]) -> bytes:
        """Return the coarse views of `tiles`, 64 bytes each in that order."""
        k = len(tiles)
        if not k:
            return b""
        n_tiles = self.config.tiles_x * self.config.tiles_y
        buf, views, _n = _change_buffers(n_tiles)
        if k > n_tiles:
            raise LocalProtocolError(f"coarse_views: {k} tiles; the map has {n_tiles}")
        buf[0:k] = tiles
        err = lib.ns_node_coarse_views(self._node, buf, k, views)
        if err != lib.NS_OK:
            raise LocalProtocolError(f"coarse_views: a tile off the map in {list(tiles)[:8]}")
        return bytes(ffi.buffer(views, 64 * k))

    def _coarse(self) -> Any:
        """Copy the whole coarse view into the shared view buffer and return it.

        `ns_node_coarse_views` over every tile: the same bytes as the export's coarse part
        (both copy the map's coarse blocks), without exporting the fine tiles (decision 1006).
        """
        n_tiles = self.config.tiles_x * self.config.tiles_y
        _ids, views, _n = _change_buffers(n_tiles)
        if _ALL_TILES[0] != n_tiles:  # the ids 0 .. n_tiles-1, once per map size
            _ALL_TILES[1] = ffi.new("uint16_t[]", list(range(n_tiles)))
            _ALL_TILES[0] = n_tiles
        err = lib.ns_node_coarse_views(self._node, _ALL_TILES[1], n_tiles, views)
        if err != lib.NS_OK:
            raise LocalProtocolError(f"ns_node_coarse_views failed: {_NAME_OF_CODE[err]}")
        return views

    def coarse_bytes(self) -> bytes:
        """Return the coarse view, tile-major (tile t is bytes [t*64, t*64+64)), as Grid.coarse."""
        n_tiles = self.config.tiles_x * self.config.tiles_y
        return bytes(ffi.buffer(self._coarse(), n_tiles * 64))

    def classify(self) -> np.ndarray:
        """Return the node's map view, int8 [cy, cx]: -1 free, 0 unknown, +1 occupied."""
        tx, ty = self.config.tiles_x, self.config.tiles_y
        flat = np.frombuffer(ffi.buffer(self._coarse(), tx * ty * 64), dtype=np.uint8)
        # the classes per cell first (a table look-up per byte), then the one reordering copy
        cls = CLASS_LUT[flat]
        return np.ascontiguousarray(
            cls.reshape(ty, tx, 8, 8).transpose(0, 2, 1, 3)).reshape(ty * 8, tx * 8)
