"""The tiled map: sizes, geometry helpers, classification, refinement, masks and rank cache."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from netsim_protocol.cells import (
    CLASS_OF,
    FINE_OF_COARSE,
    FULL_MASK,
    down,
    fine_index,
    up,
)
from netsim_protocol.errors import LocalProtocolError
from netsim_protocol.grid import Grid


@pytest.mark.parametrize("args, match", [
    ((0, 1), "tiles_x must be an int >= 1"),
    ((1, 0), "tiles_y must be an int >= 1"),
    ((1.5, 1), "tiles_x"),
    ((True, 1), "tiles_x"),
    ((300, 300), r"tiles_x \* tiles_y must be <= 65535"),
])
def test_bad_sizes_name_the_argument(args, match):
    with pytest.raises(LocalProtocolError, match=match):
        Grid(*args)


def test_bad_refine_slots():
    with pytest.raises(LocalProtocolError, match="refine_slots must be an int in 0..65535"):
        Grid(1, 1, refine_slots=-1)


def test_largest_map_fits_u16_ids():
    g = Grid(65535, 1, refine_slots=0)
    assert g.n_tiles == 65535 and len(g.coarse) == 65535 * 64


def test_world_to_cell_helpers():
    g = Grid(2, 2)
    assert g.cell_of_m(0.0, 0.0) == (0, 0)
    assert g.cell_of_m(0.039, 0.0201) == (1, 1)
    assert g.cell_of_m(-0.001, 0.0) == (-1, 0)
    assert g.fine_of_m(0.039, 0.0201) == (3, 2)
    assert g.center_m(0, 1) == pytest.approx((0.01, 0.03))
    assert g.in_map(15, 15) and not g.in_map(16, 0) and not g.in_map(0, -1)
    assert g.tile_id(1, 1) == 3


def test_classification_rule_occupied_wins_ties():
    assert CLASS_OF[0x00] == 0
    assert CLASS_OF[0x10] == -1  # occ 1 is below occupied_min_occ: evidence, but free
    assert CLASS_OF[0x20] == 1
    assert CLASS_OF[0x22] == 1  # tie: occupied
    assert CLASS_OF[0x23] == -1
    assert CLASS_OF[0x01] == -1
    assert CLASS_OF[0xFF] == 1


def test_classify_and_value_layout_is_y_then_x():
    g = Grid(2, 1)
    # coarse cell (cx=9, cy=2) lives in tile 1 at (1, 2)
    g.set_coarse(1, 2 * 8 + 1, 0x31)
    g.set_coarse(0, 0, 0x05)
    c = g.classify()
    assert c.shape == (8, 16) and c.dtype == np.int8
    assert c[2, 9] == 1 and c[0, 0] == -1
    assert (c != 0).sum() == 2
    v = g.occupancy_value()
    assert v[2, 9] == 2 and v[0, 0] == -5
    assert g.coarse_cell(9, 2) == 0x31


def test_up_down_and_fine_layout():
    assert fine_index(0, 0) == 0 and fine_index(7, 7) == 63
    assert fine_index(8, 0) == 64 and fine_index(0, 8) == 128 and fine_index(15, 15) == 255
    # coarse cell (cx=4, cy=0) covers fine (8..9, 0..1), all in quadrant 1
    assert FINE_OF_COARSE[4] == (64, 65, 72, 73)
    c = bytes(range(64))
    f = up(c)
    assert down(f) == c
    assert f[fine_index(9, 1)] == c[4]


def test_refinement_stores_the_smallest_ids_and_evicts():
    g = Grid(3, 1, refine_slots=1)
    for i in range(64):
        g.set_coarse(2, i, 0x12)
    g.masks.clear()
    g.dirty_since.clear()
    assert g.refine(2) and g.stored[2]
    assert g.fine[2] == up(bytes([0x12]) * 64)
    assert g.rank(2) == 4 * 64 * 3 + 1
    assert set(g.masks) == {8, 9, 10, 11} and all(m == FULL_MASK for m in g.masks.values())
    assert not g.refine(2)  # grow-only, idempotent
    g.refine(1)  # smaller id takes the slot, 2 is evicted
    assert g.stored[1] and not g.stored[2] and g.in_r[2]
    assert 2 not in g.fine and g.coarse[128:192] == bytes([0x12]) * 64
    assert g.masks[8] == FULL_MASK and 9 not in g.masks  # 2 is one coarse block again
    g.refine(0)
    assert g.refined == [0, 1, 2] and list(g.fine) == [0]
    with pytest.raises(LocalProtocolError, match="tile id must be in 0..2"):
        g.refine(3)


def test_masks_and_dirty_since():
    g = Grid(2, 1)
    g.tick = 7
    g.set_coarse(1, 3, 0x01)
    g.set_coarse(1, 3, 0x01)  # no change, no new bit
    assert g.masks == {4: 1 << 3} and g.dirty_since == {4: 7}
    g.tick = 9
    g.set_coarse(1, 5, 0x01)
    assert g.masks[4] == (1 << 3) | (1 << 5) and g.dirty_since[4] == 7  # went non-0 at 7
    g.clear_mask(4)
    assert g.masks == {} and g.dirty_since == {}
    g.refine(0)
    for key in range(4):
        g.clear_mask(key)
    g.tick = 10
    g.set_fine(0, fine_index(9, 9), 0x20)
    assert g.masks == {3: 1 << (1 * 8 + 1)} and g.dirty_since == {3: 10}


ops = st.lists(st.one_of(
    st.tuples(st.just("refine"), st.integers(0, 3)),
    st.tuples(st.just("cell"), st.integers(0, 3), st.integers(0, 255), st.integers(0, 255)),
), max_size=40)


@settings(max_examples=300)
@given(ops, st.integers(0, 3))
def test_rank_cache_and_views_stay_true(seq, slots):
    g = Grid(2, 2, refine_slots=slots)
    for op in seq:
        if op[0] == "refine":
            g.refine(op[1])
        else:
            _, t, idx, v = op
            if g.stored[t]:
                g.set_fine(t, idx, v)
            else:
                g.set_coarse(t, idx & 63, v)
        for t in range(4):
            assert g.rank(t) == g.rank_from_cells(t)
            if g.stored[t]:
                assert bytes(g.coarse[t * 64:t * 64 + 64]) == down(g.fine[t])
        assert sorted(g.fine) == g.refined[:slots]
        assert list(g.dirty_since) == sorted(g.dirty_since, key=g.dirty_since.__getitem__)


def test_from_cells_checks_its_input():
    g = Grid.from_cells(2, 1, 1, [1], {1: bytes(range(256)), 0: bytes([1]) * 64})
    assert g.stored[1] and g.fine[1] == bytearray(range(256)) and g.masks == {}
    assert g.rank(0) == 64 and g.rank(1) == g.rank_from_cells(1)
    with pytest.raises(LocalProtocolError, match=r"cells\[1\] must hold 256 bytes"):
        Grid.from_cells(2, 1, 1, [1], {1: bytes(64)})
    with pytest.raises(LocalProtocolError, match="refined tile id"):
        Grid.from_cells(2, 1, 1, [5], {})


def test_equality_ignores_bookkeeping_but_not_structure():
    a = Grid(2, 1, 1)
    b = Grid(2, 1, 1)
    a.set_coarse(0, 0, 0x10)
    b.set_coarse(0, 0, 0x10)
    b.masks.clear()
    b.dirty_since.clear()
    assert a == b
    b.refine(1)
    assert a != b
    assert Grid(2, 1, 1) != Grid(1, 2, 1)


@settings(max_examples=100)
@given(st.integers(1, 9), st.integers(1, 9), st.data())
def test_classify_and_coarse_array_equal_the_per_cell_definition(tx, ty, data):
    # The word-transposing copy against cell (cx, cy) read one at a time, on maps that are
    # not square (tiles_x != tiles_y catches a swapped axis).
    g = Grid(tx, ty)
    g.coarse[:] = data.draw(st.binary(min_size=tx * ty * 64, max_size=tx * ty * 64))
    c, a = g.classify(), g.coarse_array()
    assert c.shape == a.shape == (ty * 8, tx * 8)
    assert c.dtype == np.int8 and a.dtype == np.uint8 and c.flags.c_contiguous
    want = [[g.coarse_cell(cx, cy) for cx in range(tx * 8)] for cy in range(ty * 8)]
    assert a.tolist() == want
    assert c.tolist() == [[CLASS_OF[v] for v in row] for row in want]
    c[0, 0] = 7  # a copy: writing it leaves the map alone
    assert g.classify()[0, 0] == CLASS_OF[g.coarse_cell(0, 0)]
