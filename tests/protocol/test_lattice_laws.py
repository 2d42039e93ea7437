"""The SCC lattice laws, on blocks and on whole maps WITH refinement and stored-set eviction.

States are drawn on a 2 x 2 tile map with refine_slots 1 or 2, so R often holds more tiles
than there are slots and joins evict. Cell values are biased towards the hard cases: bottom,
saturated nibbles, and values equal in rank but different in content (0x10 vs 0x01).
The strategies here are imported by the other protocol test modules.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from netsim_protocol.atop import Beam
from netsim_protocol.cells import FINE_OF_COARSE, down, up
from netsim_protocol.grid import Grid
from netsim_protocol.lattice import (
    apply_record,
    block_join,
    join_states,
    leq,
)
from netsim_protocol.mappers import AtopMapper, BresenhamMapper
from netsim_protocol.pde import PacketBuilder
from netsim_protocol.records import Pose, TileRecord, cells_rank

LAWS = settings(max_examples=1000)
TILES_X, TILES_Y = 2, 2
N_TILES = TILES_X * TILES_Y
SMALL = bytes([0x00, 0x00, 0x00, 0x01, 0x10, 0x11, 0x0F, 0xF0, 0xFF, 0x21, 0x12, 0x40, 0x04,
               0x22, 0x2F, 0xF2])
# bytes < 128 map onto the hard values, the rest stay arbitrary; shrinking goes to 0x00.
BIAS = bytes(SMALL[b % len(SMALL)] if b < 128 else b for b in range(256))
FULL = (1 << 64) - 1
POSE = Pose(0, 0, 0)


def biased_bytes(n: int) -> st.SearchStrategy[bytes]:
    return st.one_of(st.just(bytes(n)), st.binary(min_size=n, max_size=n).map(
        lambda b: b.translate(BIAS)))


def build_grid(slots: int, refined: list[int], cells: list[bytes]) -> Grid:
    """A grid with R = refined and tile t's cells from cells[t] (256 bytes, used as needed)."""
    stored = set(sorted(set(refined))[:slots])
    return Grid.from_cells(TILES_X, TILES_Y, slots, refined, {
        t: cells[t] if t in stored else cells[t][:64] for t in range(N_TILES)})


# Built once: constructing strategies per draw costs more than drawing from them.
BYTES64 = biased_bytes(64)
BYTES256 = biased_bytes(256)
REFINED = st.lists(st.integers(0, N_TILES - 1), max_size=N_TILES, unique=True)
MASKS = st.one_of(st.just(FULL), st.integers(1, FULL))


@st.composite
def grid_states(draw, slots: int) -> Grid:
    refined = draw(REFINED)
    cells = [draw(BYTES256) for _ in range(N_TILES)]
    return build_grid(slots, refined, cells)


@st.composite
def states(draw, n: int) -> tuple[Grid, ...]:
    slots = draw(st.sampled_from([1, 2]))
    return tuple(draw(grid_states(slots)) for _ in range(n))


@st.composite
def records(draw, n_tiles: int = N_TILES) -> TileRecord:
    tile = draw(st.integers(0, n_tiles - 1))
    fine = draw(st.booleans())
    refined = fine or draw(st.booleans())
    quadrant = draw(st.integers(0, 3)) if fine else 0
    mask = draw(MASKS)
    block = draw(BYTES64)
    cells = bytes(block[i] for i in range(64) if mask >> i & 1)
    rank = cells_rank(cells)
    version = draw(st.integers(rank, 7681))
    return TileRecord(tile, version, fine, quadrant, refined, mask, cells)


@st.composite
def beams(draw, max_beams: int = 8) -> list[Beam]:
    # Fine units on a 2 x 2 tile map are 0..31; let beams start and end a little off it.
    coord = st.integers(-4, 35)
    return draw(st.lists(st.builds(Beam, coord, coord, coord, coord, st.booleans()),
                         max_size=max_beams))


def reference_join(*grids: Grid) -> Grid:
    """An independent join: numpy nibble max over lifted fine arrays, then the stored rule."""
    g0 = grids[0]
    r = sorted(set().union(*(set(g.refined) for g in grids)))
    stored = set(r[:g0.refine_slots])
    cells = {}
    for t in range(g0.n_tiles):
        lifts = np.array([np.frombuffer(g.lifted(t), dtype=np.uint8) for g in grids])
        fine = bytes((((lifts >> 4).max(axis=0) << 4) | (lifts & 15).max(axis=0))
                     .astype(np.uint8))
        cells[t] = fine if t in stored else bytes(down(fine))
    return Grid.from_cells(g0.tiles_x, g0.tiles_y, g0.refine_slots, r, cells)


def element(record: TileRecord, like: Grid) -> Grid:
    """The state a record stands for: bottom with the record applied."""
    g = Grid(like.tiles_x, like.tiles_y, like.refine_slots)
    apply_record(g, record)
    return g


