"""Dissemination policies: the registry, refresh = v1, paper = deltas, digest = decision 0810."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from netsim_protocol._generated import PACKET_OVERHEAD_BYTES
from netsim_protocol.cells import FULL_MASK
from netsim_protocol.digest_tree import tree_hashes
from netsim_protocol.dissemination import DISSEMINATIONS
from netsim_protocol.errors import LocalProtocolError
from netsim_protocol.grid import Grid
from netsim_protocol.lattice import apply_record
from netsim_protocol.node import DigestConfig, Node, NodeConfig
from netsim_protocol.pde import PacketBuilder
from netsim_protocol.records import Pose, TileRecord
from test_lattice_laws import beams

POSE = Pose(0, 0, 0)


def test_registry_and_config_checks():
    assert sorted(DISSEMINATIONS) == ["digest", "paper", "refresh"]
    assert NodeConfig(0, 2, 2).dissemination == "digest"
    with pytest.raises(LocalProtocolError, match="NodeConfig.dissemination must be one of"):
        NodeConfig(0, 2, 2, dissemination="gossip")
    with pytest.raises(LocalProtocolError, match="NodeConfig.digest must be a DigestConfig"):
        NodeConfig(0, 2, 2, digest={"k": 1})


@pytest.mark.parametrize(("field", "value", "msg"), [
    ("imin_ticks", 0, "DigestConfig.imin_ticks must be >= 1"),
    ("imax_ticks", 3, "DigestConfig.imax_ticks must be imin_ticks \\* 2\\^d"),
    ("k", 0, "DigestConfig.k must be in 1..255"),
    ("answer_blocks_per_tick", 0, "DigestConfig.answer_blocks_per_tick must be an int in 1..255"),
    ("entries_per_tick", 256, "DigestConfig.entries_per_tick must be an int in 1..255"),
    ("k", 1.0, "DigestConfig.k must be an int"),
])
def test_digest_config_range_checks(field, value, msg):
    with pytest.raises(LocalProtocolError, match=msg):
        DigestConfig(**{field: value})


@settings(max_examples=40)
@given(st.data(), st.sampled_from([1, 2, 4]), st.sampled_from([82, 110]))
def test_refresh_is_v1_pde_frame_for_frame(data, refresh, budget):
    node = Node(NodeConfig(0, 2, 2, budget_bytes=budget, refresh_every_ticks=refresh,
                           dissemination="refresh"))
    ref = Grid(2, 2)
    pde = PacketBuilder(0, budget, refresh)
    from netsim_protocol.codec import encode_packet
    from netsim_protocol.mappers import make_mapper
    mapper = make_mapper("atop")
    for k in range(data.draw(st.integers(1, 12))):
        bs = data.draw(beams(6))
        ref.tick = k
        mapper.apply(ref, bs)
        want = encode_packet(pde.build(ref, k, POSE))
        assert node.on_tick(k, POSE, bs) == [want]


def test_paper_sends_deltas_only():
    node = Node(NodeConfig(0, 2, 2, dissemination="paper"))
    first, _ = node.tick_content(data_beams())
    assert first and all(not r.covers_all or r.mask == FULL_MASK for r in first)
    for _ in range(10):  # nothing dirty: empty frames, no refresh
        records, entries = node.tick_content([])
        assert records == [] and entries == []


def data_beams():
    from netsim_protocol.atop import Beam
    return [Beam(2, 2, 20, 9, True), Beam(3, 30, 12, 4, True)]


def digest_node(rid=0, tx=6, ty=3, **kw) -> Node:
    return Node(NodeConfig(rid, tx, ty, dissemination="digest", digest=DigestConfig(**kw)))


def seeded(node: Node, tiles: dict[int, int]) -> Node:
    """Give the node map content without pending deltas (only the digest can carry it)."""
    g = node.grid
    for t, v in tiles.items():
        apply_record(g, TileRecord(t, 64 * 30, False, 0, False, FULL_MASK, bytes([v]) * 64))
    g.masks.clear()
    g.dirty_since.clear()
    return node


def test_entries_outside_the_tree_are_range_and_merge_nothing():
    node = seeded(digest_node(), {0: 0x11})
    before = node.grid.state()
    rec = TileRecord(1, 64, False, 0, False, FULL_MASK, bytes([0x10]) * 64)
    for bad in [(3, 0, 1), (2, 1, 1), (1, 2, 1), (0, 18, 1)]:  # 18 tiles: R = 2, sizes 18, 2, 1
        assert not node.receive([rec], [bad])
    assert node.rejected["range"] == 4 and node.grid.state() == before
    assert node.receive([rec], [(2, 0, 5)])


def test_a_two_node_repair_then_quiet():
    a = seeded(digest_node(0), {0: 0x11, 17: 0x23})
    b = seeded(digest_node(1), {5: 0x40})
    for _ in range(200):
        fa, fb = a.tick_content([]), b.tick_content([])
        b.receive(*fa)
        a.receive(*fb)
        if a.grid == b.grid:
            break
    else:
        raise AssertionError("no agreement in 200 ticks")
    assert a.grid == b.grid and a.grid.rank(0) and a.grid.rank(5) and a.grid.rank(17)
    assert a.answer_records_sent >= 2 and b.answer_records_sent >= 1
    # What was pending when they agreed drains: sticky items (0830) leave when the neighbour
    # sends an equal entry, or all at once imax_ticks after the last differing entry heard.
    for _ in range(a.policy.trickle.imax_ticks + 2):
        fa, fb = a.tick_content([]), b.tick_content([])
        b.receive(*fa)
        a.receive(*fb)
    sent = a.digest_entries_sent + b.digest_entries_sent
    # Agreed: only the root entry, at most once per Trickle interval, no records.
    for _ in range(300):
        fa, fb = a.tick_content([]), b.tick_content([])
        assert fa[0] == [] and fb[0] == [] and all(e[0] == 2 for e in fa[1] + fb[1])
        assert not a.policy.pending_answers and not b.policy.pending_answers
        b.receive(*fa)
        a.receive(*fb)
    assert a.digest_entries_sent + b.digest_entries_sent - sent <= 2 * (300 // 64 + 2)


@pytest.mark.parametrize(("a", "e"), [(1, 8), (2, 3), (1, 1)])
def test_a_forged_digest_costs_at_most_the_per_tick_budgets(a, e):
    node = digest_node(0, 20, 15, answer_blocks_per_tick=a, entries_per_tick=e)  # R = 3
    seeded(node, {t: 0x10 + (t % 7) for t in range(0, 300, 3)})
    node.grid.refine(4)
    node.grid.masks.clear()
    node.grid.dirty_since.clear()
    node.policy.tree.refresh()
    hashes = tree_hashes(node.grid)
    # "Every node differs": a different hash at every level, as many entries as a frame holds.
    forged = [(lv, i, hashes[lv][i] ^ 1) for lv in (3, 2, 1) for i in range(len(hashes[lv]))]
    forged += [(0, i, hashes[0][i] ^ 1) for i in range(255 - len(forged))]
    before = node.grid.state()
    for k in range(120):
        if k % 3 == 0:
            assert node.receive([], forged)
        records, entries = node.tick_content([])
        assert len(records) <= a and len(entries) <= e
    assert node.grid.state() == before  # a digest never changes a map
    assert node.answer_records_sent == 120 * a or node.policy.pending_answers == set()


def test_deltas_then_answers_then_entries():
    """0838: this tick's deltas first, then answers and entries into what they leave."""
    node = seeded(digest_node(0), {0: 0x11, 1: 0x12})
    twin = seeded(digest_node(0), {0: 0x11, 1: 0x12})  # asked nothing: deltas only
    node.receive([], [(0, 0, 12345), (0, 1, 777)])
    records, entries = node.tick_content(data_beams())
    deltas, _ = twin.tick_content(data_beams())
    assert deltas and records[:len(deltas)] == deltas
    answers = records[len(deltas):]
    assert [(r.tile_id, r.mask) for r in answers] == [(0, FULL_MASK)][:len(answers)]
    assert node.answer_records_sent == len(answers)
    left = node.config.budget_bytes - PACKET_OVERHEAD_BYTES - sum(r.wire_size for r in records)
    want = min(2, (left - 1) // 7)
    assert entries[:want] == [(0, 0, node.policy.tree.hash(0, 0)),
                              (0, 1, node.policy.tree.hash(0, 1))][:want]
    # No deltas left: the next answer leads (tile 1 after tile 0, cyclically).
    records, _ = node.tick_content([])
    assert records[0].tile_id == (1 if answers else 0) and records[0].mask == FULL_MASK


def test_the_registry_is_the_spec_s_list():
    from netsim_protocol._generated import DISSEMINATION_DEFAULT, DISSEMINATION_POLICIES

    assert tuple(DISSEMINATIONS) == DISSEMINATION_POLICIES
    assert NodeConfig(0, 1, 1).dissemination == DISSEMINATION_DEFAULT


def test_digest_frames_on_the_wire():
    from netsim_protocol._generated import DIGEST_FLAG
    from netsim_protocol.codec import decode_packet

    a = seeded(digest_node(0), {0: 0x11, 17: 0x23})
    b = seeded(digest_node(1), {5: 0x40})
    flagged = 0
    for k in range(200):
        fa, fb = a.on_tick(k, POSE, [])[0], b.on_tick(k, POSE, [])[0]
        for frame in (fa, fb):
            p = decode_packet(frame)
            if p.digest:
                flagged += 1
                assert frame[0] & DIGEST_FLAG
        b.on_packet(fa, k)
        a.on_packet(fb, k)
        if a.grid == b.grid:
            break
    assert a.grid == b.grid and flagged
    assert a.digest_entries_received == b.digest_entries_sent


def test_a_frame_with_an_entry_outside_the_tree_is_range_and_merges_nothing():
    from netsim_protocol.codec import encode_packet
    from netsim_protocol.records import DigestEntry, Packet

    node = seeded(digest_node(0, 2, 1), {0: 0x11})  # 2 tiles: R = 1, levels of 2 and 1
    before = node.grid.state()
    rec = TileRecord(1, 64, False, 0, False, FULL_MASK, bytes([0x10]) * 64)
    for bad in (DigestEntry(0, 2, 5), DigestEntry(1, 1, 5), DigestEntry(2, 0, 5)):
        node.on_packet(encode_packet(Packet(3, 0, POSE, (rec,), digest=(bad,))), 0)
    assert node.rejected["range"] == 3 and node.grid.state() == before
    node.on_packet(encode_packet(Packet(3, 0, POSE, (rec,), digest=(DigestEntry(1, 0, 5),))), 0)
    assert node.grid.rank(1) and node.digest_entries_received == 1


def test_quiet_sets_drain_each_item_once_and_drop_none_unsent():
    """0839: imax_ticks after the last differing entry each pending item leaves when it is
    next sent, so nothing that joined because of a difference leaves unsent."""
    node = seeded(digest_node(0, imin_ticks=1, imax_ticks=4, entries_per_tick=1),
                  {0: 0x11, 1: 0x12, 2: 0x13})
    node.receive([], [(0, 0, 12345), (0, 1, 777), (0, 2, 99)])
    policy = node.policy
    asked_answers = set(policy.pending_answers)
    assert len(asked_answers) == 3 and len(policy.pending_entries) == 3
    sent_answers: list[int] = []
    sent_entries: list[tuple[int, int]] = []
    drained_at = None
    for tick in range(40):
        records, entries = node.tick_content([])
        sent_answers += [r.tile_id * 4 + r.quadrant for r in records if r.mask == FULL_MASK]
        sent_entries += [(lv, i) for lv, i, _ in entries if lv == 0]
        if policy.draining and drained_at is None:
            drained_at = tick
        if not policy.pending_answers and not policy.pending_entries:
            break
    assert drained_at is not None and drained_at >= 3  # sticky until imax quiet ticks
    assert not policy.pending_answers and not policy.pending_entries
    assert asked_answers <= set(sent_answers)
    assert {(0, 0), (0, 1), (0, 2)} <= set(sent_entries)
    # Before draining the sticky items went round more than once.
    assert len(sent_answers) > len(asked_answers)


def test_equal_tile_entry_keeps_the_answers_another_neighbour_asked_for():
    """0839: a neighbour agreeing on a tile removes the tile's entry, not its answers."""
    node = seeded(digest_node(0), {0: 0x11})
    node.receive([], [(0, 0, 12345)])  # neighbour A lacks tile 0
    assert node.policy.pending_answers == {0}
    node.receive([], [(0, 0, node.policy.tree.hash(0, 0))])  # neighbour B agrees
    assert (0, 0) not in node.policy.pending_entries
    assert node.policy.pending_answers == {0}


def test_hot_tiles_answer_first_and_only_order_the_sticky_set():
    """0865: tiles a neighbour's differing tile entry showed it lacks are answered first
    (at most a - 1 a tick, then the rest, then hot again); the list holds the newest
    DIGEST_HOT_TILES, an equal tile entry removes a tile from it, and no answer leaves the
    sticky set because its tile left the list."""
    from netsim_protocol._generated import DIGEST_HOT_TILES
    node = seeded(digest_node(0, answer_blocks_per_tick=4), {t: 0x10 + t for t in range(12)})
    policy = node.policy
    for t in range(10):  # ten requests from ten robots: the two oldest fall off the list
        node.receive([], [(0, t, 12345)], sender_id=10 + t)
    assert DIGEST_HOT_TILES == 8
    assert policy.hot == list(range(2, 10))
    assert policy.pending_answers == {4 * t for t in range(10)}
    node.receive([], [(0, 3, policy.tree.hash(0, 3))])  # a neighbour agrees on tile 3
    assert policy.hot == [2, 4, 5, 6, 7, 8, 9]
    assert 4 * 3 in policy.pending_answers  # still sticky: another neighbour may want it
    rest = {0, 1, 3}
    for _ in range(2):
        hot_before = list(policy.hot)
        records, _ = node.tick_content([])
        tiles = [r.tile_id for r in records]
        assert len(tiles) == 4  # small uniform blocks: the cap binds, not the frame
        assert all(t in hot_before for t in tiles[:3]) and tiles[3] in rest | set(hot_before)
    # 0947: sending does not end a tile's turn; nothing drained yet.
    assert policy.hot == [2, 4, 5, 6, 7, 8, 9]
    assert policy.pending_answers == {4 * t for t in range(10)}
    # Once no answer of a hot tile is pending, it leaves the list.
    policy.pending_answers.discard(4 * 9)
    node.tick_content([])
    assert 9 not in policy.hot


def test_a_hot_answer_goes_first_until_its_asker_is_heard():
    """0947: a hot tile's answers go first every tick until a frame from the robot whose
    differing tile entry asked for it is accepted; then they wait in the sticky rest (still
    pending) unless that frame asks again."""
    node = seeded(digest_node(0, answer_blocks_per_tick=2), {t: 0x10 + t for t in range(6)})
    policy = node.policy
    node.receive([], [(0, 0, 12345), (0, 1, 12345)], sender_id=5)  # robot 5 lacks 0 and 1
    node.receive([], [(0, 2, 12345)], sender_id=6)  # robot 6 lacks 2
    assert policy.hot == [0, 1, 2] and policy.hot_from == {0: 5, 1: 5, 2: 6}

    def tick() -> list[int]:
        records, _ = node.tick_content([])
        return [r.tile_id for r in records]

    for _ in range(3):  # the hot tiles, cyclically, every tick: nobody was heard again
        assert set(tick()) <= {0, 1, 2}
    assert policy.hot == [0, 1, 2]
    node.receive([], [(0, 1, 12345)], sender_id=5)  # robot 5 again: it still lacks 1 only
    assert policy.hot == [2, 1] and policy.hot_from == {1: 5, 2: 6}  # 1 asked again: appended
    node.receive([], [], sender_id=7)  # a frame from a robot that asked for nothing
    assert policy.hot == [2, 1]
    node.receive([], [], sender_id=6)  # robot 6's next frame does not ask for tile 2
    assert policy.hot == [1]
    assert policy.pending_answers == {0, 4, 8}  # all still sticky
    assert all(t == 1 for t in tick()[:1])
    node.receive([], [(0, 1, policy.tree.hash(0, 1))], sender_id=8)  # robot 8 agrees on 1
    assert policy.hot == [] and policy.hot_from == {}


def test_agreement_heard_from_one_neighbour_says_nothing_about_the_one_that_differed():
    """1002: on a line 1 - 2 - 3, robot 2 hears robot 3 differ and robot 1 agree; robot 1's
    equal root must not count toward robot 2's Trickle suppression or start its drain (robot
    3, which robot 1 cannot reach, still differs). Robot 3's own equal root does both. An
    equal entry from anyone still removes that node's pending entry (0830 (a))."""
    node = seeded(digest_node(2), {0: 0x11})
    policy = node.policy
    root = policy.tree.root
    policy.tree.refresh()
    mine_tile, mine_root = policy.tree.hash(0, 0), policy.tree.root_hash()
    node.receive([], [(0, 0, 12345)], sender_id=3)  # robot 3 differs on tile 0
    assert policy.differ_from == 3 and (0, 0) in policy.pending_entries
    differ_tick = policy.last_differ_tick
    node.tick_content([])  # a tick later (no difference heard in it)
    counter = policy.trickle.counter
    node.receive([], [(0, 0, mine_tile), (root, 0, mine_root)], sender_id=1)  # robot 1 agrees
    assert (0, 0) not in policy.pending_entries  # 0830 (a): robot 1 agrees on the tile
    assert policy.trickle.counter == counter  # robot 1 cannot suppress a fire robot 3 needs
    assert policy.last_differ_tick == differ_tick  # no drain
    assert policy.hot == []  # the hot list only orders answers: any agreement unhots
    node.receive([], [(root, 0, mine_root)], sender_id=3)  # robot 3 agrees
    assert policy.trickle.counter == counter + 1
    assert policy.last_differ_tick == (node.grid.tick - policy.trickle.imax_ticks) & 0xFFFFFFFF
    assert node.grid.tick != differ_tick  # 0839: the drain starts at the next tick
