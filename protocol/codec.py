"""Encode and decode wire frames (docs/protocol.md has the format and the promises).

Encoding is canonical: a value has exactly one byte form, so `decode` rejects any body the
encoder would not have produced (`non_canonical`) and `encode(decode(b)) == b` for every
accepted frame. Decoding is total: arbitrary bytes give a `Packet` or raise
`RemoteProtocolError` with a reason, nothing else, and no read goes past the CRC trailer.

The checks run in a fixed order so that the Python and C decoders name the same reason for
the same frame (docs/protocol.md, "Rejection reasons"). Speed matters here: the simulator
decodes thousands of frames per simulated second, so the decoder works on `bytes` slices,
`struct`, `int.from_bytes` and precomputed tables, and builds records without re-running
the checks it has just made.

The three body encodings are a table, `ENCODINGS`: per encoding id a reader and a writer,
the twins of `decode_full` / `decode_rle` / `decode_maj` and the body writers of
firmware/src/ns_codec.c. The frame and record headers are read and written around them.
"""

from __future__ import annotations

import struct
from collections import Counter
from collections.abc import Callable
from functools import lru_cache
from typing import NamedTuple, TypeVar

from netsim_protocol._generated import (
    BLOCK_CELLS,
    BLOCK_MASK_BYTES,
    CRC_BYTES,
    DIGEST_COUNT_BYTES,
    DIGEST_ENTRY_BYTES,
    DIGEST_FLAG,
    DIGEST_MAX_LEVEL,
    ENC_FULL,
    ENC_MAJ,
    ENC_RLE,
    HEADER_BYTES,
    LIMITS_MAX_FRAME_BYTES,
    PACKET_OVERHEAD_BYTES,
    PROTOCOL_VERSION,
    RECORD_HEADER_BYTES,
    RECORD_META_ENC_MASK,
    RECORD_META_FINE_SHIFT,
    RECORD_META_QUADRANT_MASK,
    RECORD_META_QUADRANT_SHIFT,
    RECORD_META_REFINED_SHIFT,
    RECORD_META_RESERVED_MASK,
    SENDER_ID_RESERVED,
    VERSION_MAX_VALUE,
)
from netsim_protocol.cells import FULL_MASK, cells_rank
from netsim_protocol.crc import crc16
from netsim_protocol.errors import LocalProtocolError, RemoteProtocolError
from netsim_protocol.records import (
    MAJ_MIN_MAJORITY,
    MAJ_PREFIX_BYTES,
    DigestEntry,
    Packet,
    Pose,
    TileRecord,
)

# "<" is little-endian with no padding: the header is flags|version<<4, sender (u16), seq, x,
# y, heading, record count; a record header is tile id, version, meta; a digest entry is
# level, index, hash.
_HEADER = struct.Struct("<BHHhhBB")
_RECORD = struct.Struct("<HHB")
_DIGEST_ENTRY = struct.Struct("<BHI")
assert _HEADER.size == HEADER_BYTES and _RECORD.size == RECORD_HEADER_BYTES
assert _DIGEST_ENTRY.size == DIGEST_ENTRY_BYTES and DIGEST_COUNT_BYTES == 1

_FINE_BIT = 1 << RECORD_META_FINE_SHIFT
_REFINED_BIT = 1 << RECORD_META_REFINED_SHIFT
_ENC_INVALID = RECORD_META_ENC_MASK  # enc 3: no encoding has this id
_RESERVED_SENDER = SENDER_ID_RESERVED
# Header flags the plain decoder accepts: DIGEST only (AUTH frames are opened by auth.py).
_PLAIN_FLAGS = DIGEST_FLAG
# A FULL body is canonical only if no value occurs often enough for MAJ to be smaller.
_FULL_MAX_REPEAT = MAJ_MIN_MAJORITY - 1
_FULL_PIGEONHOLE = BLOCK_CELLS - _FULL_MAX_REPEAT
# A MAJ body is canonical only with fewer exceptions than this (else FULL is as small).
_MAJ_MAX_EXCEPTIONS = BLOCK_CELLS - MAJ_MIN_MAJORITY


