"""The shared-decode reception path equals the bytes path (decision 1012).

`decode_received(frame)` is made once per frame and handed to every receiver
(`Node.on_received`, `Robot.on_received`); the reference is the bytes path as it stood before
it: `decode_packet`, a rejection counted by its reason, else `Node.receive` with the digest
entries as (level, index, hash). Both must leave every receiver in the same state: grid,
masks, changed set, counters, rejection reasons, the digest policy's pending sets, hot list,
Trickle state and cached tree (which must also equal the tree computed from scratch: the
refresh's early return of 1012 may not hide a change).
"""

from __future__ import annotations

import random

from hypothesis import given, settings
from hypothesis import strategies as st
from netsim_protocol.atop import Beam
from netsim_protocol.auth import AuthConfig, SecureNode, seal_frame
from netsim_protocol.codec import decode_packet, encode_packet
from netsim_protocol.crc import crc16
from netsim_protocol.digest_tree import level_sizes, tree_hashes
from netsim_protocol.dissemination import DISSEMINATIONS
from netsim_protocol.dissemination.digest import DigestPolicy
from netsim_protocol.errors import RemoteProtocolError
from netsim_protocol.node import Node, NodeConfig, decode_received, decode_received_cached
from netsim_protocol.records import DigestEntry, Packet, Pose, TileRecord
from netsim_protocol.trickle import Trickle
from test_lattice_laws import TILES_X, TILES_Y, grid_states, records
from test_robot import make_robot

FULL = (1 << 64) - 1


def reference_on_packet(node: Node, frame: bytes) -> None:
    """The bytes path before 1012: decode, count a refusal, else check and merge (receive)."""
    try:
        packet = decode_packet(frame)
    except RemoteProtocolError as err:
        node.rejected[err.reason] += 1
        return
    node.receive(packet.records, [(e.level, e.index, e.hash) for e in packet.digest],
                 packet.sender_id)


def snapshot(node: Node) -> list[object]:
    """Everything reception can change in a node, as comparable values."""
    g = node.grid
    out: list[object] = [g.state(), dict(g.masks), list(g.dirty_since.items()),
                         sorted(g.changed), dict(node.rejected), node.frames_applied, g.tick]
    p = node.policy
    if isinstance(p, DigestPolicy):
        out += [sorted(p.pending_entries), sorted(p.pending_answers), list(p.hot),
                sorted(p.hot_from.items()), p.root_once, p.last_differ_tick, p.differ_from,
                p.entries_received, p.last_entry, p.last_answer,
                tuple(getattr(p.trickle, name) for name in Trickle.__slots__),
                [list(level) for level in p.tree.hashes]]
    return out


def assert_tree_true(node: Node) -> None:
    p = node.policy
    if isinstance(p, DigestPolicy):
        p.tree.refresh()
        assert p.tree.hashes == tree_hashes(node.grid)


def digest_node_on(grid, robot_id: int = 0) -> Node:
    """A digest node holding a copy of `grid` (the policy's tree built over that copy)."""
    node = Node(NodeConfig(robot_id, grid.tiles_x, grid.tiles_y,
                           refine_slots=grid.refine_slots, dissemination="digest"))
    node.grid = grid.copy()
    node.policy = DISSEMINATIONS["digest"](node.config, node.grid)
    return node


# ---- frames: valid ones, some naming tiles or tree nodes outside a 2 x 2 map, malformed ----
N_TILES = TILES_X * TILES_Y
SIZES = level_sizes(N_TILES)  # [4, 1]


@st.composite
def digests(draw) -> tuple[DigestEntry, ...]:
    # Levels up to 3 and indices up to 5: inside and outside the 2 x 2 map's tree (R = 1).
    keys = draw(st.sets(st.tuples(st.integers(0, 3), st.integers(0, 5)), max_size=5))
    keys = {(lv, i if lv < 4 else 0) for lv, i in keys}
    return tuple(DigestEntry(lv, i, draw(st.integers(0, 2**32 - 1))) for lv, i in sorted(keys))


