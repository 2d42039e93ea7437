"""The SWAR merge fast path against a per-cell reference, and the decoded-record cache."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st
from netsim_protocol.cells import FINE_OF_COARSE, JOIN, changed_bits, fine_index, swar_join
from netsim_protocol.codec import decode_packet, encode_packet
from netsim_protocol.grid import Grid
from netsim_protocol.lattice import apply_record
from netsim_protocol.records import Packet, Pose, TileRecord

FULL = (1 << 64) - 1
CELL = st.one_of(st.sampled_from([0x00, 0x01, 0x10, 0x21, 0xFF]), st.integers(0, 255))
BLOCK = st.binary(min_size=64, max_size=64)


def _ints(a: bytes, b: bytes) -> tuple[int, int]:
    return int.from_bytes(a, "little"), int.from_bytes(b, "little")


@given(BLOCK, BLOCK)
def test_swar_join_is_the_cellwise_join(a: bytes, b: bytes) -> None:
    x, y = _ints(a, b)
    want = bytes(JOIN[p << 8 | q] for p, q in zip(a, b, strict=True))
    assert swar_join(x, y).to_bytes(64, "little") == want
    diff = sum(1 << i for i in range(64) if a[i] != b[i])
    assert changed_bits(x, y) == diff


@st.composite
def records(draw: st.DrawFn, n_tiles: int) -> TileRecord:
    t = draw(st.integers(0, n_tiles - 1))
    fine = draw(st.booleans())
    refined = fine or draw(st.booleans())
    q = draw(st.integers(0, 3)) if fine else 0
    mask = draw(st.one_of(st.just(FULL), st.integers(1, FULL)))
    cells = bytes(draw(st.lists(CELL, min_size=mask.bit_count(), max_size=mask.bit_count())))
    rank = sum((c >> 4) + (c & 15) for c in cells)
    version = min(7681, rank + draw(st.integers(0, 5)))
    return TileRecord(t, version, fine, q, refined, mask, cells)


def _reference_apply(g: Grid, r: TileRecord) -> bool:
    """The record's join, one cell at a time through set_coarse / set_fine."""
    t = r.tile_id
    changed = False
    if r.refined and not g.in_r[t]:
        g.refine(t)
        changed = True
    idx = [i for i in range(64) if r.mask >> i & 1]
    for k, i in enumerate(idx):
        v = r.cells[k]
        if g.stored[t]:
            targets = [r.quadrant * 64 + i] if r.fine else list(FINE_OF_COARSE[i])
            for f in targets:
                new = JOIN[g.fine[t][f] << 8 | v]
                changed |= new != g.fine[t][f]
                g.set_fine(t, f, new)
        else:
            if r.fine:
                lx, ly = (r.quadrant & 1) * 8 + (i & 7), (r.quadrant >> 1) * 8 + (i >> 3)
                c = (ly >> 1) * 8 + (lx >> 1)
                assert fine_index(lx, ly) == r.quadrant * 64 + i
            else:
                c = i
            old = g.coarse[t * 64 + c]
            new = JOIN[old << 8 | v]
            changed |= new != old
            g.set_coarse(t, c, new)
    return changed


@given(st.integers(0, 3), st.data())
def test_apply_record_matches_the_per_cell_reference(slots: int, data: st.DataObject) -> None:
    fast = Grid(3, 2, slots)
    slow = fast.copy()
    for r in data.draw(st.lists(records(6), min_size=1, max_size=25)):
        assert apply_record(fast, r) == _reference_apply(slow, r)
        assert fast.state() == slow.state()
        assert fast.coarse == slow.coarse
        assert (fast.csum, fast.fsum, fast.ranks) == (slow.csum, slow.fsum, slow.ranks)
        assert fast.masks == slow.masks
        assert set(fast.dirty_since) == set(slow.dirty_since)


def test_a_decoded_record_shared_by_receivers_merges_the_same_into_each() -> None:
    # The merge memoises a record's block planes on first merge; a second receiver with
    # another representation of the tile (stored fine vs coarse) must get its own, correct view.
    rec = TileRecord(0, 64, False, 0, False, FULL, bytes([0x01]) * 64)
    packet = decode_packet(encode_packet(Packet(1, 0, Pose(0, 0, 0), (rec,))))
    shared = packet.records[0]
    coarse, stored = Grid(1, 1, 1), Grid(1, 1, 1)
    stored.refine(0)
    ref_coarse, ref_stored = coarse.copy(), stored.copy()
    for g, ref in ((coarse, ref_coarse), (stored, ref_stored), (coarse, ref_coarse)):
        assert apply_record(g, shared) == _reference_apply(ref, rec)
        assert g.state() == ref.state()
    assert apply_record(stored, shared) is False  # already below: the fast path says so


def test_the_merge_memo_starting_afresh_changes_nothing() -> None:
    # More distinct records than the memo holds: it starts afresh, and a record merged before
    # and after that (into another representation, too) still merges as the reference does.
    from netsim_protocol import lattice

    fast, slow = Grid(2, 1, 1), Grid(2, 1, 1)
    first = TileRecord(1, 64, False, 0, False, FULL, bytes([0x01]) * 64)
    assert apply_record(fast, first) == _reference_apply(slow, first)
    for k in range(lattice._MEMO_RECORDS + 1):
        r = TileRecord(0, 30, False, 0, False, 1 << (k % 64), bytes([k % 16]))
        assert apply_record(fast, r) == _reference_apply(slow, r)
    assert len(lattice._memo) <= lattice._MEMO_RECORDS
    assert fast.state() == slow.state()
    fast.refine(1)
    slow.refine(1)
    bigger = TileRecord(1, 128, False, 0, False, FULL, bytes([0x02]) * 64)
    for r in (first, bigger, first):
        assert apply_record(fast, r) == _reference_apply(slow, r)
        assert fast.state() == slow.state()
