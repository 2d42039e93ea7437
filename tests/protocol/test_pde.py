"""PDE: record selection, encoding choice, ordering, budget, refresh rotation, versions."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from netsim_protocol.cells import FULL_MASK
from netsim_protocol.codec import decode_packet, encode_packet
from netsim_protocol.errors import LocalProtocolError
from netsim_protocol.grid import Grid
from netsim_protocol.lattice import apply_record
from netsim_protocol.mappers import AtopMapper
from netsim_protocol.pde import PacketBuilder, delta_record, dirty_order, next_refresh_key
from netsim_protocol.records import Pose
from test_lattice_laws import beams, grid_states

POSE = Pose(1, 2, 3)
NO_REFRESH = 1 << 16


def test_builder_validation():
    with pytest.raises(LocalProtocolError, match="budget_bytes must be in 82..1470"):
        PacketBuilder(0, budget_bytes=80)
    with pytest.raises(LocalProtocolError, match="sender_id must be an int in 0..65534"):
        PacketBuilder(65535)
    with pytest.raises(LocalProtocolError, match="refresh_every_ticks must be >= 1"):
        PacketBuilder(0, refresh_every_ticks=0)


def test_dirty_order_is_since_then_tile_then_quadrant():
    g = Grid(3, 1, refine_slots=1)
    g.tick = 5
    g.set_coarse(2, 0, 0x01)
    g.set_coarse(1, 0, 0x01)
    g.tick = 3  # not realistic (ticks only grow) but dirty_since is what counts
    g.tick = 6
    g.set_coarse(0, 0, 0x01)
    g.set_coarse(2, 1, 0x01)  # already dirty since 5
    assert dirty_order(g) == [4, 8, 0]
    g.refine(1)  # new blocks of tile 1 are dirty since 6 now
    assert dirty_order(g) == [8, 0, 4, 5, 6, 7]


def test_rle_over_changed_cells_or_full_with_tie_to_full():
    g = Grid(1, 1, refine_slots=0)
    g.masks[0] = 0b1  # one changed cell of a bottom block: RLE = 5 + 1 + 2 + 1 = 9 bytes
    g.dirty_since[0] = 0
    r = delta_record(g, 0)
    assert r.mask == 1 and r._wire_size == 9
    # two runs, four cells: RLE 5 + 1 + 4 + 4 = 14 = MAJ with no exceptions: tie -> full
    g.masks[0] = 0b11011
    r = delta_record(g, 0)
    assert r.mask == FULL_MASK and r._wire_size == 14
    g.masks[0] = 0b1111  # one run of four: 12 < 14 -> RLE
    assert delta_record(g, 0).mask == 0b1111
    # a block of many distinct values: FULL 69 beats RLE of 40 scattered cells
    for i in range(64):
        g.set_coarse(0, i, i)
    g.masks[0] = 0x5555_5555_5555_0000
    r = delta_record(g, 0)
    assert r.mask == FULL_MASK and r._wire_size == 69


def test_packing_stops_at_the_first_record_that_does_not_fit():
    g = Grid(3, 1, refine_slots=0)
    g.tick = 0
    g.set_coarse(1, 0, 0x01)  # tile 1: a 9-byte RLE record, oldest
    g.tick = 1
    for i in range(64):  # tile 0: 64 distinct values, only a FULL record (69 bytes)
        g.set_coarse(0, i, (i * 5) % 251 + 1)
    g.tick = 2
    g.set_coarse(2, 0, 0x01)  # tile 2: 9 bytes, youngest
    pde = PacketBuilder(0, budget_bytes=82, refresh_every_ticks=NO_REFRESH)
    p = pde.build(g, 3, POSE)
    # 69 budget bytes after header + CRC: tile 1 (9) fits, tile 0 (69) does not -> stop,
    # although tile 2 (9) would still fit.
    assert [r.tile_id for r in p.records] == [1]
    assert dirty_order(g) == [0, 8]
    p = pde.build(g, 4, POSE)
    assert [r.tile_id for r in p.records] == [0]  # 13 + 69 = 82: exactly the budget
    assert len(encode_packet(p)) == 82
    p = pde.build(g, 5, POSE)
    assert [r.tile_id for r in p.records] == [2] and g.masks == {}


def test_refresh_rotates_over_nonbottom_blocks_and_clears_their_masks():
    g = Grid(4, 1, refine_slots=1)
    g.set_coarse(1, 0, 0x01)
    g.set_coarse(3, 0, 0x10)
    g.refine(3)  # stored: four quadrant blocks 12..15
    assert next_refresh_key(g, -1) == 4
    assert next_refresh_key(g, 4) == 12
    assert next_refresh_key(g, 12) == 13 and next_refresh_key(g, 15) == 4
    pde = PacketBuilder(0, budget_bytes=82, refresh_every_ticks=2)
    sent = []
    for k in range(12):
        p = pde.build(g, k, POSE)
        if k % 2:
            assert all(r.mask != FULL_MASK or g.rank(r.tile_id) == r.version
                       for r in p.records)
        else:
            first = p.records[0]
            assert first.mask == FULL_MASK and first.version == g.rank(first.tile_id)
            sent.append(first.tile_id * 4 + first.quadrant)
    assert sent == [4, 12, 13, 14, 15, 4]
    assert g.masks == {}
    assert Grid(2, 1).ranks == [0, 0] and next_refresh_key(Grid(2, 1), -1) is None


def test_seq_counts_packets_and_wraps():
    pde = PacketBuilder(7)
    pde.seq = 0xFFFE
    g = Grid(1, 1)
    seqs = [pde.build(g, k, POSE).seq for k in range(3)]
    assert seqs == [0xFFFE, 0xFFFF, 0]


@settings(max_examples=200)
@given(grid_states(1), beams(), st.sampled_from([82, 110, 250]), st.integers(1, 4))
def test_frames_fit_the_budget_and_carry_rank_versions(g, bs, budget, refresh):
    g = g.copy()
    AtopMapper().apply(g, bs)
    pde = PacketBuilder(3, budget_bytes=budget, refresh_every_ticks=refresh)
    mirror = Grid(g.tiles_x, g.tiles_y, g.refine_slots)
    for k in range(30):
        frame = encode_packet(pde.build(g, k, POSE))
        assert len(frame) <= budget
        p = decode_packet(frame)
        for r in p.records:
            assert r.version == g.rank(r.tile_id)
            assert r.refined == bool(g.in_r[r.tile_id])
            assert r.fine == bool(g.stored[r.tile_id])
            apply_record(mirror, r)
        if not g.masks and k >= 8 * refresh * g.n_tiles:
            break
    assert not g.masks
