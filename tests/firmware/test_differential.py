"""Differential tests: the C firmware core against the Python reference stack.

The same inputs go into both: frames (valid, mutated and arbitrary), packets to encode, and
whole robots fed the same beams and the same received frames. The bytes sent, the merged
lattice states and the rejection reasons must be identical.
"""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from netsim_protocol.atop import Beam
from netsim_protocol.codec import decode_packet, encode_packet
from netsim_protocol.crc import crc16
from netsim_protocol.errors import RemoteProtocolError
from netsim_protocol.node import Node, NodeConfig
from netsim_protocol.records import DigestEntry, Packet, Pose, TileRecord

from netsim.cstack import node as fw

pytestmark = pytest.mark.skipif(
    not fw.available(),
    reason="firmware binding netsim._firmware not built (pip install -e . or "
    "python firmware/binding/build_ffi.py)")

FULL = (1 << 64) - 1


def outcome(decoder, frame: bytes):
    try:
        return ("ok", decoder(frame))
    except RemoteProtocolError as err:
        return ("reject", err.reason)


def with_crc(body: bytes) -> bytes:
    return body + crc16(body).to_bytes(2, "little")


# ---- strategies -----------------------------------------------------------------------------
# Cell values from a small alphabet make MAJ, ties and saturation common.
cell = st.sampled_from([0x00, 0x01, 0x10, 0x11, 0x20, 0x21, 0x2F, 0xF2, 0xFF, 0x43, 0x34])


@st.composite
def tile_records(draw):
    fine = draw(st.booleans())
    refined = fine or draw(st.booleans())
    quadrant = draw(st.integers(0, 3)) if fine else 0
    mask = draw(st.one_of(st.just(FULL), st.integers(1, FULL),
                          st.integers(0, 63).map(lambda i: 1 << i)))
    n = mask.bit_count()
    cells = bytes(draw(st.lists(cell, min_size=n, max_size=n)))
    rank = sum((c >> 4) + (c & 15) for c in cells)
    version = draw(st.integers(rank, max(rank, 7681)))
    tile_id = draw(st.integers(0, 40))
    return TileRecord(tile_id, version, fine, quadrant, refined, mask, cells)


@st.composite
def digests(draw):
    """Digest sections (wire v2): small indices so that entries fall both inside and outside
    the tree of the 42-tile test map (levels 0..2) and beyond it (levels 3, 4)."""
    keys = draw(st.lists(st.one_of(st.tuples(st.integers(0, 3), st.integers(0, 50)),
                                   st.just((4, 0))), unique=True, max_size=6))
    return tuple(DigestEntry(lv, ix, draw(st.one_of(st.just(0), st.integers(0, 2**32 - 1))))
                 for lv, ix in sorted(keys))


@st.composite
def packets(draw, max_records=6):
    recs = draw(st.lists(tile_records(), max_size=max_records))
    pose = Pose(draw(st.integers(-32768, 32767)), draw(st.integers(-32768, 32767)),
                draw(st.integers(0, 255)))
    digest = draw(st.one_of(st.just(()), digests()))
    return Packet(draw(st.one_of(st.integers(0, 300), st.integers(0, 65534))),
                  draw(st.integers(0, 65535)), pose, tuple(recs), digest=digest)


@st.composite
def mutated_frames(draw):
    """A valid frame with a few bytes changed, cut or appended, then the CRC made right, so
    the checks behind the CRC are what is exercised."""
    frame = bytearray(encode_packet(draw(packets())))
    body = frame[:-2]
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(["set", "cut", "add", "del"]))
        if op == "set" and body:
            body[draw(st.integers(0, len(body) - 1))] = draw(st.integers(0, 255))
        elif op == "cut" and body:
            del body[draw(st.integers(0, len(body) - 1)):]
        elif op == "add":
            body += bytes(draw(st.lists(st.integers(0, 255), max_size=8)))
        elif op == "del" and body:
            del body[draw(st.integers(0, len(body) - 1))]
    return with_crc(bytes(body))


# ---- codec ------------------------------------------------------------------------------------
@given(packets(max_records=12))
def test_encode_identical(packet):
    assert fw.encode_frame(packet) == encode_packet(packet)


@given(packets())
def test_decode_valid_identical(packet):
    frame = encode_packet(packet)
    assert fw.decode_frame(frame) == decode_packet(frame) == packet


@given(mutated_frames())
def test_decode_mutated_same_outcome(frame):
    assert outcome(fw.decode_frame, frame) == outcome(decode_packet, frame)


