"""The protocol's messages as small frozen values, checked when built.

Everything the decoder would reject is impossible to construct here, so `encode_packet` of
any value that exists yields a frame that `decode_packet` accepts, and back. A bad field
raises `LocalProtocolError` naming the field and its allowed range.

A `TileRecord` also works out, once, which body encoding the codec will use and how many
bytes it takes on the wire (kept in private slots), because the packer asks for the size of
many candidate records per tick.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from netsim_protocol._generated import (
    BLOCK_CELLS,
    BLOCK_MASK_BYTES,
    DIGEST_COUNT_BYTES,
    DIGEST_ENTRY_BYTES,
    DIGEST_FANOUT,
    DIGEST_MAX_ENTRIES,
    DIGEST_MAX_LEVEL,
    ENC_FULL,
    ENC_MAJ,
    ENC_RLE,
    GEOMETRY_MAX_TILES,
    LIMITS_MAX_FRAME_BYTES,
    LIMITS_MAX_RECORDS,
    PACKET_OVERHEAD_BYTES,
    QUADRANTS,
    RECORD_HEADER_BYTES,
    SENDER_ID_MAX,
    VERSION_MAX_VALUE,
)
from netsim_protocol.cells import FULL_MASK, cells_rank
from netsim_protocol.errors import LocalProtocolError

# A MAJ body is the majority byte, the exception bitmap, then one byte per exception.
MAJ_PREFIX_BYTES = 1 + BLOCK_MASK_BYTES
# MAJ beats FULL only when strictly smaller (tie: FULL), i.e. when the majority value occurs
# at least this often.
MAJ_MIN_MAJORITY = MAJ_PREFIX_BYTES + 1

_I16 = (-(1 << 15), (1 << 15) - 1)


def _check_int(owner: str, name: str, value: object, lo: int, hi: int) -> None:
    if type(value) is not int:
        raise LocalProtocolError(
            f"{owner}.{name} must be an int in {lo}..{hi}, got {type(value).__name__} {value!r}")
    if not lo <= value <= hi:
        raise LocalProtocolError(f"{owner}.{name} must be in {lo}..{hi}, got {value}")


def _packet_tuple(packet: object, name: str, value: Any, item: str, max_n: int,
                  unit: str) -> tuple[Any, ...]:
    # Packet.records and Packet.digest: a tuple (a list is taken and stored as one) of at
    # most max_n; the items' own checks are the caller's.
    if type(value) is not tuple:
        if not isinstance(value, list):
            raise LocalProtocolError(
                f"Packet.{name} must be a tuple of {item}, got {type(value).__name__}")
        value = tuple(value)
        object.__setattr__(packet, name, value)
    if len(value) > max_n:
        raise LocalProtocolError(f"Packet.{name} must hold 0..{max_n} {unit}, got {len(value)}")
    return value


def _check_bool(owner: str, name: str, value: object) -> None:
    if type(value) is not bool:
        raise LocalProtocolError(f"{owner}.{name} must be a bool, got {value!r}")


def majority(cells: bytes) -> tuple[int, int]:
    """Return (value, count) of the most frequent byte of `cells`; ties go to the smallest value."""
    n = len(cells)
    if not n:
        return 0, 0
    # Map blocks are mostly one value (unknown or free): a value held by more than half the
    # cells is the unique majority, and two C-level counts usually find it.
    for value in (cells[0], cells[n - 1]):
        count = cells.count(value)
        if 2 * count > n:
            return value, count
    # Otherwise one C-level count per distinct value (a block holds few), ascending so that
    # the first best is the smallest value (decision 0996: cheaper than a Counter).
    best_value = best_count = 0
    for value in sorted(set(cells)):
        count = cells.count(value)
        if count > best_count:
            best_value, best_count = value, count
    return best_value, best_count
def run_count(mask: int) -> int:
    """Return the number of maximal runs of set bits in `mask` (the RLE pair count)."""
    return (mask & ~(mask << 1)).bit_count()


@dataclass(frozen=True, slots=True)
class Pose:
    """The sender's pose estimate as carried in the header.

    Attributes:
        x_cm: x in centimetres, -32768..32767.
        y_cm: y in centimetres, -32768..32767.
        heading: 1/256 of a turn counter-clockwise from +x, 0..255.
    """

    x_cm: int
    y_cm: int
    heading: int

    def __post_init__(self) -> None:
        _check_int("Pose", "x_cm", self.x_cm, *_I16)
        _check_int("Pose", "y_cm", self.y_cm, *_I16)
        _check_int("Pose", "heading", self.heading, 0, 255)


@dataclass(frozen=True, slots=True)
class TileRecord:
    """One 64-cell block of a tile: the whole coarse tile, or one quadrant of its fine cells.

    Attributes:
        tile_id: row-major tile index, 0..65535 (a node rejects ids outside its own map).
        version: the sender's rank of the whole tile, 0..version.max_value, and at least the
            rank of the cells carried here.
        fine: the block is quadrant `quadrant` of a refined tile's 16 x 16 fine cells.
        quadrant: 0..3 (q = qy * 2 + qx) when fine, else 0.
        refined: the sender holds the tile refined; required when fine.
        mask: bit i set when cell i (i = y * 8 + x within the block) is carried; non-zero.
        cells: one byte per set bit of `mask`, in index order.
    """

    tile_id: int
    version: int
    fine: bool
    quadrant: int
    refined: bool
    mask: int
    cells: bytes
    # Derived once by __post_init__ for the codec; not part of the value.
    _enc: int = field(init=False, repr=False, compare=False)
    _wire_size: int = field(init=False, repr=False, compare=False)
    _major: int = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        # The header fields' usual case in one expression (decision 0996: speed only); any
        # other value takes the checks that name the field.
        if not (type(self.tile_id) is int and type(self.version) is int
                and type(self.quadrant) is int and type(self.fine) is bool
                and type(self.refined) is bool and 0 <= self.tile_id <= 0xFFFF
                and 0 <= self.version <= VERSION_MAX_VALUE
                and 0 <= self.quadrant < QUADRANTS):
            _check_int("TileRecord", "tile_id", self.tile_id, 0, 0xFFFF)
            _check_int("TileRecord", "version", self.version, 0, VERSION_MAX_VALUE)
            _check_bool("TileRecord", "fine", self.fine)
            _check_bool("TileRecord", "refined", self.refined)
            _check_int("TileRecord", "quadrant", self.quadrant, 0, QUADRANTS - 1)
        if self.fine and not self.refined:
            raise LocalProtocolError("TileRecord.refined must be True when fine is True")
        if self.quadrant and not self.fine:
            raise LocalProtocolError(
                f"TileRecord.quadrant must be 0 when fine is False, got {self.quadrant}")
        if type(self.mask) is not int or not 0 < self.mask <= FULL_MASK:
            raise LocalProtocolError(
                f"TileRecord.mask must be an int in 1..2**{BLOCK_CELLS}-1, got {self.mask!r}")
        cells = self.cells
        if type(cells) is not bytes:
            if not isinstance(cells, (bytearray, memoryview)):
                raise LocalProtocolError(
                    f"TileRecord.cells must be bytes, got {type(cells).__name__}")
            cells = bytes(cells)
            object.__setattr__(self, "cells", cells)
        count = self.mask.bit_count()
        if len(cells) != count:
            raise LocalProtocolError(
                f"TileRecord.cells must hold popcount(mask) = {count} bytes, got {len(cells)}")
        rank = cells_rank(cells)
        if self.version < rank:
            raise LocalProtocolError(
                f"TileRecord.version must be >= the rank of its cells ({rank}), "
                f"got {self.version}")
        if self.mask == FULL_MASK:
            major, major_count = majority(cells)
            if major_count >= MAJ_MIN_MAJORITY:
                enc, body = ENC_MAJ, MAJ_PREFIX_BYTES + BLOCK_CELLS - major_count
            else:
                enc, body = ENC_FULL, BLOCK_CELLS
        else:
            major = -1
            enc, body = ENC_RLE, 1 + 2 * run_count(self.mask) + count
        object.__setattr__(self, "_enc", enc)
        object.__setattr__(self, "_wire_size", RECORD_HEADER_BYTES + body)
        object.__setattr__(self, "_major", major)

    @property
    def wire_size(self) -> int:
        """Bytes this record takes on the wire, its 5-byte header included."""
        return self._wire_size

    @property
    def encoding(self) -> int:
        """The body encoding the codec uses: ENC_FULL (0), ENC_RLE (1) or ENC_MAJ (2)."""
        return self._enc

    @property
    def covers_all(self) -> bool:
        """True when the record carries every cell of its block (FULL or MAJ on the wire)."""
        return self.mask == FULL_MASK


@dataclass(frozen=True, slots=True, order=True)
class DigestEntry:
    """One node of the sender's hash tree over its tiles (decision 0810), carried in a digest.

    Ordered by (level, index, hash), so sorting entries gives their wire order.

    Attributes:
        level: 0 (a tile) .. digest.max_level (4).
        index: the node's index at its level, 0..65535; only 0 exists at digest.max_level.
        hash: the node's hash, u32; 0 means "nothing here" (every tile below is bottom).
    """

    level: int
    index: int
    hash: int

    def __post_init__(self) -> None:
        level, index, hash_ = self.level, self.index, self.hash
        # The usual case in one expression (decision 0996: speed only).
        if (type(level) is int and type(index) is int and type(hash_) is int
                and 0 <= level < DIGEST_MAX_LEVEL and 0 <= index <= 0xFFFF
                and 0 <= hash_ <= 0xFFFFFFFF):
            return
        _check_int("DigestEntry", "level", level, 0, DIGEST_MAX_LEVEL)
        _check_int("DigestEntry", "index", index, 0, 0 if level == DIGEST_MAX_LEVEL else 0xFFFF)
        _check_int("DigestEntry", "hash", hash_, 0, 0xFFFFFFFF)


def tree_root_level(n_tiles: int) -> int:
    """Return the root level R of the digest tree over `n_tiles` tiles (1..geometry.max_tiles).

    R is the smallest L >= 1 with fanout^L >= n_tiles (decision 0810); the tree has levels
    0..R and the root is node (R, 0).
    """
    if type(n_tiles) is not int or not 1 <= n_tiles <= GEOMETRY_MAX_TILES:
        raise LocalProtocolError(
            f"n_tiles must be an int in 1..{GEOMETRY_MAX_TILES}, got {n_tiles!r}")
    level, span = 1, DIGEST_FANOUT
    while span < n_tiles:
        level += 1
        span *= DIGEST_FANOUT
    return level


def tree_level_nodes(n_tiles: int, level: int) -> int:
    """Return how many nodes level `level` of the tree over `n_tiles` tiles has (0 above R)."""
    if level > tree_root_level(n_tiles):
        return 0
    span = DIGEST_FANOUT ** level  # int pow
    return (n_tiles + span - 1) // span


def digest_wire_size(count: int) -> int:
    """Return the bytes a digest section of `count` entries takes (0 for no section)."""
    return DIGEST_COUNT_BYTES + DIGEST_ENTRY_BYTES * count if count else 0


@dataclass(frozen=True, slots=True)
class Packet:
    """One broadcast frame: who sent it, where it was, and the tile records it carries.

    Attributes:
        sender_id: robot id, 0..65534 (65535 is reserved).
        seq: per-sender packet counter, 0..65535, wraps; informative only.
        pose: the sender's pose estimate.
        records: at most limits.max_records records; the whole frame must fit
            limits.max_frame_bytes.
        flags: must be 0: the codec writes the DIGEST flag from `digest` and `seal_frame`
            sets AUTH, so neither is a free field of the value.
        digest: the digest section's entries, at most digest.max_entries, strictly increasing
            by (level, index); empty means no section (and no DIGEST flag on the wire).
    """

    sender_id: int
    seq: int
    pose: Pose
    records: tuple[TileRecord, ...]
    flags: int = 0
    digest: tuple[DigestEntry, ...] = ()

    def __post_init__(self) -> None:
        _check_int("Packet", "sender_id", self.sender_id, 0, SENDER_ID_MAX)
        _check_int("Packet", "seq", self.seq, 0, 0xFFFF)
        _check_int("Packet", "flags", self.flags, 0, 0)
        if type(self.pose) is not Pose:
            raise LocalProtocolError(f"Packet.pose must be a Pose, got {self.pose!r}")
        records = _packet_tuple(self, "records", self.records, "TileRecord", LIMITS_MAX_RECORDS,
                                "records")
        size = PACKET_OVERHEAD_BYTES
        for r in records:
            if type(r) is not TileRecord:
                raise LocalProtocolError(f"Packet.records must hold TileRecord, got {r!r}")
            size += r._wire_size
        digest = _packet_tuple(self, "digest", self.digest, "DigestEntry", DIGEST_MAX_ENTRIES,
                               "entries")
        prev: DigestEntry | None = None
        for e in digest:
            if type(e) is not DigestEntry:
                raise LocalProtocolError(f"Packet.digest must hold DigestEntry, got {e!r}")
            if prev is not None and (e.level, e.index) <= (prev.level, prev.index):
                raise LocalProtocolError(
                    "Packet.digest must be strictly increasing by (level, index), got "
                    f"({e.level}, {e.index}) after ({prev.level}, {prev.index})")
            prev = e
        size += digest_wire_size(len(digest))
        if size > LIMITS_MAX_FRAME_BYTES:
            raise LocalProtocolError(
                f"Packet.records and Packet.digest take {size} bytes on the wire, more than "
                f"limits.max_frame_bytes = {LIMITS_MAX_FRAME_BYTES}")

    @property
    def wire_size(self) -> int:
        """Bytes of the encoded frame, header, digest section and CRC included."""
        return (PACKET_OVERHEAD_BYTES + sum(r._wire_size for r in self.records)  # int sum
                + digest_wire_size(len(self.digest)))
