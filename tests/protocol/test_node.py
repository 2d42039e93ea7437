"""The sans-IO Node: configuration, one frame per tick, whole-frame validation, baselines."""

from __future__ import annotations

import dataclasses

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from netsim_protocol.atop import Beam
from netsim_protocol.codec import decode_packet, encode_packet
from netsim_protocol.crc import crc16
from netsim_protocol.errors import LocalProtocolError
from netsim_protocol.lattice import leq
from netsim_protocol.node import Node, NodeConfig
from netsim_protocol.records import Packet, Pose, TileRecord
from test_lattice_laws import beams, records

POSE = Pose(120, -40, 64)
WALL = [Beam(2, y, 20, y, True) for y in range(2, 14)]


@pytest.mark.parametrize("field, value, match", [
    ("robot_id", 65535, "robot_id must be an int in 0..65534"),
    ("robot_id", -1, "robot_id"),
    ("tiles_x", 0, "tiles_x must be an int in 1..65535"),
    ("tiles_y", 70000, "tiles_y"),
    ("tiles_x", 300, r"tiles_x \* tiles_y must be <= 65535"),
    ("budget_bytes", 81, "budget_bytes must be an int in 82..1470"),
    ("budget_bytes", 1471, "budget_bytes"),
    ("mapper", "octomap", "mapper must be one of"),
    ("merge", "max", "merge must be one of"),
    ("refresh_every_ticks", 0, "refresh_every_ticks must be an int in 1..65535"),
    ("refine_slots", -1, "refine_slots"),
])
def test_config_validation_names_the_field(field, value, match):
    base = dict(robot_id=1, tiles_x=300 if field == "tiles_x" and value == 300 else 4,
                tiles_y=300 if field == "tiles_x" and value == 300 else 4)
    kwargs = {**base, field: value} if not (field == "tiles_x" and value == 300) else base
    with pytest.raises(LocalProtocolError, match=match):
        NodeConfig(**kwargs)


def test_config_is_frozen_with_the_brief_defaults():
    c = NodeConfig(3, 4, 5)
    assert (c.budget_bytes, c.mapper, c.merge, c.refresh_every_ticks) == (110, "atop", "scc", 4)
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.robot_id = 4  # type: ignore[misc]
    with pytest.raises(LocalProtocolError, match="config must be a NodeConfig"):
        Node({"robot_id": 1})  # type: ignore[arg-type]


def test_one_frame_per_tick_even_without_changes():
    node = Node(NodeConfig(9, 2, 2))
    frames = node.on_tick(0, POSE, [])
    assert len(frames) == 1
    p = decode_packet(frames[0])
    assert (p.sender_id, p.seq, p.pose, p.records) == (9, 0, POSE, ())
    frames = node.on_tick(50, POSE, WALL)
    p = decode_packet(frames[0])
    assert p.seq == 1 and p.records and len(frames[0]) <= 110


def test_two_nodes_share_a_map():
    a, b = Node(NodeConfig(1, 2, 2)), Node(NodeConfig(2, 2, 2))
    for k in range(40):
        fa = a.on_tick(k * 50, POSE, WALL if k < 5 else [])
        fb = b.on_tick(k * 50, POSE, [])
        b.on_packet(fa[0], k * 50)
        a.on_packet(fb[0], k * 50)
    assert a.grid == b.grid and a.grid.refined == [1]  # the wall is at coarse x = 10
    assert b.frames_applied == 40 and sum(b.rejected.values()) == 0
    assert (a.classify() == b.classify()).all()


def _good_frame() -> bytes:
    return encode_packet(Packet(5, 1, POSE, (TileRecord(0, 1, False, 0, False, 1, b"\x01"),)))


def _with_crc(body: bytes) -> bytes:
    return body + crc16(body).to_bytes(2, "little")


@pytest.mark.parametrize("frame, reason", [
    (b"\x10" * 5, "short"),
    (_good_frame()[:-1] + bytes([_good_frame()[-1] ^ 1]), "crc"),
    (_with_crc(bytes([0x10]) + _good_frame()[1:-2]), "bad_version"),
    (_with_crc(bytes([0x21]) + _good_frame()[1:-2]), "bad_flags"),
    (b"\x00" * 2000, "oversize"),
])
def test_rejections_are_counted_by_reason(frame, reason):
    node = Node(NodeConfig(0, 2, 2))
    before = node.grid.copy()
    node.on_packet(frame, 0)
    assert node.rejected[reason] == 1
    assert sum(node.rejected.values()) == 1
    assert node.grid == before and node.frames_applied == 0