@st.composite
def valid_frames(draw) -> bytes:
    recs = draw(st.lists(st.one_of(records(), records(N_TILES + 3)), max_size=4))
    digest = draw(digests())
    sender = draw(st.integers(0, 5))
    return encode_packet(Packet(sender, draw(st.integers(0, 0xFFFF)), Pose(1, -2, 3),
                                tuple(recs), digest=digest))


@st.composite
def malformed(draw) -> bytes:
    frame = draw(valid_frames())
    kind = draw(st.sampled_from(["flip", "cut", "junk", "recrc"]))
    if kind == "junk":
        return draw(st.binary(max_size=80))
    if kind == "cut":
        return frame[:draw(st.integers(0, len(frame) - 1))]
    b = bytearray(frame)
    i = draw(st.integers(0, len(b) - 1))
    b[i] ^= 1 << draw(st.integers(0, 7))
    if kind == "recrc":  # a body error behind a valid CRC: the decoder's later checks
        b[-2:] = crc16(bytes(b[:-2])).to_bytes(2, "little")
    return bytes(b)


frames = st.one_of(valid_frames(), malformed())


@settings(max_examples=200)
@given(grid_states(1), st.lists(frames, min_size=1, max_size=6), st.integers(2, 3))
def test_shared_decode_equals_the_bytes_path_for_every_receiver(g, bag, receivers):
    ref = [digest_node_on(g, r + 1) for r in range(receivers)]
    new = [digest_node_on(g, r + 1) for r in range(receivers)]
    for frame in bag:
        received = decode_received(frame)  # once per frame, shared by the receivers
        for a, b in zip(ref, new, strict=True):
            before = a.frames_applied
            reference_on_packet(a, frame)
            assert b.on_received(received) == (a.frames_applied == before + 1)
            assert snapshot(a) == snapshot(b)
    for a, b in zip(ref, new, strict=True):
        assert_tree_true(a)
        assert_tree_true(b)
        assert snapshot(a) == snapshot(b)


@settings(max_examples=200)
@given(grid_states(2), frames)
def test_on_received_says_whether_it_merged_and_on_packet_is_the_same_path(g, frame):
    a, b, c = digest_node_on(g), digest_node_on(g), digest_node_on(g)
    before = a.frames_applied
    reference_on_packet(a, frame)
    merged = b.on_received(decode_received(frame))
    c.on_packet(frame, 0)
    assert merged == (a.frames_applied == before + 1)
    assert snapshot(a) == snapshot(b) == snapshot(c)
    rx = decode_received(frame)
    assert decode_received_cached(frame) == rx
    try:
        packet = decode_packet(frame)
    except RemoteProtocolError as err:
        assert rx.packet is None and rx.reason == err.reason and rx.entries == ()
    else:
        assert rx.packet == packet and rx.reason is None
        assert rx.entries == tuple((e.level, e.index, e.hash) for e in packet.digest)


# ---- a small swarm: mapping, digests, answers, with corrupted and out-of-map frames --------
SWARM_TX, SWARM_TY = 5, 4  # 20 tiles: the tree has levels 0..2
FINE_W, FINE_H = SWARM_TX * 16, SWARM_TY * 16


def _beams(rng: random.Random) -> list[Beam]:
    out = []
    for _ in range(rng.randint(0, 6)):
        x0, y0 = rng.randint(0, FINE_W - 1), rng.randint(0, FINE_H - 1)
        out.append(Beam(x0, y0, min(FINE_W - 1, max(0, x0 + rng.randint(-20, 20))),
                        min(FINE_H - 1, max(0, y0 + rng.randint(-20, 20))), rng.random() < 0.5))
    return out