def _meta_fault(meta: int) -> str | None:
    """Return why a record's meta byte is out of range, or None when it is valid."""
    if meta & RECORD_META_ENC_MASK == _ENC_INVALID:
        return "enc 3"
    if meta & RECORD_META_RESERVED_MASK:
        return "reserved meta bits set"
    if meta & _FINE_BIT and not meta & _REFINED_BIT:
        return "fine without refined"
    if meta & RECORD_META_QUADRANT_MASK and not meta & _FINE_BIT:
        return "quadrant without fine"
    return None


# meta byte -> (enc, fine, quadrant, refined), or None when it is out of range: one lookup
# replaces six bit tests per record on the decoder's hot path.
_META_TABLE: list[tuple[int, bool, int, bool] | None] = [
    None if _meta_fault(m) else (
        m & RECORD_META_ENC_MASK, bool(m & _FINE_BIT),
        (m & RECORD_META_QUADRANT_MASK) >> RECORD_META_QUADRANT_SHIFT, bool(m & _REFINED_BIT))
    for m in range(256)
]


def packet_overhead_bytes() -> int:
    """Return the bytes every frame spends on the header and CRC trailer (13 in wire v2)."""
    return PACKET_OVERHEAD_BYTES


def record_wire_size(record: TileRecord) -> int:
    """Return the bytes `record` takes on the wire (record header included), without encoding."""
    return record._wire_size


def record_encoding(record: TileRecord) -> int:
    """Return the body encoding the codec uses for `record`: ENC_FULL, ENC_RLE or ENC_MAJ."""
    return record._enc


def _meta(record: TileRecord) -> int:
    return (record._enc | (record.fine << RECORD_META_FINE_SHIFT)
            | (record.quadrant << RECORD_META_QUADRANT_SHIFT)
            | (record.refined << RECORD_META_REFINED_SHIFT))


def _reject(reason: str, detail: str) -> RemoteProtocolError:
    return RemoteProtocolError(reason, detail)


# ---- the body encodings: one reader and one writer each ------------------------------------
# A reader gets the frame, the offset of the body, the end of the records (the CRC's offset)
# and the record's index (for the message), checks the body in the order of docs/protocol.md
# and returns (cells carried, mask, offset after the body, majority byte or -1). A writer
# returns the body bytes of a record whose `encoding` is its own.
Body = tuple[bytes, int, int, int]


def _read_full(frame: bytes, off: int, end: int, index: int) -> Body:
    stop = off + BLOCK_CELLS
    if stop > end:
        raise _reject("short", f"record {index}: FULL body runs past the CRC")
    cells = frame[off:stop]
    # With more distinct values than this, no value can repeat often enough for MAJ.
    if (len(set(cells)) <= _FULL_PIGEONHOLE
            and max(Counter(cells).values()) > _FULL_MAX_REPEAT):
        raise _reject("non_canonical", f"record {index}: MAJ is smaller than FULL")
    return cells, FULL_MASK, stop, -1


def _write_full(record: TileRecord) -> bytes:
    return record.cells


def _read_rle(frame: bytes, off: int, end: int, index: int) -> Body:
    if off >= end:
        raise _reject("short", f"record {index}: RLE pair count runs past the CRC")
    pair_count = frame[off]
    off += 1
    if pair_count == 0:
        raise _reject("non_canonical", f"record {index}: RLE with no pairs")
    stop = off + 2 * pair_count
    if stop > end:
        raise _reject("short", f"record {index}: RLE pairs run past the CRC")
    mask = 0
    pos = 0
    first = True
    for i in range(off, stop, 2):
        skip = frame[i]
        take = frame[i + 1]
        if take == 0:
            raise _reject("non_canonical", f"record {index}: RLE take 0")
        if skip == 0 and not first:
            raise _reject("non_canonical", f"record {index}: RLE skip 0 after a run")
        first = False
        pos += skip
        if pos + take > BLOCK_CELLS:
            raise _reject("non_canonical", f"record {index}: RLE runs past cell 63")
        mask |= ((1 << take) - 1) << pos
        pos += take
    off = stop
    if mask == FULL_MASK:
        raise _reject("non_canonical", f"record {index}: RLE covering every cell")
    stop = off + mask.bit_count()
    if stop > end:
        raise _reject("short", f"record {index}: RLE cells run past the CRC")
    return frame[off:stop], mask, stop, -1


