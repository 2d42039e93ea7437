"""Differential tests of the dissemination policies (decision 0810): C against Python.

A small swarm of robots runs twice, once on the Python `Node` and once on the C node, fed the
same beams every tick and the same deliveries (a random schedule of which frame reaches which
robot, so deltas are lost and the digest has something to repair). Under every policy the
frames sent must be identical byte for byte, and after every tick the maps, rejection counts
and the dissemination counters must be identical. The C node's digest tree is also held to
the Python tree's hashes node by node.
"""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from netsim_protocol.atop import Beam
from netsim_protocol.codec import encode_packet
from netsim_protocol.digest_tree import tree_hashes
from netsim_protocol.node import DigestConfig, Node, NodeConfig
from netsim_protocol.records import DigestEntry, Packet, Pose

from netsim.cstack import node as fw

pytestmark = pytest.mark.skipif(
    not fw.available(),
    reason="firmware binding netsim._firmware not built (pip install -e . or "
    "python firmware/binding/build_ffi.py)")

POLICIES = ("paper", "refresh", "digest")
POSE = Pose(12, -7, 40)


class PyRobot:
    """The Python node behind the FirmwareNode's calls, so both run side by side."""

    def __init__(self, config: NodeConfig) -> None:
        self.node = Node(config)

    def tick(self, now_ms: int, beams: list[Beam]) -> bytes:
        return self.node.on_tick(now_ms, POSE, beams)[0]

    def hear(self, frame: bytes, now_ms: int) -> None:
        self.node.on_packet(frame, now_ms)


def assert_same(py: Node, c: fw.FirmwareNode, where: str) -> None:
    assert c.grid == py.grid, f"{where}: maps differ"
    assert c.rejected == py.rejected, f"{where}: rejections differ"
    assert c.tick_index == py.tick_index
    assert c.frames_applied == py.frames_applied, f"{where}: frames applied differ"
    for name in ("digest_entries_sent", "digest_entries_received", "answer_records_sent"):
        assert getattr(c, name) == getattr(py, name), f"{where}: {name} differs"


def assert_same_tree(py: Node, c: fw.FirmwareNode) -> None:
    """Every node of the C tree equals the Python tree's hash, computed from scratch."""
    from netsim.cstack.binding import ffi, lib

    dg = c._node.digest
    assert lib.ns_digest_refresh(ffi.addressof(dg), ffi.addressof(c._node.map)) == lib.NS_OK
    want = tree_hashes(py.grid)
    assert dg.root_level == len(want) - 1
    out = ffi.new("uint32_t *")
    for level, row in enumerate(want):
        got = []
        for i in range(len(row)):
            assert lib.ns_digest_hash(ffi.addressof(dg), ffi.addressof(c._node.map), level, i,
                                      out) == lib.NS_OK
            got.append(int(out[0]))
        assert got == row, f"level {level} hashes differ"


@st.composite
def beam_lists(draw, w_fine: int, h_fine: int) -> list[Beam]:
    beams = []
    for _ in range(draw(st.integers(0, 6))):
        x0 = draw(st.integers(-4, w_fine + 4))
        y0 = draw(st.integers(-4, h_fine + 4))
        beams.append(Beam(x0, y0, x0 + draw(st.integers(-40, 40)),
                          y0 + draw(st.integers(-40, 40)), draw(st.booleans())))
    return beams


@st.composite
def digest_configs(draw) -> DigestConfig:
    imin = draw(st.integers(1, 4))
    return DigestConfig(imin_ticks=imin, imax_ticks=imin << draw(st.integers(0, 5)),
                        k=draw(st.integers(1, 3)),
                        answer_blocks_per_tick=draw(st.integers(1, 3)),
                        entries_per_tick=draw(st.integers(1, 12)))