def test_a_tile_outside_the_map_rejects_the_whole_frame():
    node = Node(NodeConfig(0, 2, 2))
    good = TileRecord(0, 1, False, 0, False, 1, b"\x01")
    outside = TileRecord(4, 1, False, 0, False, 1, b"\x01")  # map has tiles 0..3
    node.on_packet(encode_packet(Packet(5, 1, POSE, (good, outside))), 0)
    assert node.rejected["range"] == 1
    assert node.grid.ranks == [0, 0, 0, 0] and node.grid.masks == {}
    node.on_packet(encode_packet(Packet(5, 2, POSE, (good,))), 0)
    assert node.grid.ranks == [1, 0, 0, 0]


@settings(max_examples=300)
@given(st.binary(max_size=200))
def test_arbitrary_bytes_never_raise(junk):
    node = Node(NodeConfig(0, 2, 2))
    node.on_packet(junk, 0)
    assert sum(node.rejected.values()) + node.frames_applied == 1


@settings(max_examples=300)
@given(st.lists(records(), max_size=3), st.integers(0, 10_000), st.integers(0, 255))
def test_mutated_frames_never_raise_and_never_lower_the_state(recs, pos, value):
    node = Node(NodeConfig(0, 2, 2, refine_slots=1))
    frame = bytearray(encode_packet(Packet(5, 1, POSE, tuple(recs))))
    frame[pos % len(frame)] = value
    before = node.grid.copy()
    node.on_packet(bytes(frame), 0)
    assert leq(before, node.grid)


def test_runs_are_deterministic():
    def run() -> list[bytes]:
        nodes = [Node(NodeConfig(i, 3, 2, refresh_every_ticks=2)) for i in range(3)]
        out = []
        for k in range(30):
            frames = [n.on_tick(k, POSE, WALL if (k + i) % 3 == 0 else [])[0]
                      for i, n in enumerate(nodes)]
            for i, n in enumerate(nodes):
                for j, f in enumerate(frames):
                    if i != j:
                        n.on_packet(f, k)
            out.extend(frames)
        return out

    assert run() == run()


@settings(max_examples=50)
@given(beams(8))
def test_bresenham_and_mean_nodes_exchange_too(bs):
    for mapper, merge in (("bresenham", "scc"), ("atop", "mean")):
        a = Node(NodeConfig(1, 2, 2, mapper=mapper, merge=merge))
        b = Node(NodeConfig(2, 2, 2, mapper=mapper, merge=merge))
        for k in range(6):
            b.on_packet(a.on_tick(k, POSE, bs)[0], k)
            a.on_packet(b.on_tick(k, POSE, [])[0], k)
        assert sum(a.rejected.values()) == sum(b.rejected.values()) == 0


def test_logodds_node_transmits_its_classified_view():
    lo = Node(NodeConfig(1, 2, 2, mapper="logodds"))
    peer = Node(NodeConfig(2, 2, 2))
    frame = lo.on_tick(0, POSE, [Beam(2, 2, 20, 2, True)])[0]  # coarse (1,1) -> (10,1)
    assert lo.logodds is not None and lo.logodds.logodds[1, 10] > 0
    peer.on_packet(frame, 0)
    assert peer.grid.coarse_cell(10, 1) == 0x20  # occupied view, occ 2
    assert peer.grid.coarse_cell(5, 1) == 0x01  # free view
    assert peer.grid.coarse_cell(11, 1) == 0  # no lobes in the log-odds baseline
    # own observation wins in the log-odds node's view: three misses clear the cell ...
    for k in range(1, 4):
        lo.on_tick(k, POSE, [Beam(2, 2, 28, 2, False)])
    assert lo.classify()[1, 10] == -1
    # ... while the merged grid keeps the occupied-wins join of what was published
    assert lo.grid.classify()[1, 10] == 1
    # cells it never saw show what it received
    lo.on_packet(peer.on_tick(1, POSE, [Beam(2, 20, 20, 20, True)])[0], 5)
    assert (lo.classify()[10, :] != 0).any()