def _write_rle(record: TileRecord) -> bytes:
    pairs = bytearray()
    mask = record.mask
    while mask:
        skip = (mask & -mask).bit_length() - 1
        mask >>= skip
        take = (~mask & (mask + 1)).bit_length() - 1
        mask >>= take
        pairs.append(skip)
        pairs.append(take)
    return bytes([len(pairs) // 2]) + bytes(pairs) + record.cells


def _read_maj(frame: bytes, off: int, end: int, index: int) -> Body:
    stop = off + MAJ_PREFIX_BYTES
    if stop > end:
        raise _reject("short", f"record {index}: MAJ prefix runs past the CRC")
    major = frame[off]
    bitmap = int.from_bytes(frame[off + 1:stop], "little")
    off = stop
    exceptions = bitmap.bit_count()
    if exceptions > _MAJ_MAX_EXCEPTIONS:
        raise _reject("non_canonical",
                      f"record {index}: MAJ with {exceptions} exceptions, FULL is smaller")
    stop = off + exceptions
    if stop > end:
        raise _reject("short", f"record {index}: MAJ exceptions run past the CRC")
    values = frame[off:stop]
    if major in values:
        raise _reject("non_canonical", f"record {index}: MAJ exception equals majority")
    major_count = BLOCK_CELLS - exceptions
    if exceptions >= major_count:  # only then can an exception value rival it
        counts = Counter(values)
        top = max(counts.values())
        if top > major_count or (top == major_count and min(
                v for v, c in counts.items() if c == top) < major):
            raise _reject("non_canonical",
                          f"record {index}: MAJ value {major} is not the majority")
    if exceptions:
        buf = bytearray((major,)) * BLOCK_CELLS
        j = 0
        while bitmap:
            low = bitmap & -bitmap
            buf[low.bit_length() - 1] = values[j]
            j += 1
            bitmap ^= low
        cells = bytes(buf)
    else:
        cells = bytes((major,)) * BLOCK_CELLS
    return cells, FULL_MASK, stop, major


# _EXCEPTION_DIGITS[m] maps byte m to "0" and every other byte to "1": translating a block
# with it and reading the reversed digits in base 2 gives the exception bitmap at C speed.
_EXCEPTION_DIGITS = [bytes(48 if b == m else 49 for b in range(256)) for m in range(256)]


def _write_maj(record: TileRecord) -> bytes:
    cells, major = record.cells, record._major
    bitmap = int(cells.translate(_EXCEPTION_DIGITS[major])[::-1], 2)
    exceptions = cells.replace(bytes((major,)), b"")
    return bytes((major,)) + bitmap.to_bytes(BLOCK_MASK_BYTES, "little") + exceptions


class Encoding(NamedTuple):
    """One body encoding: how its body is read (and checked) and written."""

    read: Callable[[bytes, int, int, int], Body]
    write: Callable[[TileRecord], bytes]


ENCODINGS: dict[int, Encoding] = {
    ENC_FULL: Encoding(_read_full, _write_full),
    ENC_RLE: Encoding(_read_rle, _write_rle),
    ENC_MAJ: Encoding(_read_maj, _write_maj),
}
"""Encoding id (the meta byte's enc field) -> its reader and writer."""
_READERS = {enc: e.read for enc, e in ENCODINGS.items()}
_WRITERS = {enc: e.write for enc, e in ENCODINGS.items()}


def encode_record(record: TileRecord) -> bytes:
    """Return the canonical wire bytes of one record: its 5-byte header and its body."""
    if type(record) is not TileRecord:
        raise LocalProtocolError(f"record must be a TileRecord, got {record!r}")
    head = _RECORD.pack(record.tile_id, record.version, _meta(record))
    return head + _WRITERS[record._enc](record)


def encode_digest(entries: tuple[DigestEntry, ...]) -> bytes:
    """Return the digest section for `entries` (entry count, then the entries); b"" for none.

    `entries` must be a valid `Packet.digest` (the Packet checks order and count).
    """
    if not entries:
        return b""
    pack = _DIGEST_ENTRY.pack
    return bytes((len(entries),)) + b"".join(pack(e.level, e.index, e.hash) for e in entries)


def encode_packet(packet: Packet) -> bytes:
    """Return the canonical frame for `packet`: header, records, digest, CRC-16 trailer.

    The digest section (and the DIGEST flag) is written only when `packet.digest` has
    entries; the CRC trailer is little-endian.
    """
    if type(packet) is not Packet:
        raise LocalProtocolError(f"packet must be a Packet, got {packet!r}")
    pose = packet.pose
    digest = packet.digest
    flags = packet.flags | (DIGEST_FLAG if digest else 0)
    parts = [_HEADER.pack(flags | (PROTOCOL_VERSION << 4), packet.sender_id, packet.seq,
                          pose.x_cm, pose.y_cm, pose.heading, len(packet.records))]
    parts.extend(encode_record(r) for r in packet.records)
    if digest:
        parts.append(encode_digest(digest))
    body = b"".join(parts)
    return body + crc16(body).to_bytes(CRC_BYTES, "little")


def _new_record(tile_id: int, version: int, fine: bool, quadrant: int, refined: bool,
                mask: int, cells: bytes, enc: int, size: int, major: int) -> TileRecord:
    # The decoder has already made every check __post_init__ makes (the test suite holds the
    # two to the same set of values), so it builds the value directly: this halves decode time.
    r = object.__new__(TileRecord)
    setattr_ = object.__setattr__
    setattr_(r, "tile_id", tile_id)
    setattr_(r, "version", version)
    setattr_(r, "fine", fine)
    setattr_(r, "quadrant", quadrant)
    setattr_(r, "refined", refined)
    setattr_(r, "mask", mask)
    setattr_(r, "cells", cells)
    setattr_(r, "_enc", enc)
    setattr_(r, "_wire_size", size)
    setattr_(r, "_major", major)
    return r


def check_envelope(frame: bytes) -> bytes:
    """Check what every frame shares, plain or sealed: size, CRC trailer and wire version.

    These are the first checks of the order in docs/protocol.md (oversize, short, crc,
    bad_version); the plain decoder and the authenticated opener both start with them.

    Returns:
        The frame as `bytes`.

    Raises:
        RemoteProtocolError: oversize, short, crc or bad_version.
        LocalProtocolError: `frame` is not bytes-like (API misuse).
    """
    if not isinstance(frame, (bytes, bytearray, memoryview)):
        raise LocalProtocolError(f"frame must be bytes, got {type(frame).__name__}")
    frame = bytes(frame)
    n = len(frame)
    if n > LIMITS_MAX_FRAME_BYTES:
        raise _reject("oversize", f"{n} bytes > limits.max_frame_bytes {LIMITS_MAX_FRAME_BYTES}")
    if n < PACKET_OVERHEAD_BYTES:
        raise _reject("short", f"{n} bytes < {PACKET_OVERHEAD_BYTES} (header + CRC)")
    end = n - CRC_BYTES
    if crc16(frame[:end]) != int.from_bytes(frame[end:], "little"):
        raise _reject("crc", "trailer does not match")
    if frame[0] >> 4 != PROTOCOL_VERSION:
        raise _reject("bad_version", f"version {frame[0] >> 4}, expected {PROTOCOL_VERSION}")
    return frame


def decode_packet(frame: bytes) -> Packet:
    """Parse and validate a whole frame.

    Args:
        frame: the received bytes, CRC trailer included.

    Returns:
        The packet; its records are already checked, so applying them cannot fail.

    Raises:
        RemoteProtocolError: with `reason` one of oversize, short, crc, bad_version,
            bad_flags, range, non_canonical, trailing. Nothing else escapes. The digest
            section (flag DIGEST) is read after the records and checked by `_read_digest`.
    """
    frame = check_envelope(frame)
    n = len(frame)
    end = n - CRC_BYTES
    control, sender, seq, x_cm, y_cm, heading, count = _HEADER.unpack_from(frame, 0)
    if control & 0x0F & ~_PLAIN_FLAGS:
        raise _reject("bad_flags", f"flags 0x{control & 0x0F:X}")
    if sender == _RESERVED_SENDER:
        raise _reject("range", f"sender_id {_RESERVED_SENDER} is reserved")
    meta_table = _META_TABLE
    readers = _READERS
    off = HEADER_BYTES
    records = []
    for index in range(count):
        if off + RECORD_HEADER_BYTES > end:
            raise _reject("short", f"record {index}: header runs past the CRC")
        tile_id, version, meta = _RECORD.unpack_from(frame, off)
        off += RECORD_HEADER_BYTES
        decoded_meta = meta_table[meta]
        if decoded_meta is None:
            raise _reject("range", f"record {index}: {_meta_fault(meta)}")
        enc, fine, quadrant, refined = decoded_meta
        if version > VERSION_MAX_VALUE:
            raise _reject("range", f"record {index}: version {version} > {VERSION_MAX_VALUE}")
        cells, mask, stop, major = readers[enc](frame, off, end, index)
        size = RECORD_HEADER_BYTES + stop - off
        off = stop
        rank = cells_rank(cells)
        if version < rank:
            raise _reject("range", f"record {index}: version {version} < rank of its cells {rank}")
        records.append(_new_record(tile_id, version, fine, quadrant, refined, mask, cells,
                                   enc, size, major))
    digest: tuple[DigestEntry, ...] = ()
    if control & DIGEST_FLAG:
        digest, off = _read_digest(frame, off, end)
    if off != end:
        raise _reject("trailing", f"{end - off} bytes between the last record and the CRC")
    pose = object.__new__(Pose)
    object.__setattr__(pose, "x_cm", x_cm)
    object.__setattr__(pose, "y_cm", y_cm)
    object.__setattr__(pose, "heading", heading)
    packet = object.__new__(Packet)
    object.__setattr__(packet, "sender_id", sender)
    object.__setattr__(packet, "seq", seq)
    object.__setattr__(packet, "pose", pose)
    object.__setattr__(packet, "records", tuple(records))
    object.__setattr__(packet, "flags", 0)
    object.__setattr__(packet, "digest", digest)
    return packet


def _read_digest(frame: bytes, off: int, end: int) -> tuple[tuple[DigestEntry, ...], int]:
    """Read and check the digest section at `off` (records end there); return it and its end.

    Checks, in this order (the C decoder's): the count byte fits (short), count >= 1
    (non_canonical), the entries fit (short), then per entry in wire order its level and
    index (range) and its order after the previous entry (non_canonical).
    """
    if off >= end:
        raise _reject("short", "digest entry count runs past the CRC")
    count = frame[off]
    off += DIGEST_COUNT_BYTES
    if count == 0:
        raise _reject("non_canonical", "DIGEST flag with 0 entries")
    stop = off + DIGEST_ENTRY_BYTES * count
    if stop > end:
        raise _reject("short", f"digest of {count} entries runs past the CRC")
    entries = []
    prev = -1
    setattr_ = object.__setattr__
    for i, (level, index, hash_) in enumerate(_DIGEST_ENTRY.iter_unpack(frame[off:stop])):
        if level > DIGEST_MAX_LEVEL:
            raise _reject("range", f"digest entry {i}: level {level} > {DIGEST_MAX_LEVEL}")
        if level == DIGEST_MAX_LEVEL and index:
            raise _reject("range", f"digest entry {i}: index {index} at level {level}")
        key = level << 16 | index
        if key <= prev:
            raise _reject("non_canonical",
                          f"digest entry {i}: ({level}, {index}) does not follow the previous")
        prev = key
        e = object.__new__(DigestEntry)
        setattr_(e, "level", level)
        setattr_(e, "index", index)
        setattr_(e, "hash", hash_)
        entries.append(e)
    return tuple(entries), stop


_T = TypeVar("_T")


def memo_on_bytes(decode: Callable[[bytes], _T], maxsize: int = 1024) -> Callable[[bytes], _T]:
    """Return `decode` memoised on the frame's bytes (at most `maxsize` results kept alive).

    In the simulator one broadcast frame reaches many receivers, each of which would decode
    the same bytes; a pure decode with an immutable result can be shared, invisibly except
    in speed. What `decode` raises is not cached (it is raised again every time). Frames
    that are not `bytes` are decoded uncached.
    """
    cached = lru_cache(maxsize=maxsize)(decode)

    def memoised(frame: bytes) -> _T:
        if type(frame) is not bytes:
            return decode(frame)
        return cached(frame)

    return memoised


decode_packet_cached = memo_on_bytes(decode_packet)
"""`decode_packet(frame)` memoised on the frame's bytes (`memo_on_bytes`): the same Packet or
the same RemoteProtocolError."""
