"""Write the protocol's test vectors: JSON files that the Python and C test suites both replay.

`python -m netsim_protocol.vectors.make_vectors` rewrites `protocol/vectors/*.json`;
`--check` writes nothing and exits 1 naming any file that differs. Valid frames are built
from their fields with the Python encoder; invalid frames are built byte by byte here (never
with the encoder), each with exactly one fault, and given a correct CRC unless the fault is
the CRC itself, so that every decoder must name the same reason whatever order it checks in.

File formats (all hex is lower case, no prefix):
- valid_packets.json: [{"name", "fields": {"sender_id", "seq", "flags", "pose": {"x_cm",
  "y_cm", "heading"}, "records": [{"tile_id", "version", "fine", "quadrant", "refined",
  "mask", "cells"}], "digest": [[level, index, hash], ...]}, "hex"}]; `mask` is the 64-bit
  integer as 16 hex digits, most significant first (bit i = cell i); `cells` is the carried
  cell bytes in index order; `digest` is the digest section's entries (empty: no section).
- invalid_packets.json: [{"name", "hex", "error", "code"}]; `error` is the `[errors]` reason.
- crc.json: [{"name", "hex", "crc"}] with `crc` as an int.
- merge_cases.json: [{"kind", "name", "a", "b", "join"}]; kind "block" is two 64-cell blocks
  and their cell-wise join (nibble-wise max). Other kinds may be added by the lattice code.
- auth/auth_packets.json (docs/auth.md): [{"name", "hex", "key", "roster", "replay", "error",
  "code", "plain", "counter"}]; `key` is the swarm key in hex (the documented test key
  00..0f), `roster` the allowed sender ids, `replay` [[sender, last accepted counter], ...]
  the receiver's state before the frame; `error` is null for a valid frame, whose `plain` is
  the equivalent plain frame and `counter` its counter.
"""

from __future__ import annotations

import argparse
import json
import struct
from pathlib import Path
from typing import Any

from netsim_protocol._generated import (
    DIGEST_FLAG,
    DIGEST_MAX_ENTRIES,
    ERROR_CODES,
    LIMITS_MAX_FRAME_BYTES,
    PACKET_OVERHEAD_BYTES,
    PROTOCOL_VERSION,
    SENDER_ID_MAX,
    VERSION_MAX_VALUE,
)
from netsim_protocol.codec import encode_packet
from netsim_protocol.crc import crc16
from netsim_protocol.records import (
    FULL_MASK,
    DigestEntry,
    Packet,
    Pose,
    TileRecord,
    cells_rank,
)

# Header byte 0 of a plain v2 frame with no flags, and with DIGEST.
_V = PROTOCOL_VERSION << 4
_VD = _V | DIGEST_FLAG

HERE = Path(__file__).resolve().parent
# auth/ is a subdirectory so that the firmware's vectors_to_c.py (which converts *.json here)
# does not meet it; tests/firmware/test_auth_differential.py replays it through the C code.
FILES = ("valid_packets.json", "invalid_packets.json", "crc.json", "merge_cases.json",
         "auth/auth_packets.json")


class _Lcg:
    """A fixed 32-bit linear congruential sequence (Numerical Recipes constants).

    The vectors must be identical on every machine and Python version, and protocol/ owns no
    random source, so the few "arbitrary" cell patterns come from this.
    """

    def __init__(self, seed: int) -> None:
        self.state = seed & 0xFFFFFFFF

    def byte(self) -> int:
        self.state = (1664525 * self.state + 1013904223) & 0xFFFFFFFF
        return self.state >> 24

    def block(self, alphabet: bytes | None = None) -> bytes:
        if alphabet is None:
            return bytes(self.byte() for _ in range(64))
        return bytes(alphabet[self.byte() % len(alphabet)] for _ in range(64))


def _record(tile_id: int, cells: bytes, mask: int = FULL_MASK, *, fine: bool = False,
            quadrant: int = 0, refined: bool = False, version: int | None = None) -> TileRecord:
    if version is None:
        version = cells_rank(cells) + (1 if refined else 0)
    return TileRecord(tile_id, version, fine, quadrant, refined, mask, cells)


