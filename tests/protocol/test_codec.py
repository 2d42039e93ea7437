"""Codec laws: round trip, canonical bytes, totality on garbage, every reason reachable.

A second decoder written here from docs/protocol.md alone (slow, list-based, no shared
code) acts as an oracle: on every fuzzed frame both must accept the same packet or name
the same reason.
"""

import pytest
from hypothesis import given
from hypothesis import strategies as st
from netsim_protocol.codec import (
    ENCODINGS,
    decode_packet,
    decode_packet_cached,
    encode_packet,
    encode_record,
    packet_overhead_bytes,
    record_encoding,
    record_wire_size,
)
from netsim_protocol.crc import crc16
from netsim_protocol.errors import LocalProtocolError, RemoteProtocolError
from netsim_protocol.records import FULL_MASK, DigestEntry, Packet, Pose, TileRecord, cells_rank

REASONS = {"short", "crc", "bad_version", "bad_flags", "range", "non_canonical", "trailing",
           "oversize"}

# ---- strategies ------------------------------------------------------------------------

SMALL_ALPHABET = st.sampled_from([0x00, 0x00, 0x00, 0x01, 0x10, 0x21, 0xF0])


@st.composite
def masks(draw):
    kind = draw(st.sampled_from(["full", "full", "runs", "any", "one"]))
    if kind == "full":
        return FULL_MASK
    if kind == "one":
        return 1 << draw(st.integers(0, 63))
    if kind == "runs":
        mask = 0
        for _ in range(draw(st.integers(1, 5))):
            start = draw(st.integers(0, 63))
            length = draw(st.integers(1, 64 - start))
            mask |= ((1 << length) - 1) << start
        return mask
    return draw(st.integers(1, FULL_MASK))


@st.composite
def records(draw):
    mask = draw(masks())
    n = mask.bit_count()
    cell = draw(st.sampled_from([SMALL_ALPHABET, st.integers(0, 255)]))
    cells = bytes(draw(st.lists(cell, min_size=n, max_size=n)))
    fine = draw(st.booleans())
    refined = fine or draw(st.booleans())
    quadrant = draw(st.integers(0, 3)) if fine else 0
    rank = cells_rank(cells)
    version = draw(st.one_of(st.just(rank), st.integers(rank, 7681), st.just(7681)))
    return TileRecord(draw(st.integers(0, 65535)), version, fine, quadrant, refined, mask, cells)


@st.composite
def digests(draw, max_entries=20):
    """Digest sections: strictly increasing (level, index), hashes of any u32."""
    keys = draw(st.lists(st.one_of(
        st.tuples(st.integers(0, 3), st.one_of(st.integers(0, 40), st.integers(0, 65535))),
        st.just((4, 0))), max_size=max_entries, unique=True))
    return tuple(DigestEntry(lv, ix, draw(st.one_of(st.just(0), st.integers(0, 2**32 - 1))))
                 for lv, ix in sorted(keys))


@st.composite
def packets(draw, max_records=12):
    recs = []
    digest = draw(digests())
    size = packet_overhead_bytes() + (1 + 7 * len(digest) if digest else 0)
    for r in draw(st.lists(records(), max_size=max_records)):
        if size + record_wire_size(r) <= 1470:
            recs.append(r)
            size += record_wire_size(r)
    pose = Pose(draw(st.integers(-32768, 32767)), draw(st.integers(-32768, 32767)),
                draw(st.integers(0, 255)))
    sender = draw(st.one_of(st.integers(0, 300), st.integers(0, 65534)))
    return Packet(sender, draw(st.integers(0, 65535)), pose, tuple(recs), digest=digest)


def _with_crc(body: bytes) -> bytes:
    return body + crc16(body).to_bytes(2, "little")


# ---- the oracle ------------------------------------------------------------------------

class _Reject(Exception):
    def __init__(self, reason):
        self.reason = reason


def _reference_decode(frame: bytes):
    """Decode as docs/protocol.md describes; return a Packet or the reason string."""
    try:
        return _reference(frame)
    except _Reject as r:
        return r.reason


