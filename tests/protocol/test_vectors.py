"""Replay the shared vector files (the C test runner replays the same files)."""

import json
from pathlib import Path

import pytest
from netsim_protocol._generated import ENC_FULL, ENC_MAJ, ENC_RLE, ERROR_CODES
from netsim_protocol.codec import decode_packet, encode_packet, record_encoding
from netsim_protocol.crc import crc16, crc16_table
from netsim_protocol.errors import RemoteProtocolError
from netsim_protocol.records import DigestEntry, Packet, Pose, TileRecord
from netsim_protocol.vectors import make_vectors

VECTORS = Path(__file__).resolve().parents[2] / "protocol" / "vectors"


def _load(name):
    return json.loads((VECTORS / name).read_text())


VALID = _load("valid_packets.json")
INVALID = _load("invalid_packets.json")
CRC = _load("crc.json")
MERGE = _load("merge_cases.json")


def _packet(fields):
    pose = Pose(**fields["pose"])
    records = tuple(
        TileRecord(r["tile_id"], r["version"], r["fine"], r["quadrant"], r["refined"],
                   int(r["mask"], 16), bytes.fromhex(r["cells"]))
        for r in fields["records"])
    digest = tuple(DigestEntry(*e) for e in fields["digest"])
    return Packet(fields["sender_id"], fields["seq"], pose, records, fields["flags"], digest)


def test_files_are_what_make_vectors_writes():
    # The files are data the C side trusts: they must not drift from the generator, but the
    # test never rewrites them (that would hide the drift).
    for name, text in make_vectors.render().items():
        assert (VECTORS / name).read_text() == text, f"{name}: run make_vectors"


@pytest.mark.parametrize("case", VALID, ids=[c["name"] for c in VALID])
def test_valid_encode_and_decode(case):
    packet = _packet(case["fields"])
    frame = bytes.fromhex(case["hex"])
    assert encode_packet(packet) == frame
    assert decode_packet(frame) == packet
    assert packet.wire_size == len(frame)


@pytest.mark.parametrize("case", VALID, ids=[c["name"] for c in VALID])
def test_valid_case_names_say_the_encoding(case):
    want = {"full": ENC_FULL, "maj": ENC_MAJ, "rle": ENC_RLE}.get(case["name"].split("_")[0])
    if want is not None:
        assert record_encoding(_packet(case["fields"]).records[0]) == want


def test_valid_vectors_cover_the_brief():
    names = {c["name"] for c in VALID}
    encodings = {record_encoding(r) for c in VALID for r in _packet(c["fields"]).records}
    assert encodings == {ENC_FULL, ENC_RLE, ENC_MAJ}
    assert any(r["fine"] for c in VALID for r in c["fields"]["records"])
    assert any(not c["fields"]["records"] for c in VALID)
    assert any(c["fields"]["seq"] == 65535 for c in VALID)
    assert any(c["fields"]["pose"]["x_cm"] < 0 for c in VALID)
    assert any(r["version"] == 7681 for c in VALID for r in c["fields"]["records"])
    assert max(len(c["hex"]) // 2 for c in VALID) == 1470
    assert "max_records_fill_max_frame" in names
    digests = [c["fields"]["digest"] for c in VALID if c["fields"]["digest"]]
    assert any(len(d) == 1 for d in digests) and any(len(d) > 2 for d in digests)
    assert any([4, 0] == e[:2] for d in digests for e in d)  # the largest tree's root
    assert any(c["fields"]["sender_id"] > 255 for c in VALID)
    assert any(c["fields"]["sender_id"] == 65534 for c in VALID)


@pytest.mark.parametrize("case", INVALID, ids=[c["name"] for c in INVALID])
def test_invalid_raises_the_named_reason(case):
    with pytest.raises(RemoteProtocolError) as info:
        decode_packet(bytes.fromhex(case["hex"]))
    assert info.value.reason == case["error"]
    assert info.value.code == case["code"] == ERROR_CODES[case["error"]]


# Reasons only an authenticated receiver names; auth_packets.json reaches them
# (tests/protocol/test_auth.py).
AUTH_ONLY = {"bad_tag", "replay", "unknown_sender", "unauthenticated"}


def test_invalid_vectors_reach_every_reason():
    assert {c["error"] for c in INVALID} == set(ERROR_CODES) - AUTH_ONLY
    counts = {r: sum(c["error"] == r for c in INVALID) for r in ERROR_CODES}
    assert counts["range"] >= 5 and counts["non_canonical"] >= 5 and counts["short"] >= 5
    digest_cases = [c["name"] for c in INVALID if "digest" in c["name"]]
    assert len(digest_cases) >= 10


@pytest.mark.parametrize("case", CRC, ids=[c["name"] for c in CRC])
def test_crc_vectors(case):
    data = bytes.fromhex(case["hex"])
    assert crc16(data) == crc16_table(data) == case["crc"]


def test_crc_vectors_hold_the_check_value():
    assert {"hex": b"123456789".hex(), "crc": 0x29B1} in [
        {"hex": c["hex"], "crc": c["crc"]} for c in CRC]


@pytest.mark.parametrize("case", [c for c in MERGE if c.get("kind", "block") == "block"],
                         ids=lambda c: c["name"])
def test_block_merge_cases_are_nibblewise_max(case):
    a, b, join = (bytes.fromhex(case[k]) for k in ("a", "b", "join"))
    assert len(a) == len(b) == len(join) == 64
    for x, y, j in zip(a, b, join, strict=True):
        assert j >> 4 == max(x >> 4, y >> 4) and j & 15 == max(x & 15, y & 15)


def test_merge_cases_include_equal_rank_different_content():
    rank = lambda blk: sum((v >> 4) + (v & 15) for v in blk)  # noqa: E731
    assert any(rank(bytes.fromhex(c["a"])) == rank(bytes.fromhex(c["b"]))
               and c["a"] != c["b"] for c in MERGE)


def test_the_worked_example_in_the_docs_is_a_vector():
    # The byte-by-byte breakdown in docs/protocol.md must stay true: its hex column, read
    # top to bottom, is the vector's frame.
    text = (VECTORS.parents[1] / "docs" / "protocol.md").read_text()
    block = text.split("### Worked example", 1)[1].split("```", 2)[1]
    digits = []
    for line in block.strip().splitlines():
        for token in line.split():
            if len(token) == 2 and all(ch in "0123456789abcdef" for ch in token):
                digits.append(token)
            else:
                break
    case = next(c for c in VALID if c["name"] == "docs_worked_example")
    assert "".join(digits) == case["hex"]