def run_swarm(data, policy: str, n_robots: int, tx: int, ty: int, ticks: int,
              budget: int, digest: DigestConfig) -> list[tuple[PyRobot, fw.FirmwareNode]]:
    robots = []
    for rid in range(n_robots):
        config = NodeConfig(robot_id=rid, tiles_x=tx, tiles_y=ty, budget_bytes=budget,
                            dissemination=policy, digest=digest, refresh_every_ticks=3)
        robots.append((PyRobot(config), fw.FirmwareNode(config)))
    # Mapping only in the first part of the run: the rest is repair, where the policies differ.
    map_ticks = data.draw(st.integers(1, max(1, ticks // 3)))
    for k in range(ticks):
        now_ms = k * 50
        sent = []
        for rid, (py, c) in enumerate(robots):
            beams = data.draw(beam_lists(tx * 16, ty * 16)) if k < map_ticks else []
            a = py.tick(now_ms, beams)
            b = c.on_tick(now_ms, POSE, beams)[0]
            assert a == b, f"tick {k} robot {rid}: frames differ"
            sent.append(a)
        for rid, (py, c) in enumerate(robots):
            for src, frame in enumerate(sent):
                if src == rid or not data.draw(st.booleans(), label="delivered"):
                    continue
                py.hear(frame, now_ms + 25)
                c.on_packet(frame, now_ms + 25)
            assert_same(py.node, c, f"tick {k} robot {rid}")
    return robots


@settings(max_examples=60)
@given(st.data(), st.sampled_from(POLICIES))
def test_policies_same_frames_maps_and_counters(data, policy):
    tx, ty = data.draw(st.integers(1, 6)), data.draw(st.integers(1, 5))
    digest = data.draw(digest_configs())
    budget = data.draw(st.sampled_from([82, 110, 160]))
    robots = run_swarm(data, policy, data.draw(st.integers(2, 3)), tx, ty,
                       data.draw(st.integers(4, 40)), budget, digest)
    for py, c in robots:
        assert_same_tree(py.node, c)


@settings(max_examples=15)
@given(st.data())
def test_digest_on_a_tree_of_three_levels(data):
    """17 x 16 = 272 tiles: root at level 3, partial nodes at every level."""
    digest = DigestConfig(imin_ticks=1, imax_ticks=8, k=1, answer_blocks_per_tick=2,
                          entries_per_tick=16)
    robots = run_swarm(data, "digest", 2, 17, 16, 30, 160, digest)
    for py, c in robots:
        assert_same_tree(py.node, c)
        assert c.digest_entries_sent > 0  # imin 1: the root fires in the first tick


def test_digest_repairs_what_paper_leaves_behind():
    """Deltas lost for 20 ticks: under digest the two robots agree again (in both stacks);
    under paper nothing repairs them. The default budget (110 B) holds one full record, so a
    stored tile's four quadrants take four frames: with strictly ascending service the first
    quadrant, re-requested every tick, starved the others and this run never converged; the
    cyclic service of 0810 repairs it within 30 ticks."""
    import random

    def run(policy: str) -> tuple[bool, list[tuple[PyRobot, fw.FirmwareNode]]]:
        rng = random.Random(3)
        digest = DigestConfig(imin_ticks=2, imax_ticks=64, k=1, answer_blocks_per_tick=1,
                              entries_per_tick=8)
        robots = []
        for rid in range(2):
            config = NodeConfig(robot_id=rid, tiles_x=5, tiles_y=4, dissemination=policy,
                                digest=digest)
            robots.append((PyRobot(config), fw.FirmwareNode(config)))
        for k in range(220):
            sent = []
            for py, c in robots:
                beams = []
                if k < 10:
                    for _ in range(8):
                        x0, y0 = rng.randrange(0, 80), rng.randrange(0, 64)
                        beams.append(Beam(x0, y0, x0 + rng.randrange(-30, 30),
                                          y0 + rng.randrange(-30, 30), rng.random() < 0.7))
                a = py.tick(k * 50, beams)
                assert a == c.on_tick(k * 50, POSE, beams)[0]
                sent.append(a)
            if k >= 20:  # everything before tick 20 is lost
                for rid, (py, c) in enumerate(robots):
                    frame = sent[1 - rid]
                    py.hear(frame, k * 50 + 25)
                    c.on_packet(frame, k * 50 + 25)
            for py, c in robots:
                assert_same(py.node, c, f"{policy} tick {k}")
        agree = robots[0][1].grid == robots[1][1].grid
        return agree, robots

    agree, robots = run("digest")
    assert agree
    assert all(c.answer_records_sent > 0 for _, c in robots)
    assert any(robots[0][0].node.grid.stored)  # a tile stored fine: four blocks to answer
    agree, _ = run("paper")
    assert not agree


def _entry_frame(entries: list[tuple[int, int, int]]) -> bytes:
    return encode_packet(Packet(2, 0, POSE, (), digest=tuple(DigestEntry(*e) for e in entries)))


@pytest.mark.parametrize("policy", POLICIES)
def test_entries_outside_the_tree_refused_by_both(policy):
    """A valid section naming a node outside this map's tree: range, nothing merged."""
    config = NodeConfig(robot_id=1, tiles_x=5, tiles_y=4, dissemination=policy)  # R = 2
    py, c = Node(config), fw.FirmwareNode(config)
    for entries in ([(2, 1, 5)], [(0, 20, 5)], [(1, 2, 0)], [(3, 0, 9)], [(0, 3, 1), (4, 0, 1)]):
        frame = _entry_frame(entries)
        py.on_packet(frame, 0)
        c.on_packet(frame, 0)
        assert c.rejected == py.rejected
        assert c.digest_entries_received == py.digest_entries_received == 0
    assert py.rejected["range"] == 5
    ok = [(0, 19, 5), (1, 1, 0), (2, 0, 7)]
    py.on_packet(_entry_frame(ok), 0)
    c.on_packet(_entry_frame(ok), 0)
    assert c.digest_entries_received == py.digest_entries_received == 3
    assert c.frames_applied == py.frames_applied == 1


def test_policy_ids_are_the_c_core_s_and_the_registry_s():
    from netsim_protocol.dissemination import DISSEMINATIONS

    from netsim.cstack.binding import lib

    assert fw.FIRMWARE_DISSEMINATIONS == {
        "paper": lib.NS_DISSEM_PAPER, "refresh": lib.NS_DISSEM_REFRESH,
        "digest": lib.NS_DISSEM_DIGEST}
    # The spec's [dissemination] order, which the registry follows.
    assert list(fw.FIRMWARE_DISSEMINATIONS) == list(DISSEMINATIONS)


@pytest.mark.parametrize("policy", ["paper", "digest"])
def test_whole_run_firmware_equals_python_under_policy(policy):
    """A seeded run on `--stack firmware` (the fused C robot: ns_robot_tick and
    ns_robot_on_packet through the C node) equals the same run on `--stack python`: packets,
    receptions, maps, trajectories and the summary (refresh: test_robot_differential)."""
    import sys
    from pathlib import Path

    from netsim.agents.firmware import FirmwareRobotAgent
    from netsim.scenario import load_scenario, with_overrides

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    try:
        import test_robot_differential as rd
    finally:
        sys.path.pop(0)
    base = load_scenario(None, robots=5, duration=4.0, seed=7)
    d_py, s_py, _ = rd._digests(with_overrides(base, stack="python", dissemination=policy))
    d_fw, s_fw, r_fw = rd._digests(with_overrides(base, stack="firmware",
                                                  dissemination=policy))
    assert {k: v for k, v in d_fw.items() if k != "summary"} == \
        {k: v for k, v in d_py.items() if k != "summary"}
    assert {k: repr(v) for k, v in s_fw.items()} == {k: repr(v) for k, v in s_py.items()}
    assert all(type(getattr(a, "wrapped", a)) is FirmwareRobotAgent for a in rd._AGENTS)
    if policy == "digest":
        nodes = [getattr(a, "wrapped", a).node for a in rd._AGENTS]
        assert sum(n.digest_entries_sent for n in nodes) > 0


@pytest.mark.parametrize("b", [2, 3, 4])
def test_digest_one_tick_contacts_same_in_both_stacks(b):
    """Links up one tick in every B (edge e of the ring at ticks k % B == e % B), the schedule
    where 0817 found digest never agreeing: with sticky pending sets (0830) both stacks send
    the same frames and hold the same maps and counters every tick, and the ring agrees."""
    import random

    rng = random.Random(b)
    digest = DigestConfig(imin_ticks=2, imax_ticks=64, k=1, answer_blocks_per_tick=1,
                          entries_per_tick=8)
    n = 3
    robots = []
    for rid in range(n):
        config = NodeConfig(robot_id=rid, tiles_x=5, tiles_y=4, dissemination="digest",
                            digest=digest)
        robots.append((PyRobot(config), fw.FirmwareNode(config)))
    for k in range(600):
        sent = []
        for rid, (py, c) in enumerate(robots):
            beams = []
            if k < 6:  # deltas of the first ticks are lost below: only the digest repairs
                for _ in range(6):
                    x0, y0 = rng.randrange(0, 80), rng.randrange(0, 64)
                    beams.append(Beam(x0, y0, x0 + rng.randrange(-30, 30),
                                      y0 + rng.randrange(-30, 30), rng.random() < 0.7))
            a = py.tick(k * 50, beams)
            assert a == c.on_tick(k * 50, POSE, beams)[0], f"tick {k} robot {rid}"
            sent.append(a)
        if k >= 10:
            for e in range(n):
                if k % b != e % b:
                    continue
                i, j = e, (e + 1) % n
                for src, dst in ((i, j), (j, i)):
                    robots[dst][0].hear(sent[src], k * 50 + 25)
                    robots[dst][1].on_packet(sent[src], k * 50 + 25)
        for rid, (py, c) in enumerate(robots):
            assert_same(py.node, c, f"B {b} tick {k} robot {rid}")
    grids = [c.grid for _, c in robots]
    assert all(g == grids[0] for g in grids[1:])
    for py, c in robots:
        assert_same_tree(py.node, c)
