"""Delivery laws at the node: duplicates, reordering and loss cannot break SCC replicas."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from netsim_protocol.codec import encode_packet
from netsim_protocol.lattice import join_states, leq
from netsim_protocol.node import Node, NodeConfig
from netsim_protocol.records import Packet, Pose, TileRecord
from test_lattice_laws import TILES_X, TILES_Y, beams, grid_states, records

LAWS = settings(max_examples=1000)
POSE = Pose(0, 0, 0)


def frame_of(recs: list[TileRecord], sender: int = 1, seq: int = 0) -> bytes:
    return encode_packet(Packet(sender, seq, POSE, tuple(recs)))


frames = st.lists(records(), min_size=0, max_size=4).map(frame_of)


def node_with(grid, robot_id: int = 0) -> Node:
    node = Node(NodeConfig(robot_id, TILES_X, TILES_Y, refine_slots=grid.refine_slots))
    node.grid = grid.copy()
    return node


@LAWS
@given(grid_states(1), frames, st.integers(1, 4))
def test_applying_a_packet_k_times_equals_once(g, frame, k):
    once, many = node_with(g), node_with(g)
    once.on_packet(frame, 0)
    for _ in range(k):
        many.on_packet(frame, 0)
    assert many.grid == once.grid
    assert many.grid.masks == once.grid.masks
    assert leq(g, once.grid)


@LAWS
@given(st.data(), st.sampled_from([1, 2]))
def test_every_order_of_a_multiset_of_packets_gives_the_same_state(data, slots):
    g = data.draw(grid_states(slots))
    bag = data.draw(st.lists(frames, min_size=1, max_size=5))
    bag = bag + data.draw(st.lists(st.sampled_from(bag), max_size=3))  # duplicates
    order = data.draw(st.permutations(bag))
    a, b = node_with(g), node_with(g)
    for f in bag:
        a.on_packet(f, 0)
    for f in order:
        b.on_packet(f, 0)
    assert a.grid == b.grid


@settings(max_examples=300)
@given(st.data(), st.integers(2, 4), st.integers(0, 2**32 - 1))
def test_loss_duplication_reordering_never_exceed_the_join(data, n, seed):
    rng = np.random.default_rng(seed)
    slots = data.draw(st.sampled_from([1, 2]))
    nodes = [Node(NodeConfig(i, TILES_X, TILES_Y, refine_slots=slots,
                             refresh_every_ticks=data.draw(st.integers(1, 4))))
             for i in range(n)]
    # Phase 1: local updates only; every frame produced here is lost.
    for k in range(3):
        for node in nodes:
            node.on_tick(k, POSE, data.draw(beams(6)))
    initial = [node.grid.copy() for node in nodes]
    everything = initial[0]
    for s in initial[1:]:
        everything = join_states(everything, s)
    # Phase 2: no more updates; frames are lost, duplicated, delayed and reordered.
    pool: list[bytes] = []
    for k in range(3, 40):
        for node in nodes:
            pool.extend(node.on_tick(k, POSE, []))
        deliveries = int(rng.integers(0, 2 * n + 1))
        for _ in range(deliveries):
            if not pool:
                break
            frame = pool[int(rng.integers(len(pool)))]
            nodes[int(rng.integers(n))].on_packet(frame, k)
        if len(pool) > 20:  # the oldest frames are gone for good
            del pool[: int(rng.integers(1, len(pool)))]
    for node, start in zip(nodes, initial, strict=True):
        assert leq(start, node.grid)
        assert leq(node.grid, everything)
        assert node.rejected == dict.fromkeys(node.rejected, 0)