@given(st.binary(max_size=200))
def test_decode_arbitrary_bytes_same_outcome(data):
    assert outcome(fw.decode_frame, data) == outcome(decode_packet, data)
    framed = with_crc(data)  # the same bytes with a valid trailer get past the CRC check
    assert outcome(fw.decode_frame, framed) == outcome(decode_packet, framed)


@given(st.binary(max_size=300))
def test_crc_identical(data):
    assert fw.crc16(data) == crc16(data)


# ---- whole robots ------------------------------------------------------------------------------
@st.composite
def beam_ticks(draw, w_fine, h_fine, ticks):
    out = []
    for _ in range(ticks):
        beams = []
        for _ in range(draw(st.integers(0, 16))):
            x0 = draw(st.integers(-4, w_fine + 4))
            y0 = draw(st.integers(-4, h_fine + 4))
            beams.append(Beam(x0, y0, x0 + draw(st.integers(-40, 40)),
                              y0 + draw(st.integers(-40, 40)), draw(st.booleans())))
        out.append(beams)
    return out


def run_pair(config, ticks, feed=()):
    py, c = Node(config), fw.FirmwareNode(config)
    pose = Pose(1, -2, 3)
    for k, beams in enumerate(ticks):
        a = py.on_tick(k * 50, pose, beams)
        b = c.on_tick(k * 50, pose, beams)
        assert a == b, f"tick {k}: frames differ"
        for frame in feed[k] if k < len(feed) else ():
            py.on_packet(frame, k * 50 + 25)
            c.on_packet(frame, k * 50 + 25)
    assert c.grid == py.grid
    assert (c.classify() == py.classify()).all()
    assert c.rejected == py.rejected
    assert c.tick_index == py.tick_index
    assert c.frames_applied == py.frames_applied
    return py, c


@given(st.data(), st.sampled_from(["atop", "bresenham"]), st.integers(82, 300),
       st.integers(1, 5))
def test_robot_same_frames_and_state(data, mapper, budget, refresh):
    tx, ty = data.draw(st.integers(1, 6)), data.draw(st.integers(1, 5))
    config = NodeConfig(robot_id=7, tiles_x=tx, tiles_y=ty, budget_bytes=budget,
                        mapper=mapper, refresh_every_ticks=refresh)
    ticks = data.draw(beam_ticks(tx * 16, ty * 16, data.draw(st.integers(1, 25))))
    run_pair(config, ticks)


@settings(max_examples=80)  # each example runs 3 robots for 20 ticks
@given(st.data())
def test_robot_merges_peer_frames_identically(data):
    """A peer's real frames (with refinement and eviction) plus junk, fed to both stacks."""
    tx, ty = 5, 5
    peer = Node(NodeConfig(robot_id=1, tiles_x=tx, tiles_y=ty, budget_bytes=200))
    peer_ticks = data.draw(beam_ticks(tx * 16, ty * 16, 20))
    feed = []
    for k, beams in enumerate(peer_ticks):
        frames = peer.on_tick(k * 50, Pose(0, 0, 0), beams)
        extra = data.draw(st.lists(st.one_of(mutated_frames(), st.binary(max_size=40)),
                                   max_size=1))
        feed.append(frames + extra)
    config = NodeConfig(robot_id=2, tiles_x=tx, tiles_y=ty)
    own = data.draw(beam_ticks(tx * 16, ty * 16, 20))
    run_pair(config, own, feed)


def test_many_tiles_refined_evicted_long_run():
    """A fixed long run that fills R beyond the 16 stored slots (eviction) on both stacks."""
    import random

    rng = random.Random(5)
    config = NodeConfig(robot_id=3, tiles_x=6, tiles_y=5)
    ticks = []
    for _ in range(150):
        beams = []
        for _ in range(16):
            x0, y0 = rng.randrange(0, 96), rng.randrange(0, 80)
            beams.append(Beam(x0, y0, x0 + rng.randrange(-30, 30), y0 + rng.randrange(-30, 30),
                              rng.random() < 0.8))
        ticks.append(beams)
    py, c = run_pair(config, ticks)
    assert len(py.grid.refined) > 16  # the run really exercised eviction


@given(st.lists(packets(max_records=4), max_size=6))
def test_merge_random_valid_packets_identically(pkts):
    config = NodeConfig(robot_id=9, tiles_x=7, tiles_y=6)
    py, c = Node(config), fw.FirmwareNode(config)
    for p in pkts:
        frame = encode_packet(p)
        py.on_packet(frame, 0)
        c.on_packet(frame, 0)
    assert c.grid == py.grid
    assert c.rejected == py.rejected
    # What each then sends (masks and dirty order included) must match too.
    for k in range(3):
        assert py.on_tick(k, Pose(0, 0, 0), []) == c.on_tick(k, Pose(0, 0, 0), [])