def drain(grid: Grid, sender: int = 0) -> list[TileRecord]:
    """Pack every pending change into records (big budget, no refresh)."""
    pde = PacketBuilder(sender, budget_bytes=1470, refresh_every_ticks=1 << 16)
    out: list[TileRecord] = []
    tick = 1
    while grid.masks:
        out.extend(pde.build(grid, tick, POSE).records)
        tick += 1
    return out


# ---- blocks ---------------------------------------------------------------------------------
block = st.binary(min_size=64, max_size=64).map(lambda b: b.translate(BIAS))


def block_leq(a: bytes, b: bytes) -> bool:
    return all((x >> 4) <= (y >> 4) and (x & 15) <= (y & 15) for x, y in zip(a, b, strict=True))


@LAWS
@given(block, block, block)
def test_block_join_laws(a, b, c):
    assert block_join(a, a) == a
    assert block_join(a, b) == block_join(b, a)
    assert block_join(block_join(a, b), c) == block_join(a, block_join(b, c))
    assert block_join(a, bytes(64)) == a
    j = block_join(a, b)
    assert block_leq(a, j) and block_leq(b, j)
    if block_leq(a, c) and block_leq(b, c):
        assert block_leq(j, c)
    u = block_join(j, c)  # an upper bound of a and b that is not built from j alone
    assert block_leq(j, u)


def test_up_down_galois():
    c = bytes(range(0, 256, 4))
    assert down(up(c)) == c
    f = bytes((i * 37) & 0xFF for i in range(256))
    uf = up(down(f))
    assert all((x >> 4) >= (y >> 4) and (x & 15) >= (y & 15) for x, y in zip(uf, f, strict=True))


# ---- whole maps with refinement and eviction ---------------------------------------------------
@LAWS
@given(states(1))
def test_idempotent(s):
    (a,) = s
    assert join_states(a, a) == a


@LAWS
@given(states(2))
def test_commutative(s):
    a, b = s
    assert join_states(a, b) == join_states(b, a)


@LAWS
@given(states(3))
def test_associative(s):
    a, b, c = s
    assert join_states(join_states(a, b), c) == join_states(a, join_states(b, c))


@LAWS
@given(states(1))
def test_bottom_is_identity(s):
    (a,) = s
    bottom = Grid(a.tiles_x, a.tiles_y, a.refine_slots)
    assert join_states(a, bottom) == a
    assert join_states(bottom, a) == a
    assert leq(bottom, a)


@LAWS
@given(states(3))
def test_least_upper_bound(s):
    a, b, d = s
    j = join_states(a, b)
    assert j == reference_join(a, b)
    assert leq(a, j) and leq(b, j)
    # Any upper bound: built independently of join_states from a, b and an arbitrary d.
    u = reference_join(a, b, d)
    assert leq(a, u) and leq(b, u)
    assert leq(j, u)
    if leq(a, d) and leq(b, d):
        assert leq(j, d)


@LAWS
@given(states(2))
def test_order_is_antisymmetric_and_matches_join(s):
    a, b = s
    assert leq(a, b) == (join_states(a, b) == b)
    if leq(a, b) and leq(b, a):
        assert a == b


@LAWS
@given(states(1), beams())
def test_atop_updates_are_inflations(s, bs):
    (a,) = s
    g = a.copy()
    mapper = AtopMapper()
    for _ in range(4):  # several ticks, so the refinement trigger can fire
        mapper.apply(g, bs)
        assert leq(a, g)
    for t in range(g.n_tiles):
        assert g.rank(t) >= a.rank(t)
        assert g.rank(t) == g.rank_from_cells(t)


@LAWS
@given(states(1), beams())
def test_bresenham_updates_are_inflations(s, bs):
    (a,) = s
    g = a.copy()
    BresenhamMapper().apply(g, bs)
    assert leq(a, g)


@LAWS
@given(states(1), records())
def test_apply_record_is_join_with_its_element(s, r):
    (a,) = s
    g = a.copy()
    changed = apply_record(g, r)
    assert g == join_states(a, element(r, a))
    assert changed == (g != a)
    assert leq(a, g)
    if g.refined == a.refined:  # same representation: the mask is exactly the changed cells
        t = r.tile_id
        for key in g.block_keys(t):
            before, after = a.block(key), g.block(key)
            diff = sum(1 << i for i in range(64) if before[i] != after[i])
            assert g.masks.get(key, 0) == diff
        assert all(k >> 2 == t for k in g.masks)
    for t in range(g.n_tiles):
        assert g.rank(t) == g.rank_from_cells(t)
        assert g.rank(t) >= a.rank(t)  # merge never lowers a version