def _spoil(rng: random.Random, frame: bytes) -> bytes:
    kind = rng.randrange(5)
    if kind == 0:  # a flipped bit (the CRC catches it)
        b = bytearray(frame)
        b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
        return bytes(b)
    if kind == 1:
        return frame[:rng.randrange(len(frame))]
    if kind == 2:  # a record past this map
        rec = TileRecord(SWARM_TX * SWARM_TY + rng.randrange(4), 128, False, 0, False, FULL,
                         bytes([0x11]) * 64)
        return encode_packet(Packet(7, 0, Pose(0, 0, 0), (rec,)))
    if kind == 3:  # a digest entry past this map's tree
        entry = DigestEntry(rng.choice([1, 3]), rng.randrange(2, 6), rng.randrange(1, 99))
        return encode_packet(Packet(7, 0, Pose(0, 0, 0), (), digest=(entry,)))
    return bytes(rng.randrange(256) for _ in range(rng.randrange(40)))


@settings(max_examples=15)
@given(st.integers(0, 2**32 - 1), st.integers(3, 5))
def test_a_swarm_receiving_through_the_shared_decode_stays_equal_to_the_bytes_path(seed, n):
    def swarm() -> list[Node]:
        return [Node(NodeConfig(i, SWARM_TX, SWARM_TY, refine_slots=2,
                                dissemination="digest")) for i in range(n)]

    ref, new = swarm(), swarm()
    rng = random.Random(seed)
    for tick in range(30):
        for i in range(n):
            bs = _beams(rng)
            pose = Pose(rng.randint(0, 300), rng.randint(0, 300), rng.randrange(256))
            (fa,) = ref[i].on_tick(tick * 50, pose, bs)
            (fb,) = new[i].on_tick(tick * 50, pose, bs)
            assert fa == fb
            sent = [fa] + ([_spoil(rng, fa)] if rng.random() < 0.2 else [])
            for frame in sent:
                received = decode_received_cached(frame)
                for j in range(n):
                    if j == i or rng.random() < 0.2:  # the sender, and a lost frame
                        continue
                    reference_on_packet(ref[j], frame)
                    new[j].on_received(received)
                    assert snapshot(ref[j]) == snapshot(new[j])
    for a, b in zip(ref, new, strict=True):
        assert_tree_true(a)
        assert_tree_true(b)
        assert snapshot(a) == snapshot(b)
    assert sum(sum(node.rejected.values()) for node in new) > 0  # the spoiled frames counted


# ---- the robot: the neighbour table and the node behind it ----------------------------------
def _table(robot) -> list[object]:
    return sorted(robot.table._latest.items())


@settings(max_examples=100)
@given(st.lists(frames, min_size=1, max_size=6))
def test_robot_on_received_equals_robot_on_packet(bag):
    a, b = make_robot(0), make_robot(0)
    for k, frame in enumerate(bag):
        assert a.on_packet(frame, 100 + k) == b.on_received(decode_received(frame), 100 + k)
        assert _table(a) == _table(b)
        assert snapshot(a.node) == snapshot(b.node)


def test_robot_on_received_hands_a_wrapped_node_the_bytes():
    key = bytes(range(16))
    rec = TileRecord(0, 64, False, 0, False, FULL, bytes([0x01]) * 64)
    sealed = seal_frame(encode_packet(Packet(2, 7, Pose(40, 50, 60), (rec,))), key, 1)
    a = make_robot(0, node=SecureNode(Node(NodeConfig(0, 4, 4)), AuthConfig(key, (0, 2))))
    b = make_robot(0, node=SecureNode(Node(NodeConfig(0, 4, 4)), AuthConfig(key, (0, 2))))
    received = decode_received(sealed)
    assert received.packet is None  # the plain codec refuses a sealed frame
    assert a.on_packet(sealed, 2000)
    assert b.on_received(received, 2000)  # the SecureNode opens the bytes itself
    assert _table(a) == _table(b) == [(2, (40, 50, 60, 2000))]
    assert a.node.frames_applied == b.node.frames_applied == 1