def _mask_of(indices: list[int]) -> int:
    mask = 0
    for i in indices:
        mask |= 1 << i
    return mask


def _fields(p: Packet) -> dict[str, Any]:
    return {
        "sender_id": p.sender_id,
        "seq": p.seq,
        "flags": p.flags,
        "pose": {"x_cm": p.pose.x_cm, "y_cm": p.pose.y_cm, "heading": p.pose.heading},
        "records": [
            {"tile_id": r.tile_id, "version": r.version, "fine": r.fine,
             "quadrant": r.quadrant, "refined": r.refined, "mask": f"{r.mask:016x}",
             "cells": r.cells.hex()}
            for r in p.records
        ],
        "digest": [[e.level, e.index, e.hash] for e in p.digest],
    }


def valid_packets() -> list[dict[str, Any]]:
    """Return the valid cases, each encoded with the Python encoder."""
    lcg = _Lcg(0x5EED)
    home = Pose(120, -45, 64)
    eight_values = bytes(v for v in (0x00, 0x01, 0x10, 0x11, 0x20, 0x02, 0x31, 0x13)
                         for _ in range(8))
    nine_of_one = bytes([0x07] * 9) + bytes(range(0x10, 0x10 + 55))  # FULL/MAJ tie -> FULL
    ten_of_one = bytes([0x07] * 10) + bytes(range(0x10, 0x10 + 54))  # MAJ is one byte smaller
    half_half = bytes([0x31] * 32 + [0x13] * 32)  # majority tie -> smaller value 0x13
    mostly_bottom = bytearray(64)
    for i, v in ((3, 0x20), (17, 0x01), (40, 0x41), (63, 0x0F)):
        mostly_bottom[i] = v
    every_other = _mask_of(list(range(0, 64, 2)))
    cases: list[tuple[str, Packet]] = [
        ("empty_beacon", Packet(0, 0, Pose(0, 0, 0), ())),
        ("empty_edge_pose_min", Packet(SENDER_ID_MAX, 65535, Pose(-32768, -32768, 0), ())),
        ("sender_id_two_bytes", Packet(0x1234, 9, Pose(0, 0, 0), ())),
        ("empty_edge_pose_max", Packet(1, 32768, Pose(32767, 32767, 255), ())),
        ("full_eight_values", Packet(3, 1, home, (_record(0, eight_values),))),
        ("full_all_distinct", Packet(3, 2, home, (_record(1, bytes(range(0x40, 0x80))),))),
        ("full_majority_9_ties_maj_so_full", Packet(3, 3, home, (_record(2, nine_of_one),))),
        ("full_lcg_cells", Packet(3, 4, home, (_record(3, lcg.block()),))),
        ("maj_uniform_bottom_version_0", Packet(4, 5, home, (_record(4, bytes(64)),))),
        ("maj_uniform_saturated", Packet(4, 6, home, (_record(5, bytes([0xFF] * 64)),))),
        ("maj_majority_10", Packet(4, 7, home, (_record(6, ten_of_one),))),
        ("maj_tie_takes_smallest", Packet(4, 8, home, (_record(7, half_half),))),
        ("maj_three_way_tie_takes_smallest", Packet(4, 24, home, (
            _record(24, bytes([0x20] * 21 + [0x10] * 21 + [0x01] * 21 + [0x30])),))),
        ("maj_mostly_bottom", Packet(4, 9, home, (_record(8, bytes(mostly_bottom)),))),
        ("maj_lcg_small_alphabet", Packet(4, 10, home, (
            _record(9, lcg.block(bytes([0x00] * 6 + [0x01, 0x10, 0x21]))),))),
        ("rle_cell_0_first_skip_0", Packet(5, 11, home, (_record(10, b"\x21", 1),))),
        ("rle_cell_63", Packet(5, 12, home, (_record(11, b"\x03", 1 << 63),))),
        ("rle_three_runs", Packet(5, 13, home, (
            _record(12, bytes([0x10, 0x11, 0x12, 0x20, 0x01, 0x02]),
                    _mask_of([1, 2, 3, 20, 62, 63])),))),
        ("rle_all_but_one", Packet(5, 14, home, (
            _record(13, bytes([0x01] * 63), FULL_MASK ^ (1 << 31)),))),
        ("rle_32_pairs", Packet(5, 15, home, (
            _record(14, bytes(range(32)), every_other),))),
        ("fine_quadrants_0_to_3", Packet(6, 16, home, tuple(
            _record(15, bytes([0x10 + q] * 3), _mask_of([q, 8 + q, 9 + q]), fine=True,
                    quadrant=q, refined=True) for q in range(4)))),
        ("fine_full_quadrant", Packet(6, 17, home, (
            _record(16, bytes(range(0x80, 0xC0)), fine=True, quadrant=3, refined=True),))),
        ("refined_coarse_record", Packet(6, 18, home, (
            _record(17, bytes([0x11] * 64), refined=True, version=4 * 128 + 1),))),
        ("version_max", Packet(7, 19, home, (
            _record(18, bytes([0xFF]), 1, fine=True, quadrant=1, refined=True,
                    version=VERSION_MAX_VALUE),))),
        ("version_equals_cell_rank", Packet(7, 20, home, (
            _record(19, bytes([0xF0, 0x0F, 0x77]), 0b111, version=15 + 15 + 14),))),
        ("tile_id_0_and_65535", Packet(7, 21, home, (
            _record(0, b"\x01", 1), _record(65535, b"\x10", 2)))),
        ("mixed_four_records", Packet(8, 22, Pose(-250, 1800, 200), (
            _record(123, bytes(range(0x20, 0x60))),
            _record(120, bytes(mostly_bottom)),
            _record(121, bytes([0x20, 0x21, 0x30, 0x02, 0x01]), _mask_of([9, 10, 11, 40, 41])),
            _record(122, bytes([0x30, 0x12]), _mask_of([0, 7]), version=300),
        ))),
    ]
    # The frame taken apart byte by byte in docs/protocol.md ("Worked example").
    example_maj = bytearray(64)
    example_maj[3], example_maj[17] = 0x20, 0x01
    cases.append(("docs_worked_example", Packet(3, 513, home, (
        TileRecord(12, 9, False, 0, False, _mask_of([1, 2, 3, 20]),
                   bytes([0x10, 0x11, 0x02, 0x21])),
        TileRecord(40, 3, False, 0, False, FULL_MASK, bytes(example_maj))))))
    # Digest sections (decision 0810): after the records, strictly increasing (level, index).
    cases.append(("digest_one_entry", Packet(10, 25, home, (),
                                             digest=(DigestEntry(1, 0, 0xDEADBEEF),))))
    cases.append(("digest_several_after_records", Packet(10, 26, home, (
        _record(3, b"\x21", 1),), digest=(
        DigestEntry(0, 3, 0x00000001), DigestEntry(0, 17, 0xFFFFFFFF),
        DigestEntry(1, 0, 0), DigestEntry(1, 1, 0x12345678), DigestEntry(2, 0, 0x80000000)))))
    cases.append(("digest_max_level_root", Packet(10, 27, home, (),
                                                  digest=(DigestEntry(4, 0, 0x0BADF00D),))))
    cases.append(("digest_index_65535_level_0", Packet(10, 28, home, (),
                                                       digest=(DigestEntry(0, 65535, 7),))))
    # The most entries a frame can carry: 208 (7 bytes each) fill max_frame_bytes, so
    # digest.max_entries (255, the u8 count) can never be reached either.
    most_entries = min(DIGEST_MAX_ENTRIES,
                       (LIMITS_MAX_FRAME_BYTES - PACKET_OVERHEAD_BYTES - 1) // 7)
    cases.append(("digest_most_entries_fill_max_frame", Packet(10, 29, home, (), digest=tuple(
        DigestEntry(0, i, i * 0x01010101) for i in range(most_entries)))))
    # The most records a frame can carry: 161 one-cell RLE records (9 bytes each) fill
    # max_frame_bytes; limits.max_records (255) can never be reached.
    most = (LIMITS_MAX_FRAME_BYTES - PACKET_OVERHEAD_BYTES) // 9
    cases.append(("max_records_fill_max_frame", Packet(9, 23, home, tuple(
        _record(i, bytes([i & 0xFF]), 1 << (i % 64)) for i in range(most)))))
    out = []
    for name, packet in cases:
        frame = encode_packet(packet)
        out.append({"name": name, "fields": _fields(packet), "hex": frame.hex()})
    return out


def _with_crc(body: bytes) -> bytes:
    return body + crc16(body).to_bytes(2, "little")


def _header(count: int, *, control: int = _V, sender: int = 1, seq: int = 7,
            x_cm: int = 0, y_cm: int = 0, heading: int = 0) -> bytes:
    return struct.pack("<BHHhhBB", control, sender, seq, x_cm, y_cm, heading, count)


def _entry(level: int, index: int, hash_: int) -> bytes:
    return struct.pack("<BHI", level, index, hash_)


def _digest(*entries: bytes) -> bytes:
    return bytes((len(entries),)) + b"".join(entries)


def _rec(tile_id: int, version: int, meta: int) -> bytes:
    return struct.pack("<HHB", tile_id, version, meta)


def invalid_packets() -> list[dict[str, Any]]:
    """Return the invalid cases: hand-built frames, each with one fault and its reason."""
    one_cell = b"\x01\x00\x01" + b"\x11"          # RLE: 1 pair (skip 0, take 1), cell 0x11
    ok_rle = _rec(5, 2, 0x01) + one_cell
    distinct = bytes(range(0x40, 0x80))             # 64 distinct values: FULL is canonical
    distinct_rank = cells_rank(distinct)
    ten_sevens = bytes([0x07] * 10) + bytes(range(0x10, 0x10 + 54))
    # A canonical MAJ body: majority 0x00, exceptions at cells 1 and 2.
    maj_ok = b"\x00" + (0b110).to_bytes(8, "little") + b"\x10\x01"
    cases: list[tuple[str, bytes, str]] = [
        ("oversize_1471_bytes", _with_crc(_header(0) + bytes(1471 - PACKET_OVERHEAD_BYTES)),
         "oversize"),
        ("short_empty_frame", b"", "short"),
        ("short_12_bytes", bytes.fromhex("200100070000000000000000"), "short"),
        ("short_record_header_missing", _with_crc(_header(1)), "short"),
        ("short_record_header_cut", _with_crc(_header(1) + _rec(5, 2, 0x01)[:4]), "short"),
        ("short_second_record_missing", _with_crc(_header(2) + ok_rle), "short"),
        ("short_full_body_cut", _with_crc(_header(1) + _rec(5, distinct_rank, 0x00)
                                          + distinct[:63]), "short"),
        ("short_rle_pair_count_missing", _with_crc(_header(1) + _rec(5, 2, 0x01)), "short"),
        ("short_rle_pairs_cut", _with_crc(_header(1) + _rec(5, 2, 0x01) + b"\x02\x00\x01\x05"),
         "short"),
        ("short_rle_cells_cut", _with_crc(_header(1) + _rec(5, 2, 0x01) + b"\x01\x00\x02\x11"),
         "short"),
        ("short_maj_prefix_cut", _with_crc(_header(1) + _rec(5, 2, 0x02) + maj_ok[:8]),
         "short"),
        ("short_maj_exceptions_cut", _with_crc(_header(1) + _rec(5, 2, 0x02) + maj_ok[:10]),
         "short"),
        ("crc_trailer_flipped", (lambda f: f[:-1] + bytes([f[-1] ^ 0x01]))(
            _with_crc(_header(1) + ok_rle)), "crc"),
        ("crc_body_bit_flipped", (lambda f: f[:3] + bytes([f[3] ^ 0x80]) + f[4:])(
            _with_crc(_header(1) + ok_rle)), "crc"),
        ("crc_trailer_big_endian", (lambda b: b + crc16(b).to_bytes(2, "big"))(
            _header(0, seq=0x1234)), "crc"),
        ("bad_version_0", _with_crc(_header(0, control=0x00)), "bad_version"),
        # A well-formed v1 frame (one-byte sender) with one record: refused as bad_version.
        ("bad_version_1_v1_frame", _with_crc(struct.pack("<BBHhhBB", 0x10, 1, 7, 0, 0, 0, 1)
                                             + ok_rle), "bad_version"),
        ("bad_version_15", _with_crc(_header(0, control=0xF0)), "bad_version"),
        ("bad_flags_auth_bit", _with_crc(_header(0, control=_V | 0x1)), "bad_flags"),
        ("bad_flags_bit_2", _with_crc(_header(0, control=_V | 0x4)), "bad_flags"),
        ("bad_flags_bit_3", _with_crc(_header(0, control=_V | 0x8)), "bad_flags"),
        ("bad_flags_digest_and_bit_2", _with_crc(_header(0, control=_VD | 0x4)
                                                 + _digest(_entry(1, 0, 5))), "bad_flags"),
        ("range_sender_65535", _with_crc(_header(0, sender=0xFFFF)), "range"),
        ("range_sender_65535_with_digest", _with_crc(
            _header(0, control=_VD, sender=0xFFFF) + _digest(_entry(1, 0, 5))), "range"),
        ("range_enc_3", _with_crc(_header(1) + _rec(5, 2, 0x03) + one_cell), "range"),
        ("range_reserved_bit_6", _with_crc(_header(1) + _rec(5, 2, 0x41) + one_cell), "range"),
        ("range_reserved_bit_7", _with_crc(_header(1) + _rec(5, 2, 0x81) + one_cell), "range"),
        ("range_fine_without_refined", _with_crc(_header(1) + _rec(5, 2, 0x05) + one_cell),
         "range"),
        ("range_quadrant_without_fine", _with_crc(_header(1) + _rec(5, 2, 0x29) + one_cell),
         "range"),
        ("range_quadrant_without_fine_or_refined",
         _with_crc(_header(1) + _rec(5, 2, 0x19) + one_cell), "range"),
        ("range_version_over_max", _with_crc(_header(1) + _rec(5, VERSION_MAX_VALUE + 1, 0x01)
                                             + one_cell), "range"),
        ("range_version_65535", _with_crc(_header(1) + _rec(5, 0xFFFF, 0x01) + one_cell),
         "range"),
        ("range_version_below_cell_rank", _with_crc(_header(1) + _rec(5, 1, 0x01) + one_cell),
         "range"),
        ("range_version_below_full_rank", _with_crc(
            _header(1) + _rec(5, distinct_rank - 1, 0x00) + distinct), "range"),
        ("non_canonical_rle_zero_pairs", _with_crc(_header(1) + _rec(5, 2, 0x01) + b"\x00"),
         "non_canonical"),
        ("non_canonical_rle_take_0", _with_crc(_header(1) + _rec(5, 2, 0x01)
                                               + b"\x02\x00\x01\x03\x00\x11"), "non_canonical"),
        ("non_canonical_rle_skip_0_later_pair", _with_crc(
            _header(1) + _rec(5, 4, 0x01) + b"\x02\x00\x01\x00\x01\x11\x11"), "non_canonical"),
        ("non_canonical_rle_past_cell_63", _with_crc(
            _header(1) + _rec(5, 4, 0x01) + b"\x01\x3F\x02\x11\x11"), "non_canonical"),
        ("non_canonical_rle_covers_all_64", _with_crc(
            _header(1) + _rec(5, distinct_rank, 0x01) + b"\x01\x00\x40" + distinct),
         "non_canonical"),
        # 10 cells of 0x00 (claimed majority) against 11 exceptions of 0x01.
        ("non_canonical_maj_not_majority", _with_crc(
            _header(1) + _rec(5, 7000, 0x02) + b"\x00"
            + (FULL_MASK >> 10 << 10).to_bytes(8, "little")
            + bytes([0x01] * 11) + bytes(range(0x10, 0x10 + 43))), "non_canonical"),
        ("non_canonical_maj_tie_not_smallest", _with_crc(
            _header(1) + _rec(5, 64, 0x02) + b"\x10"
            + _mask_of(list(range(32))).to_bytes(8, "little") + bytes([0x01] * 32)),
         "non_canonical"),
        # A three-way tie at 21 cells: 0x01 and 0x20 tie with the claimed 0x10; 0x01 wins.
        ("non_canonical_maj_three_way_tie_middle", _with_crc(
            _header(1) + _rec(5, 400, 0x02) + b"\x10"
            + (FULL_MASK >> 21 << 21).to_bytes(8, "little")
            + bytes([0x01] * 21 + [0x20] * 21 + [0x30])), "non_canonical"),
        ("non_canonical_maj_exception_equals_majority", _with_crc(
            _header(1) + _rec(5, 2, 0x02) + b"\x00" + (0b110).to_bytes(8, "little")
            + b"\x10\x00"), "non_canonical"),
        ("non_canonical_maj_55_exceptions_full_ties", _with_crc(
            _header(1) + _rec(5, 2000, 0x02) + b"\x07"
            + (FULL_MASK >> 9 << 9).to_bytes(8, "little") + bytes(range(0x10, 0x10 + 55))),
         "non_canonical"),
        ("non_canonical_full_that_maj_beats", _with_crc(
            _header(1) + _rec(5, cells_rank(ten_sevens), 0x00) + ten_sevens), "non_canonical"),
        ("trailing_one_byte", _with_crc(_header(0) + b"\x00"), "trailing"),
        ("trailing_after_record", _with_crc(_header(1) + ok_rle + b"\xAA\xBB"), "trailing"),
        # The digest section (decision 0810).
        ("non_canonical_digest_flag_0_entries", _with_crc(_header(0, control=_VD) + b"\x00"),
         "non_canonical"),
        ("non_canonical_digest_unsorted", _with_crc(_header(0, control=_VD) + _digest(
            _entry(1, 0, 5), _entry(0, 3, 5))), "non_canonical"),
        ("non_canonical_digest_unsorted_index", _with_crc(_header(0, control=_VD) + _digest(
            _entry(0, 4, 5), _entry(0, 3, 5))), "non_canonical"),
        ("non_canonical_digest_duplicate", _with_crc(_header(0, control=_VD) + _digest(
            _entry(0, 3, 5), _entry(0, 3, 6))), "non_canonical"),
        ("range_digest_level_5", _with_crc(_header(0, control=_VD) + _digest(
            _entry(5, 0, 5))), "range"),
        ("range_digest_level_255", _with_crc(_header(0, control=_VD) + _digest(
            _entry(0, 0, 5), _entry(255, 0, 5))), "range"),
        ("range_digest_index_1_at_level_4", _with_crc(_header(0, control=_VD) + _digest(
            _entry(4, 1, 5))), "range"),
        # Range is checked per entry before order: entry 1 is both out of order and level 5.
        ("range_digest_level_5_before_order", _with_crc(_header(0, control=_VD) + _digest(
            _entry(1, 0, 5), _entry(5, 0, 5))), "range"),
        ("short_digest_count_missing", _with_crc(_header(1, control=_VD) + ok_rle), "short"),
        ("short_digest_entry_cut", _with_crc(_header(0, control=_VD) + _digest(
            _entry(0, 1, 5), _entry(0, 2, 5))[:-1]), "short"),
        ("short_digest_count_too_big", _with_crc(_header(0, control=_VD) + b"\x03"
                                                 + _entry(0, 1, 5) + _entry(0, 2, 5)), "short"),
        ("trailing_after_digest", _with_crc(_header(0, control=_VD) + _digest(
            _entry(0, 1, 5)) + b"\x00"), "trailing"),
        ("trailing_digest_without_flag", _with_crc(_header(0) + _digest(_entry(0, 1, 5))),
         "trailing"),
    ]
    return [{"name": n, "hex": f.hex(), "error": e, "code": ERROR_CODES[e]} for n, f, e in cases]


def crc_cases() -> list[dict[str, Any]]:
    """Return CRC cases: the catalogue check value and a few frames' bodies."""
    datas = [
        ("check_123456789", b"123456789"),
        ("empty", b""),
        ("single_zero", b"\x00"),
        ("single_ff", b"\xFF"),
        ("ascii_A", b"A"),
        ("256_ascending", bytes(range(256))),
        ("beacon_header", _header(0, sender=3, seq=513, x_cm=-1, y_cm=2, heading=9)),
    ]
    return [{"name": n, "hex": d.hex(), "crc": crc16(d)} for n, d in datas]


def _join(a: bytes, b: bytes) -> bytes:
    return bytes((max(x >> 4, y >> 4) << 4) | max(x & 15, y & 15)
                 for x, y in zip(a, b, strict=True))


def merge_cases() -> list[dict[str, Any]]:
    """Return plain coarse block joins (the nibble-wise max), hard cases first."""
    lcg = _Lcg(0xB10C)
    blocks: list[tuple[str, bytes, bytes]] = [
        ("bottom_is_identity", bytes(64), lcg.block()),
        ("idempotent", bytes(range(64)), bytes(range(64))),
        ("equal_rank_occ_vs_free", bytes([0x10] * 64), bytes([0x01] * 64)),
        ("equal_rank_different_cells", bytes([0x20] * 32 + [0x00] * 32),
         bytes([0x00] * 32 + [0x20] * 32)),
        ("equal_rank_swapped_nibbles", bytes([0x31] * 64), bytes([0x13] * 64)),
        ("nibble_max_is_not_byte_max", bytes([0x1F] * 64), bytes([0x20] * 64)),
        ("saturated_absorbs", bytes([0xFF] * 64), lcg.block()),
        ("lcg_a_vs_lcg_b", lcg.block(), lcg.block()),
        ("lcg_small_alphabet", lcg.block(bytes([0x00, 0x01, 0x10, 0x21])),
         lcg.block(bytes([0x00, 0x02, 0x20, 0x12]))),
    ]
    return [{"kind": "block", "name": n, "a": a.hex(), "b": b.hex(), "join": _join(a, b).hex()}
            for n, a, b in blocks]


def auth_packets() -> list[dict[str, Any]]:
    """Return the authenticated cases: valid sealed frames and one fault each (docs/auth.md)."""
    from netsim_protocol.auth import TEST_KEY, compute_tag, make_counter, seal_frame

    roster = [1, 2, 3, 7, 1000]
    one = _record(5, bytes([0x11]), 1)
    plain_beacon = encode_packet(Packet(1, 0, Pose(0, 0, 0), ()))
    plain_map = encode_packet(Packet(2, 300, Pose(-120, 45, 200), (one,)))
    c0 = make_counter(1, 0)
    c1 = make_counter(3, 77)
    beacon = seal_frame(plain_beacon, TEST_KEY, c0)
    mapped = seal_frame(plain_map, TEST_KEY, c1)
    rows: list[dict[str, Any]] = []

    def add(name: str, frame: bytes, error: str | None, replay: list[list[int]] | None = None,
            plain: bytes = b"", counter: int | None = None) -> None:
        rows.append({"name": name, "hex": frame.hex(), "key": TEST_KEY.hex(), "roster": roster,
                     "replay": replay or [], "error": error,
                     "code": ERROR_CODES[error] if error else 0, "plain": plain.hex(),
                     "counter": counter})

    add("valid_auth_beacon", beacon, None, plain=plain_beacon, counter=c0)
    add("valid_auth_one_record", mapped, None, [[2, c1 - 1]], plain_map, c1)
    plain_digest = encode_packet(Packet(1000, 5, Pose(3, 4, 5), (one,), digest=(
        DigestEntry(0, 5, 0x11223344), DigestEntry(2, 0, 9))))
    c2 = make_counter(2, 1)
    add("valid_auth_digest_sender_1000", seal_frame(plain_digest, TEST_KEY, c2), None,
        [[1000, c2 - 5]], plain_digest, c2)
    max_plain = encode_packet(Packet(7, 65535, Pose(0, 0, 0), ()))
    add("valid_auth_counter_max", seal_frame(max_plain, TEST_KEY, (1 << 48) - 1), None,
        [[7, (1 << 48) - 2]], max_plain, (1 << 48) - 1)

    def recrc(body: bytes) -> bytes:
        return _with_crc(body[:-2])

    def resign(body: bytes) -> bytes:
        # body: header..counter (no tag, no CRC): add a correct tag and CRC.
        return _with_crc(body + compute_tag(TEST_KEY, body))

    flipped_tag = bytearray(mapped)
    flipped_tag[-3] ^= 0x01
    add("bad_tag_last_tag_bit", recrc(bytes(flipped_tag)), "bad_tag")
    wrong_key = seal_frame(plain_map, bytes(16), c1)
    add("bad_tag_wrong_key", wrong_key, "bad_tag")
    edited = bytearray(mapped)
    edited[4] ^= 0x01  # pose changed after sealing, CRC fixed up: only the tag can tell
    add("bad_tag_header_edited", recrc(bytes(edited)), "bad_tag")
    add("replay_same_counter", mapped, "replay", [[2, c1]])
    add("replay_older_epoch", mapped, "replay", [[2, make_counter(4, 0)]])
    add("unknown_sender_not_in_roster", seal_frame(
        encode_packet(Packet(9, 0, Pose(0, 0, 0), ())), TEST_KEY, c0), "unknown_sender")
    add("unknown_sender_high_byte", seal_frame(
        encode_packet(Packet(0x0107, 0, Pose(0, 0, 0), ())), TEST_KEY, c0), "unknown_sender")
    add("unauthenticated_plain_frame", plain_map, "unauthenticated")
    add("short_trailer_truncated", _with_crc(beacon[:-3]), "short")
    # Past 27 bytes a cut trailer is indistinguishable from a wrong tag: bad_tag.
    add("bad_tag_trailer_truncated", _with_crc(mapped[:-3]), "bad_tag")
    add("short_trailer_only_counter", _with_crc(beacon[:16]), "short")
    add("bad_flags_auth_and_bit_2", recrc(bytes([beacon[0] | 0x04]) + beacon[1:]), "bad_flags")
    add("range_auth_sender_65535", resign(bytes([beacon[0], 0xFF, 0xFF]) + beacon[3:-10]),
        "range")
    # AUTH with DIGEST: a correct tag over a bad digest section names the section's fault.
    bad_digest = (_header(0, control=_V | 0x3, sender=3)
                  + _digest(_entry(1, 0, 5), _entry(0, 0, 5)))
    add("non_canonical_auth_digest_unsorted",
        resign(bad_digest + c0.to_bytes(6, "little")), "non_canonical")
    # A correct tag over a bad record: the tag passes, the record check names the fault.
    bad_rec = _header(1, control=_V | 0x1, sender=3) + _rec(5, 1, 0x01) + b"\x01\x00\x01\x11"
    add("range_auth_record_version_below_rank",
        resign(bad_rec + c0.to_bytes(6, "little")), "range")
    add("crc_auth_frame", mapped[:-1] + bytes([mapped[-1] ^ 0xFF]), "crc")
    return rows


def render() -> dict[str, str]:
    """Return {file name: JSON text} for every vector file."""
    tables = {
        "valid_packets.json": valid_packets(),
        "invalid_packets.json": invalid_packets(),
        "crc.json": crc_cases(),
        "merge_cases.json": merge_cases(),
        "auth/auth_packets.json": auth_packets(),
    }
    return {name: json.dumps(rows, indent=1) + "\n" for name, rows in tables.items()}


def main(argv: list[str] | None = None) -> int:
    """Write (or with --check, verify) the vector files; return the exit code."""
    parser = argparse.ArgumentParser(prog="python -m netsim_protocol.vectors.make_vectors")
    parser.add_argument("--check", action="store_true",
                        help="write nothing; exit 1 if a vector file differs")
    args = parser.parse_args(argv)
    status = 0
    for name, text in render().items():
        path = HERE / name
        current = path.read_text(encoding="utf-8") if path.exists() else None
        if current == text:
            continue
        if args.check:
            print(f"protocol/vectors/{name} is out of date; run "
                  "`python -m netsim_protocol.vectors.make_vectors`")
            status = 1
        else:
            path.write_text(text, encoding="utf-8")
            print(f"wrote protocol/vectors/{name}")
    return status


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