@LAWS
@given(states(2), beams(), st.lists(records(), max_size=3))
def test_joining_the_delta_equals_joining_the_full_state(s, bs, merged):
    base, other = s
    sender = base.copy()
    mapper = AtopMapper()
    for _ in range(4):
        mapper.apply(sender, bs)
    for r in merged:  # changes merged from peers are deltas too (relayed hop by hop)
        apply_record(sender, r)
    delta = drain(sender)
    # Any receiver that already holds the base state (here: base joined with anything).
    receiver = join_states(base, other)
    for r in delta:
        apply_record(receiver, r)
    assert receiver == join_states(join_states(base, other), sender)


# ---- versions are ranks and never wrap -------------------------------------------------------
def test_maximum_rank_is_the_spec_max_and_fits_u16():
    g = Grid(1, 1, refine_slots=1)
    g.refine(0)
    for f in range(256):
        g.set_fine(0, f, 0xFF)
    assert g.rank(0) == 7681 == 256 * 2 * 15 + 1 < 1 << 16
    coarse = Grid(1, 1, refine_slots=0)
    for i in range(64):
        coarse.set_coarse(0, i, 0xFF)
    assert coarse.rank(0) == 1920
    coarse.refine(0)  # in R but not stored: 4 * 1920 + 1
    assert coarse.rank(0) == 7681
    # Saturation: more evidence changes nothing, the rank stays at the maximum.
    apply_record(g, TileRecord(0, 7681, True, 0, True, FULL, bytes([0xFF]) * 64))
    assert g.rank(0) == 7681


def test_eviction_never_lowers_a_rank():
    g = Grid(2, 1, refine_slots=1)
    g.refine(1)
    for f in range(256):
        g.set_fine(1, f, (f * 7) & 0xFF)
    before = g.rank(1)
    g.refine(0)  # 0 < 1 takes the only slot; tile 1 is evicted to down(fine)
    assert not g.stored[1] and g.stored[0]
    assert g.rank(1) >= before
    assert g.rank(1) == 4 * sum((v >> 4) + (v & 15) for v in down(
        bytes((f * 7) & 0xFF for f in range(256)))) + 1
    assert g.coarse[64:128] == down(bytes((f * 7) & 0xFF for f in range(256)))


@LAWS
@given(states(1), st.lists(records(), max_size=6))
def test_ranks_never_decrease_and_stay_in_range(s, rs):
    (g,) = s
    g = g.copy()
    for r in rs:
        before = list(g.ranks)
        apply_record(g, r)
        assert all(x >= y for x, y in zip(g.ranks, before, strict=True))
        assert all(0 <= x <= 7681 for x in g.ranks)


@LAWS
@given(states(2))
def test_stored_coarse_view_is_down_of_fine(s):
    for g in s:
        j = join_states(g, s[0])
        for grid in (g, j):
            for t, fine in grid.fine.items():
                assert bytes(grid.coarse[t * 64:t * 64 + 64]) == down(fine)
                assert grid.stored[t]
            assert sorted(grid.fine) == grid.refined[:grid.refine_slots]


def test_refine_then_join_order_matters_as_documented():
    # A fine record into an unstored tile that becomes stored: fine = up(coarse BEFORE) | rec.
    g = Grid(1, 1, refine_slots=1)
    for i in range(64):
        g.set_coarse(0, i, 0x01)
    rec = TileRecord(0, 2, True, 0, True, 1, bytes([0x20]))  # fine cell (0, 0) only
    apply_record(g, rec)
    fine = g.fine[0]
    assert fine[0] == 0x21
    a, b, c, d = FINE_OF_COARSE[0]
    assert (fine[b], fine[c], fine[d]) == (0x01, 0x01, 0x01)  # not up(down(rec)) = 0x21



def _grid_from_json(case: dict, key: str) -> Grid:
    state = case[key]
    return Grid.from_cells(case["tiles_x"], case["tiles_y"], case["refine_slots"],
                           state["refined"],
                           {int(t): bytes.fromhex(h) for t, h in state["cells"].items()})


def test_tile_merge_cases_replay_and_equal_the_join():
    from netsim_protocol.lattice import tile_merge_cases

    cases = tile_merge_cases()
    assert len({c["name"] for c in cases}) == len(cases) >= 6
    for case in cases:
        a = _grid_from_json(case, "a")
        want = _grid_from_json(case, "join")
        recs = [TileRecord(r["tile_id"], r["version"], r["fine"], r["quadrant"], r["refined"],
                           int(r["mask"], 16), bytes.fromhex(r["cells"]))
                for r in case["records"]]
        g = a.copy()
        joined = a
        for r in recs:
            apply_record(g, r)
            joined = join_states(joined, element(r, a))
        assert g == want == joined, case["name"]
    evict = next(c for c in cases if c["name"] == "refining_a_smaller_id_evicts")
    assert evict["join"]["refined"] == [0, 1] and len(evict["join"]["cells"]["1"]) == 128
