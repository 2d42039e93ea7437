"""Decision 1018's difference answers (a prototype behind `DigestConfig.difference_answers`).

A merged record carries its sender's current values of the cells it carries; the cells where
ours are higher after the merge are exactly what the sender lacks in that block, and they go
back as one masked record of our current cells, before the whole-block answers.
"""

from __future__ import annotations

import pytest
from netsim_protocol._generated import LIMITS_MAX_RECORDS, PACKET_OVERHEAD_BYTES
from netsim_protocol.cells import FULL_MASK, set_bits
from netsim_protocol.errors import LocalProtocolError
from netsim_protocol.lattice import apply_record, block_record, join_states
from netsim_protocol.node import DigestConfig, Node, NodeConfig
from netsim_protocol.records import TileRecord

from netsim.errors import UsageError
from netsim.scenario import SimConfig, StackConfig, StackDigestConfig


def node(rid: int, on: bool = True, tx: int = 6, ty: int = 3) -> Node:
    return Node(NodeConfig(rid, tx, ty, dissemination="digest",
                           digest=DigestConfig(difference_answers=on)))


def quiet(n: Node) -> Node:
    n.grid.masks.clear()
    n.grid.dirty_since.clear()
    return n


def coarse(t: int, cells: bytes, mask: int = FULL_MASK) -> TileRecord:
    return TileRecord(t, 64 * 30, False, 0, False, mask, bytes(cells[i] for i in set_bits(mask)))


def test_the_cells_the_sender_lacks_go_back_as_one_masked_record_first():
    base = bytes([0x11]) * 64
    mine = bytearray(base)
    for i in (3, 9, 40):
        mine[i] = 0x23  # above 0x11 in both nibbles
    b = node(1)
    apply_record(b.grid, coarse(2, bytes(mine)))
    quiet(b)
    a_cells = bytearray(base)
    a_cells[50] = 0x22  # the sender holds one cell b lacks (the join is 0x22)
    assert b.receive([coarse(2, bytes(a_cells))], [], sender_id=0)
    assert b.policy.diff_masks == {8: (1 << 3) | (1 << 9) | (1 << 40)}
    records, _ = b.tick_content([])
    # First the delta of the cell b just gained (0838), then the difference answer.
    assert [(r.tile_id, r.mask) for r in records[:1]] == [(2, 1 << 50)]
    assert records[1].tile_id == 2 and records[1].mask == (1 << 3) | (1 << 9) | (1 << 40)
    assert records[1].cells == bytes([0x23]) * 3
    assert b.policy.diff_masks == {} and b.policy.diff_answers_sent == 1
    # The sender merges it and holds the join: nothing more to say about that block.
    a = quiet(node(0))
    apply_record(a.grid, coarse(2, bytes(a_cells)))
    a.receive(records[1:2], [], sender_id=1)
    assert a.grid.block(8) == b.grid.block(8)
    assert a.policy.diff_masks == {}


def test_a_masked_record_is_compared_on_its_cells_only_and_masks_or():
    b = node(1)
    apply_record(b.grid, coarse(0, bytes([0x22]) * 64))
    quiet(b)
    b.receive([coarse(0, bytes([0x11]) * 64, mask=0b101)], [])
    b.receive([coarse(0, bytes([0x22]) * 64, mask=0b11)], [])  # equal: adds nothing
    b.receive([coarse(0, bytes([0x11]) * 64, mask=1 << 63)], [])
    assert b.policy.diff_masks == {0: 0b101 | 1 << 63}


def test_off_by_default_and_other_policies_ignore_it():
    assert DigestConfig().difference_answers is False
    b = node(1, on=False)
    apply_record(b.grid, coarse(0, bytes([0x22]) * 64))
    quiet(b)
    b.receive([coarse(0, bytes([0x11]) * 64)], [])
    assert b.policy.diff_masks == {}
    with pytest.raises(LocalProtocolError, match="difference_answers must be a bool"):
        DigestConfig(difference_answers=1)  # type: ignore[arg-type]


def test_a_coarse_record_of_a_stored_tile_is_left_to_the_whole_blocks():
    b = node(1)
    b.grid.refine(0)
    apply_record(b.grid, TileRecord(0, 64 * 30, True, 1, True, FULL_MASK, bytes([0x33]) * 64))
    quiet(b)
    b.receive([coarse(0, bytes([0x01]) * 64)], [])
    assert b.policy.diff_masks == {}
    b.receive([TileRecord(0, 64 * 30, True, 1, True, 1, bytes([0x01]))], [])
    assert b.policy.diff_masks == {1: 1}  # block 4 * 0 + 1, cell 0


def test_forged_records_cost_at_most_the_frame_and_one_entry_per_block():
    b = node(1, tx=20, ty=15)
    for t in range(300):
        apply_record(b.grid, coarse(t, bytes([0x3f]) * 64))
    quiet(b)
    forged = [coarse(t, bytes([0x01]) * 64) for t in range(LIMITS_MAX_RECORDS)]
    for _ in range(20):
        b.receive(forged, [])
        assert len(b.policy.diff_masks) <= 4 * b.grid.n_tiles
        records, entries = b.tick_content([])
        used = sum(r.wire_size for r in records) + (1 + 7 * len(entries) if entries else 0)
        assert used <= b.config.budget_bytes - PACKET_OVERHEAD_BYTES
        assert len(records) <= LIMITS_MAX_RECORDS
    assert len(b.policy.diff_masks) <= LIMITS_MAX_RECORDS


def test_two_nodes_reach_the_join_with_difference_answers():
    """b holds a few cells more than a in tile 0: a's whole block earns a masked answer."""
    a, b = node(0), node(1)
    more = bytearray([0x11]) * 64
    more[3] = more[9] = 0x23
    apply_record(a.grid, coarse(0, bytes([0x11]) * 64))
    apply_record(a.grid, coarse(5, bytes([0x21]) * 64))
    apply_record(b.grid, coarse(0, bytes(more)))
    quiet(a), quiet(b)
    target = join_states(a.grid, b.grid)
    masked = []
    for _ in range(400):
        fa, fb = a.tick_content([]), b.tick_content([])
        masked += [r for r in fb[0] if r.tile_id == 0 and r.mask != FULL_MASK]
        b.receive(*fa, sender_id=0)
        a.receive(*fb, sender_id=1)
        if a.grid == target and b.grid == target:
            break
    assert a.grid == target and b.grid == target
    assert b.policy.diff_answers_sent >= 1
    assert masked and masked[0].mask == (1 << 3) | (1 << 9) and masked[0].wire_size < 14
    assert block_record(a.grid, 0, FULL_MASK).cells == bytes(more)


def test_the_scenario_field_and_its_firmware_refusal():
    assert StackDigestConfig(difference_answers=True).protocol().difference_answers
    with pytest.raises(UsageError, match="difference_answers"):
        SimConfig(stack=StackConfig(impl="firmware"),
                  stack_digest=StackDigestConfig(difference_answers=True))