def _reference(frame):
    if len(frame) > 1470:
        raise _Reject("oversize")
    if len(frame) < 13:
        raise _Reject("short")
    data, end = list(frame), len(frame) - 2
    if crc16(bytes(data[:end])) != data[end] + 256 * data[end + 1]:
        raise _Reject("crc")
    if data[0] // 16 != 2:
        raise _Reject("bad_version")
    if data[0] % 16 not in (0, 2):
        raise _Reject("bad_flags")
    if data[1] + 256 * data[2] == 65535:
        raise _Reject("range")
    pos = [11]

    def take(k):
        if pos[0] + k > end:
            raise _Reject("short")
        out = data[pos[0]:pos[0] + k]
        pos[0] += k
        return out

    def u16(b):
        return b[0] + 256 * b[1]

    def s16(b):
        v = u16(b)
        return v - 65536 if v >= 32768 else v

    recs = []
    for _ in range(data[10]):
        h = take(5)
        tile, version, meta = u16(h[0:2]), u16(h[2:4]), h[4]
        enc, fine, quad, refined, reserved = (meta & 3, (meta >> 2) & 1, (meta >> 3) & 3,
                                              (meta >> 5) & 1, meta >> 6)
        if enc == 3 or reserved or (fine and not refined) or (quad and not fine):
            raise _Reject("range")
        if version > 7681:
            raise _Reject("range")
        if enc == 0:
            cells = take(64)
            covered = list(range(64))
            if max(cells.count(v) for v in cells) >= 10:
                raise _Reject("non_canonical")
        elif enc == 1:
            npairs = take(1)[0]
            if npairs == 0:
                raise _Reject("non_canonical")
            pairs = take(2 * npairs)
            covered, at = [], 0
            for i in range(npairs):
                skip, tk = pairs[2 * i], pairs[2 * i + 1]
                if tk == 0 or (skip == 0 and i > 0) or at + skip + tk > 64:
                    raise _Reject("non_canonical")
                covered += list(range(at + skip, at + skip + tk))
                at += skip + tk
            if len(covered) == 64:
                raise _Reject("non_canonical")
            cells = take(len(covered))
        else:
            m = take(1)[0]
            bits = take(8)
            exc_idx = [i for i in range(64) if bits[i // 8] >> (i % 8) & 1]
            if len(exc_idx) >= 55:
                raise _Reject("non_canonical")
            exc = take(len(exc_idx))
            if m in exc:
                raise _Reject("non_canonical")
            mc = 64 - len(exc)
            if any(exc.count(v) > mc or (exc.count(v) == mc and v < m) for v in exc):
                raise _Reject("non_canonical")
            cells = [m] * 64
            for i, v in zip(exc_idx, exc, strict=True):
                cells[i] = v
            covered = list(range(64))
        if version < sum(c // 16 + c % 16 for c in cells):
            raise _Reject("range")
        mask = sum(1 << i for i in covered)
        recs.append(TileRecord(tile, version, bool(fine), quad, bool(refined), mask,
                               bytes(cells)))
    digest = []
    if data[0] & 2:
        n = take(1)[0]
        if n == 0:
            raise _Reject("non_canonical")
        body = take(7 * n)
        for i in range(n):
            e = body[7 * i:7 * i + 7]
            level, index = e[0], u16(e[1:3])
            h = u16(e[3:5]) + 65536 * u16(e[5:7])
            if level > 4 or (level == 4 and index != 0):
                raise _Reject("range")
            if digest and (level, index) <= (digest[-1].level, digest[-1].index):
                raise _Reject("non_canonical")
            digest.append(DigestEntry(level, index, h))
    if pos[0] != end:
        raise _Reject("trailing")
    pose = Pose(s16(data[5:7]), s16(data[7:9]), data[9])
    return Packet(u16(data[1:3]), u16(data[3:5]), pose, tuple(recs), digest=tuple(digest))


def _decode_or_reason(frame):
    try:
        return decode_packet(frame)
    except RemoteProtocolError as e:
        assert e.reason in REASONS
        return e.reason


# ---- laws ------------------------------------------------------------------------------

@given(packets())
def test_round_trip(p):
    frame = encode_packet(p)
    assert len(frame) == p.wire_size
    q = decode_packet(frame)
    assert q == p
    assert encode_packet(q) == frame


@given(records())
def test_record_size_matches_encoding_and_choice_is_the_brief(r):
    body = encode_record(r)
    assert record_wire_size(r) == len(body)
    if r.covers_all:
        top = max(r.cells.count(v) for v in set(r.cells))
        maj = 5 + 9 + 64 - top
        assert len(body) == min(69, maj)
        assert record_encoding(r) == (2 if maj < 69 else 0)  # tie: FULL
    else:
        assert record_encoding(r) == 1


def test_full_maj_tie_goes_to_full():
    nine = bytes([7] * 9) + bytes(range(16, 16 + 55))
    ten = bytes([7] * 10) + bytes(range(16, 16 + 54))
    r9 = TileRecord(0, 2000, False, 0, False, FULL_MASK, nine)
    r10 = TileRecord(0, 2000, False, 0, False, FULL_MASK, ten)
    assert (record_encoding(r9), record_wire_size(r9)) == (0, 69)
    assert (record_encoding(r10), record_wire_size(r10)) == (2, 68)


def test_packet_overhead():
    assert packet_overhead_bytes() == 13
    assert len(encode_packet(Packet(1, 2, Pose(3, 4, 5), ()))) == 13


@given(packets(), st.data())
def test_mutated_frames_decode_totally_and_agree_with_the_oracle(p, data):
    frame = bytearray(encode_packet(p))
    op = data.draw(st.sampled_from(["flip", "truncate", "extend", "insert", "delete", "set"]))
    i = data.draw(st.integers(0, len(frame) - 1))
    if op == "flip":
        frame[i] ^= 1 << data.draw(st.integers(0, 7))
    elif op == "truncate":
        del frame[i:]
    elif op == "extend":
        frame += data.draw(st.binary(min_size=1, max_size=8))
    elif op == "insert":
        frame[i:i] = data.draw(st.binary(min_size=1, max_size=3))
    elif op == "delete":
        del frame[i]
    else:
        frame[i] = data.draw(st.integers(0, 255))
    if data.draw(st.booleans()) and len(frame) >= 2:
        frame = bytearray(_with_crc(bytes(frame[:-2])))  # reach past the CRC check
    frame = bytes(frame)
    got = _decode_or_reason(frame)
    assert got == _reference_decode(frame)
    if isinstance(got, Packet):
        assert encode_packet(got) == frame  # accepted bytes are canonical


@given(st.binary(max_size=200))
def test_arbitrary_bytes_give_a_packet_or_a_reason(raw):
    got = _decode_or_reason(raw)
    assert got == _reference_decode(raw)


@given(st.integers(0, 3), st.binary(max_size=160))
def test_arbitrary_bodies_with_a_good_crc(count, body):
    # Header valid, records arbitrary: the parser, not the CRC, must do the rejecting.
    frame = _with_crc(bytes([0x20, 3, 0, 0, 0, 0, 0, 0, 0, 0, count]) + body)
    got = _decode_or_reason(frame)
    assert got == _reference_decode(frame)
    if isinstance(got, Packet):
        assert encode_packet(got) == frame


@given(st.integers(1, 3), st.lists(st.tuples(st.integers(0, 3), st.integers(0, 3)),
                                   min_size=1, max_size=6),
       st.binary(max_size=64), st.integers(0, 0x3F))
def test_rle_bodies_with_a_good_crc(version_hi, pairs, cells, meta_bits):
    # Biased towards near-valid RLE bodies so the canonical rules are exercised.
    meta = 0x01 | (meta_bits & 0x3C)
    body = (bytes([1, 0]) + version_hi.to_bytes(2, "little") + bytes([meta, len(pairs)])
            + bytes(b for pair in pairs for b in pair) + cells)
    frame = _with_crc(bytes([0x20, 3, 0, 0, 0, 0, 0, 0, 0, 0, 1]) + body)
    assert _decode_or_reason(frame) == _reference_decode(frame)


EDGE_COUNTS = st.sampled_from([0, 1, 9, 10, 31, 32, 33, 53, 54, 55, 56, 63, 64])
VERSIONS = st.one_of(st.integers(0, 7681), st.sampled_from([7680, 7681, 7682, 65535]))


@st.composite
def maj_bodies(draw):
    """A MAJ body near the canonical edges: exception counts around 32 and 54/55."""
    k = draw(EDGE_COUNTS)
    where = draw(st.permutations(range(64)))[:k]
    bitmap = sum(1 << i for i in where)
    major = draw(SMALL_ALPHABET)
    if draw(st.booleans()):  # distinct values other than the majority: canonical iff k <= 54
        values = [v for v in draw(st.permutations(range(256))) if v != major][:k]
    else:
        values = draw(st.lists(st.one_of(SMALL_ALPHABET, st.integers(0, 255)), min_size=k,
                               max_size=k))
    extra = draw(st.sampled_from([b"", b"", b"\x00"]))
    return bytes([major]) + bitmap.to_bytes(8, "little") + bytes(values) + extra


@given(maj_bodies(), st.sampled_from([-1, 0, 0, 1, None]))
def test_maj_bodies_with_a_good_crc(body, slack):
    cells = bytearray([body[0]] * 64)
    bitmap, values = int.from_bytes(body[1:9], "little"), body[9:]
    for j, i in enumerate(i for i in range(64) if bitmap >> i & 1):
        if j < len(values):
            cells[i] = values[j]
    version = 7681 if slack is None else max(0, cells_rank(bytes(cells)) + slack)
    frame = _with_crc(bytes([0x20, 3, 0, 0, 0, 0, 0, 0, 0, 0, 1]) + bytes([9, 0])
                      + version.to_bytes(2, "little") + b"\x02" + body)
    got = _decode_or_reason(frame)
    assert got == _reference_decode(frame)
    if isinstance(got, Packet):
        assert encode_packet(got) == frame


@st.composite
def full_bodies(draw):
    """A FULL body whose most repeated value occurs about 9 or 10 times (the MAJ edge)."""
    repeat = draw(st.sampled_from([1, 8, 9, 10, 11, 40]))
    value = draw(st.integers(0, 255))
    others = [v for v in draw(st.permutations(range(256))) if v != value][:64 - repeat]
    if draw(st.booleans()):
        others = [draw(st.sampled_from(others[:8])) if i % 7 == 0 else v
                  for i, v in enumerate(others)]
    return bytes(draw(st.permutations([value] * repeat + others)))


@given(full_bodies(), st.sampled_from([-1, 0, 1, None]))
def test_full_bodies_with_a_good_crc(cells, slack):
    rank = cells_rank(cells)
    version = 7681 if slack is None else max(0, rank + slack)
    frame = _with_crc(bytes([0x20, 3, 0, 0, 0, 0, 0, 0, 0, 0, 1]) + bytes([9, 0])
                      + version.to_bytes(2, "little") + b"\x00" + cells)
    got = _decode_or_reason(frame)
    assert got == _reference_decode(frame)
    if isinstance(got, Packet):
        assert encode_packet(got) == frame


@given(VERSIONS, st.integers(0, 255), st.binary(min_size=1, max_size=3))
def test_record_header_fields_with_a_good_crc(version, meta, cells):
    body = bytes([9, 0]) + version.to_bytes(2, "little") + bytes([meta, 1, 0, len(cells)])
    frame = _with_crc(bytes([0x20, 3, 0, 0, 0, 0, 0, 0, 0, 0, 1]) + body + cells)
    got = _decode_or_reason(frame)
    assert got == _reference_decode(frame)


# ---- every reason is reachable ---------------------------------------------------------

def _good(records_bytes=b"", count=0, control=0x20, sender=1):
    return _with_crc(bytes([control, sender & 0xFF, sender >> 8, 0, 0, 0, 0, 0, 0, 0, count])
                     + records_bytes)


ONE_CELL = bytes([5, 0, 2, 0, 0x01, 1, 0, 1, 0x11])  # tile 5, version 2, RLE, cell 0 = 0x11


@pytest.mark.parametrize("frame,reason", [
    (bytes(1471), "oversize"),
    (b"\x20\x01", "short"),
    (_good(count=1), "short"),
    (_good()[:-1] + b"\x00", "crc"),
    (_good(control=0x10), "bad_version"),
    (_good(control=0x24), "bad_flags"),
    (_good(sender=65535), "range"),
    (_good(b"\x00", control=0x22), "non_canonical"),
    (_good(b"\x01" + bytes([5, 0, 0, 0, 0, 0, 0]), control=0x22), "range"),
    (_good(b"\x01" + bytes([0, 0, 0, 0, 0, 0]), control=0x22), "short"),
    (_good(ONE_CELL[:4] + b"\x03" + ONE_CELL[5:], 1), "range"),
    (_good(bytes([5, 0, 2, 0, 0x01, 0]), 1), "non_canonical"),
    (_good(ONE_CELL + b"\x00", 1), "trailing"),
], ids=lambda v: v if isinstance(v, str) else None)
def test_every_reason_is_reachable(frame, reason):
    with pytest.raises(RemoteProtocolError) as info:
        decode_packet(frame)
    assert info.value.reason == reason
    assert str(info.value).startswith(reason)


def test_good_frame_in_those_cases_is_accepted():
    p = decode_packet(_good(ONE_CELL, 1))
    assert p.records[0].cells == b"\x11" and p.records[0].mask == 1


def test_remote_error_refuses_an_unknown_reason():
    with pytest.raises(LocalProtocolError, match="reason"):
        RemoteProtocolError("bogus")


# ---- local errors name the field -------------------------------------------------------

GOOD_RECORD = dict(tile_id=1, version=2, fine=False, quadrant=0, refined=False, mask=1,
                   cells=b"\x11")


@pytest.mark.parametrize("field,value", [
    ("tile_id", -1), ("tile_id", 65536), ("tile_id", 1.0), ("tile_id", True),
    ("version", 7682), ("version", -1), ("version", 1),  # 1 is below the cells' rank 2
    ("fine", 1), ("refined", None), ("quadrant", 4), ("quadrant", 1),
    ("mask", 0), ("mask", 1 << 64), ("cells", "x"), ("cells", b""), ("cells", b"\x11\x11"),
])
def test_tile_record_rejects_naming_the_field(field, value):
    with pytest.raises(LocalProtocolError, match=rf"TileRecord\.{field}"):
        TileRecord(**{**GOOD_RECORD, field: value})


def test_fine_requires_refined():
    with pytest.raises(LocalProtocolError, match=r"TileRecord\.refined"):
        TileRecord(**{**GOOD_RECORD, "fine": True})


@pytest.mark.parametrize("field,value", [
    ("x_cm", 32768), ("y_cm", -32769), ("heading", 256), ("heading", -1), ("x_cm", 0.5)])
def test_pose_rejects_naming_the_field(field, value):
    with pytest.raises(LocalProtocolError, match=rf"Pose\.{field}"):
        Pose(**{**dict(x_cm=0, y_cm=0, heading=0), field: value})


ONE = TileRecord(**GOOD_RECORD)


@pytest.mark.parametrize("field,value", [
    ("sender_id", 65535), ("sender_id", -1), ("seq", 65536), ("flags", 1), ("flags", 2),
    ("pose", (0, 0, 0)), ("records", (ONE,) * 256), ("records", (ONE,) * 162),
    ("records", ("x",)), ("records", {ONE}),
    ("digest", (DigestEntry(0, 1, 0),) * 2), ("digest", (DigestEntry(1, 0, 0),
                                                         DigestEntry(0, 5, 0))),
    ("digest", ("x",)), ("digest", {DigestEntry(0, 1, 0)}),
    ("digest", tuple(DigestEntry(0, i, 0) for i in range(256))),
])
def test_packet_rejects_naming_the_field(field, value):
    args = dict(sender_id=1, seq=0, pose=Pose(0, 0, 0), records=(), flags=0)
    with pytest.raises(LocalProtocolError, match=rf"Packet\.{field}"):
        Packet(**{**args, field: value})


def test_lists_and_bytearrays_are_frozen_into_immutable_fields():
    r = TileRecord(**{**GOOD_RECORD, "cells": bytearray(b"\x11")})
    p = Packet(1, 0, Pose(0, 0, 0), [r])
    assert type(r.cells) is bytes and type(p.records) is tuple
    assert hash(p) == hash(decode_packet(encode_packet(p)))


def test_encode_refuses_what_is_not_a_packet():
    with pytest.raises(LocalProtocolError, match="packet"):
        encode_packet("frame")  # type: ignore[arg-type]
    with pytest.raises(LocalProtocolError, match="record"):
        encode_record(None)  # type: ignore[arg-type]
    with pytest.raises(LocalProtocolError, match="frame"):
        decode_packet("frame")  # type: ignore[arg-type]


@given(packets(), st.booleans())
def test_cached_decode_is_the_same_function(p, corrupt):
    frame = encode_packet(p)
    if corrupt:
        frame = frame[:-1] + bytes([frame[-1] ^ 0xFF])
    want = _decode_or_reason(frame)
    for _ in range(2):
        try:
            got = decode_packet_cached(frame)
        except RemoteProtocolError as e:
            got = e.reason
        assert got == want


def test_cached_decode_takes_bytearrays_too():
    frame = encode_packet(Packet(1, 2, Pose(3, 4, 5), ()))
    assert decode_packet_cached(bytearray(frame)) == decode_packet(frame)


def test_record_properties():
    r = TileRecord(**GOOD_RECORD)
    assert (r.wire_size, r.encoding, r.covers_all) == (9, 1, False)
    assert r.wire_size == record_wire_size(r) == len(encode_record(r))


@given(records())
def test_each_encoding_reads_back_what_it_writes(r):
    # The table is the codec: the record's own encoding's writer, read by that encoding's
    # reader, gives back the record's cells and mask and consumes exactly the body.
    body = ENCODINGS[r.encoding].write(r)
    frame = b"\xAA" + body + b"\xBB"  # a byte either side: the reader must keep to its body
    cells, mask, stop, _major = ENCODINGS[r.encoding].read(frame, 1, len(frame) - 1, 0)
    assert (cells, mask, stop) == (r.cells, r.mask, 1 + len(body))
    assert len(body) == r.wire_size - 5


# ---- the digest section (wire v2, decision 0810) ----------------------------------------

@given(st.integers(0, 2), st.binary(max_size=60), st.integers(0, 3))
def test_arbitrary_digest_sections_with_a_good_crc(count, section, records):
    # DIGEST set, header valid, records then an arbitrary section: the decoder and the
    # oracle agree on every input, and what is accepted re-encodes to the same bytes.
    body = ONE_CELL * records
    frame = _with_crc(bytes([0x22, 3, 1, 0, 0, 0, 0, 0, 0, 0, records]) + body
                      + bytes([count]) + section)
    got = _decode_or_reason(frame)
    assert got == _reference_decode(frame)
    if isinstance(got, Packet):
        assert encode_packet(got) == frame and len(got.digest) == count


@st.composite
def digest_sections(draw):
    """Digest sections near the edges: small levels and indices, sometimes out of order."""
    n = draw(st.integers(1, 6))
    entries = b"".join(
        bytes([draw(st.sampled_from([0, 1, 3, 4, 5, 255]))])
        + draw(st.sampled_from([0, 1, 2, 65535])).to_bytes(2, "little")
        + draw(st.sampled_from([0, 1, 2**32 - 1])).to_bytes(4, "little") for _ in range(n))
    return bytes([n]) + entries


@given(digest_sections())
def test_structured_digest_sections_agree_with_the_oracle(section):
    frame = _with_crc(bytes([0x22, 3, 1, 0, 0, 0, 0, 0, 0, 0, 0]) + section)
    assert _decode_or_reason(frame) == _reference_decode(frame)


def test_digest_flag_on_the_wire_iff_entries():
    plain = encode_packet(Packet(300, 1, Pose(0, 0, 0), ()))
    assert plain[0] == 0x20 and plain[1:3] == (300).to_bytes(2, "little")
    p = Packet(300, 1, Pose(0, 0, 0), (ONE,), digest=(DigestEntry(1, 0, 0xAABBCCDD),))
    frame = encode_packet(p)
    assert frame[0] == 0x22 and len(frame) == p.wire_size == 13 + ONE.wire_size + 1 + 7
    assert frame[-10:-2] == bytes([1, 1, 0, 0]) + (0xAABBCCDD).to_bytes(4, "little")
    assert decode_packet(frame) == p


@pytest.mark.parametrize("field,value", [
    ("level", 5), ("level", -1), ("level", 1.0), ("index", 65536), ("index", -1),
    ("hash", 2**32), ("hash", -1), ("hash", True),
])
def test_digest_entry_rejects_naming_the_field(field, value):
    with pytest.raises(LocalProtocolError, match=rf"DigestEntry\.{field}"):
        DigestEntry(**{**dict(level=0, index=0, hash=0), field: value})


def test_digest_entry_index_at_the_top_level_is_0():
    DigestEntry(4, 0, 1)
    DigestEntry(3, 65535, 1)
    with pytest.raises(LocalProtocolError, match=r"DigestEntry\.index"):
        DigestEntry(4, 1, 1)


def test_digest_frame_that_is_refused_changes_nothing_at_a_node():
    from netsim_protocol.node import Node, NodeConfig

    node = Node(NodeConfig(2, 4, 4))
    before = bytes(node.grid.coarse)
    # A record for tile 5 and an entry outside a 16-tile map's tree (level 2: R is 1).
    outside = encode_packet(Packet(1, 0, Pose(0, 0, 0), (ONE,), digest=(DigestEntry(2, 0, 1),)))
    node.on_packet(outside, 0)
    past = encode_packet(Packet(1, 0, Pose(0, 0, 0), (ONE,), digest=(DigestEntry(0, 16, 1),)))
    node.on_packet(past, 0)
    assert node.rejected["range"] == 2 and node.frames_applied == 0
    assert bytes(node.grid.coarse) == before and not any(node.grid.ranks)
    inside = encode_packet(Packet(1, 0, Pose(0, 0, 0), (ONE,),
                                  digest=(DigestEntry(0, 15, 1), DigestEntry(1, 0, 2))))
    node.on_packet(inside, 0)
    assert node.frames_applied == 1
