"""The hash tree of decision 0810: the formulas by hand, and the cache against a rehash."""

from __future__ import annotations

import zlib

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from netsim_protocol.cells import FULL_MASK
from netsim_protocol.digest_tree import (
    DigestTree,
    inner_hash,
    level_sizes,
    root_level,
    tile_hash,
    tree_hashes,
)
from netsim_protocol.grid import Grid
from netsim_protocol.lattice import apply_record, block_mean
from netsim_protocol.records import TileRecord


def test_crc_is_iso_hdlc():
    assert zlib.crc32(b"123456789") == 0xCBF43926


@pytest.mark.parametrize(("n", "root", "sizes"), [
    (1, 1, [1, 1]), (16, 1, [16, 1]), (17, 2, [17, 2, 1]), (256, 2, [256, 16, 1]),
    (257, 3, [257, 17, 2, 1]), (65535, 4, [65535, 4096, 256, 16, 1]),
])
def test_levels(n, root, sizes):
    assert root_level(n) == root
    assert level_sizes(n) == sizes


def test_tile_hash_by_hand():
    g = Grid(2, 1, refine_slots=1)
    assert tile_hash(g, 0) == 0  # bottom
    cells = bytes(range(64))
    g = Grid.from_cells(2, 1, 1, [], {0: cells})
    assert tile_hash(g, 0) == (zlib.crc32(b"\x00" + cells) or 1)
    g.refine(1)  # stored fine: flag in_R | stored << 1 = 3, then the four quadrants
    assert g.stored[1]
    assert tile_hash(g, 1) == (zlib.crc32(b"\x03" + bytes(g.fine[1])) or 1)
    g2 = Grid.from_cells(3, 1, 0, [2], {2: bytes([0x11] * 64)})
    assert not g2.stored[2]
    assert tile_hash(g2, 2) == (zlib.crc32(b"\x01" + bytes([0x11] * 64)) or 1)


def test_inner_hash_by_hand():
    assert inner_hash([0] * 16) == 0
    assert inner_hash([0, 0]) == 0
    kids = [5, 0, 7]
    want = zlib.crc32(b"".join(k.to_bytes(4, "little") for k in kids + [0] * 13))
    assert inner_hash(kids) == (want or 1)


def test_equal_states_equal_roots_and_a_difference_shows():
    a = Grid.from_cells(17, 1, 1, [3], {0: bytes([0x10] * 64)})
    b = Grid.from_cells(17, 1, 1, [3], {0: bytes([0x10] * 64)})
    ta, tb = DigestTree(a), DigestTree(b)
    assert ta.root == 2 and ta.root_hash() == tb.root_hash() != 0
    apply_record(b, TileRecord(16, 1, False, 0, False, 1, b"\x01"))
    tb.refresh()
    assert ta.root_hash() != tb.root_hash()
    assert ta.hash(1, 0) == tb.hash(1, 0) and ta.hash(1, 1) != tb.hash(1, 1)


cell = st.integers(0, 255)
record = st.builds(
    lambda t, fine, q, cells: TileRecord(t, 7681, fine, q if fine else 0, fine, FULL_MASK,
                                         bytes(cells)),
    st.integers(0, 39), st.booleans(), st.integers(0, 3),
    st.lists(st.integers(0, 255), min_size=64, max_size=64))
op = st.one_of(st.tuples(st.just("rec"), record), st.tuples(st.just("refine"),
                                                           st.integers(0, 39)))


@settings(max_examples=80)
@given(st.lists(op, max_size=25), st.booleans(), st.integers(0, 3))
def test_cache_equals_a_rehash(ops, mean, slots):
    g = Grid(8, 5, refine_slots=slots)
    tree = DigestTree(g)
    for kind, arg in ops:
        if kind == "rec":
            if mean:
                apply_record(g, arg, block_mean)
                tree.invalidate([arg.tile_id])  # the mean may lower counters
            else:
                apply_record(g, arg)
        else:
            g.refine(arg)
        tree.refresh()
        assert tree.hashes == tree_hashes(g)


@settings(max_examples=40)
@given(st.lists(op, min_size=1, max_size=20), st.integers(0, 3))
def test_a_second_tree_on_the_grid_and_unmarked_writes_stay_exact(ops, slots):
    # Decision 0996: refresh looks first at the tiles `Grid.take_marked()` hands over. A second
    # tree on the same grid drains that set before the first tree sees it, and a write that
    # bypasses `mark` (cells written in place, then `recount`) never enters it: both must
    # still give the hashes of a rehash, through the refresh's whole-grid fallbacks.
    g = Grid(8, 5, refine_slots=slots)
    first, second = DigestTree(g), DigestTree(g)
    for i, (kind, arg) in enumerate(ops):
        if kind == "rec":
            apply_record(g, arg)
        else:
            g.refine(arg)
        if i % 3 == 0:  # unmarked: a coarse byte raised in place, then the sums recounted
            t = (7 * i) % g.n_tiles
            if not g.stored[t]:
                g.coarse[t * 64 + i % 64] |= 0x01
                g.recount(t)
        second.refresh()  # drains the marked tiles first
        first.refresh()
        assert first.hashes == second.hashes == tree_hashes(g)
    assert not g.take_marked()  # drained, and nothing was marked since
