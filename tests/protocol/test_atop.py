"""ATOP-Raycast exactly as docs/design-brief.md, the baselines, and the refinement trigger."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from netsim_protocol.atop import Beam, edge_cells, line, raycast, refinement_trigger
from netsim_protocol.cells import fine_index
from netsim_protocol.errors import LocalProtocolError
from netsim_protocol.grid import Grid
from netsim_protocol.mappers import (
    LOGODDS_MAX,
    LOGODDS_MIN,
    AtopMapper,
    BresenhamMapper,
    LogOddsMap,
    LogOddsMapper,
    make_mapper,
)
from test_lattice_laws import beams as beam_lists
from test_lattice_laws import grid_states


def cells(g: Grid) -> dict[tuple[int, int], int]:
    """Non-bottom coarse cells {(cx, cy): byte}."""
    out = {}
    for cy in range(g.height_cells):
        for cx in range(g.width_cells):
            v = g.coarse_cell(cx, cy)
            if v:
                out[(cx, cy)] = v
    return out


def test_line_exact_form():
    assert list(line(0, 0, 3, 1)) == [(0, 0), (1, 0), (2, 1), (3, 1)]
    assert list(line(3, 1, 0, 0)) == [(3, 1), (2, 1), (1, 0), (0, 0)]  # not the reverse
    assert list(line(0, 0, 0, 0)) == [(0, 0)]
    assert list(line(0, 0, -2, -2)) == [(0, 0), (-1, -1), (-2, -2)]
    assert list(line(0, 0, 1, 3)) == [(0, 0), (0, 1), (1, 2), (1, 3)]


@settings(max_examples=300)
@given(st.integers(-50, 50), st.integers(-50, 50), st.integers(-50, 50), st.integers(-50, 50))
def test_line_properties(x0, y0, x1, y1):
    pts = list(line(x0, y0, x1, y1))
    assert pts[0] == (x0, y0) and pts[-1] == (x1, y1)
    assert len(pts) == max(abs(x1 - x0), abs(y1 - y0)) + 1
    assert len(set(pts)) == len(pts)
    for (ax, ay), (bx, by) in zip(pts, pts[1:], strict=False):
        assert max(abs(bx - ax), abs(by - ay)) == 1


def test_beam_validation():
    with pytest.raises(LocalProtocolError, match="Beam.x1 must be an int"):
        Beam(0, 0, 1.5, 0, True)  # type: ignore[arg-type]
    with pytest.raises(LocalProtocolError, match="Beam.hit must be a bool"):
        Beam(0, 0, 1, 0, 1)  # type: ignore[arg-type]
    with pytest.raises(LocalProtocolError, match="-32768..32767"):
        Beam(0, 0, 40000, 0, True)


def test_hit_beam_carves_then_diffuses_the_endpoint():
    g = Grid(2, 2)
    touched = raycast(g, [Beam(1, 1, 9, 1, True)])  # coarse (0,0) -> (4,0)
    assert touched == {0}
    # Lobes beside and behind the endpoint only: (3, 0) and (3, 1) are on the sensor's side
    # (offset . direction < 0) and stay as the carve left them.
    want = {(0, 0): 0x01, (1, 0): 0x01, (2, 0): 0x01, (3, 0): 0x01, (4, 0): 0x20,
            (5, 0): 0x10, (4, 1): 0x10, (5, 1): 0x10}
    assert cells(g) == want


def test_a_diagonal_beam_lobes_only_ahead_and_beside():
    g = Grid(2, 2)
    raycast(g, [Beam(1, 1, 9, 9, True)])  # coarse (0,0) -> (4,4), direction (+8, +8)
    lobes = {xy for xy, v in cells(g).items() if v >> 4 == 1}
    # offset . (1, 1) >= 0: (5,5), (5,4), (4,5), and the two beside, (5,3) and (3,5)
    assert lobes == {(5, 5), (5, 4), (4, 5), (5, 3), (3, 5)}


def test_a_saturated_free_cell_takes_no_occupied_evidence():
    g = Grid(1, 1)
    g.set_coarse(0, 4, 0x0F)  # (4, 0): seen free 15 times
    g.set_coarse(0, 5, 0x0E)  # (5, 0): free 14
    raycast(g, [Beam(0, 0, 8, 0, True)])  # endpoint (4, 0), lobe (5, 0)
    assert g.coarse_cell(4, 0) == 0x0F
    assert g.coarse_cell(5, 0) == 0x1E
    # the plain Bresenham baseline has no such rule
    b = Grid(1, 1)
    b.set_coarse(0, 4, 0x0F)
    BresenhamMapper().apply(b, [Beam(0, 0, 8, 0, True)])
    assert b.coarse_cell(4, 0) == 0x1F


def test_max_range_beam_carves_all_and_leaves_no_endpoint():
    g = Grid(2, 2)
    raycast(g, [Beam(1, 1, 9, 1, False)])
    assert cells(g) == {(x, 0): 0x01 for x in range(5)}


def test_cells_off_the_map_are_skipped_never_wrapped():
    g = Grid(1, 1)
    touched = raycast(g, [Beam(-6, 2, 3, 2, True)])  # coarse (-3,1) -> (1,1)
    assert cells(g) == {(0, 1): 0x01, (1, 1): 0x20, (1, 0): 0x10,
                        (2, 0): 0x10, (2, 1): 0x10, (1, 2): 0x10, (2, 2): 0x10}
    assert touched == {0}
    raycast(g, [Beam(40, 40, 50, 50, True)])  # entirely off the map
    assert len(cells(g)) == 7


def test_protection_blocks_free_evidence_on_strong_obstacles():
    g = Grid(1, 1)
    g.set_coarse(0, 2, 0x40)  # (2, 0): occ 4 = protect_occ
    g.set_coarse(0, 1, 0x30)  # (1, 0): occ 3 < protect_occ
    raycast(g, [Beam(0, 0, 8, 0, True)])  # coarse (0,0) -> (4,0) carves 0..3
    assert g.coarse_cell(2, 0) == 0x40
    assert g.coarse_cell(1, 0) == 0x31
    # the plain Bresenham baseline has no protection and no lobes
    b = Grid(1, 1)
    b.set_coarse(0, 2, 0x40)
    BresenhamMapper().apply(b, [Beam(0, 0, 8, 0, True)])
    assert b.coarse_cell(2, 0) == 0x41 and b.coarse_cell(4, 0) == 0x10
    assert b.coarse_cell(5, 0) == 0 and b.coarse_cell(4, 1) == 0


def test_counters_saturate():
    g = Grid(1, 1)
    for _ in range(20):
        raycast(g, [Beam(0, 0, 6, 0, True)])
    assert g.coarse_cell(3, 0) == 0xF0
    assert g.coarse_cell(0, 0) == 0x0F  # carved 20 times; lobes never touch (0,0)
    # (2, 0) is carved and on the sensor's side of the endpoint: no lobe reaches it
    assert g.coarse_cell(2, 0) == 0x0F
    assert g.coarse_cell(4, 0) == 0xF0  # behind the endpoint: lobes only


def test_fine_endpoint_and_lobe_dedup_across_a_tile_edge():
    g = Grid(2, 1, refine_slots=1)
    g.refine(0)
    # endpoint fine (15, 5): last fine column of tile 0; lobes at fx=16 fall in coarse tile 1
    raycast(g, [Beam(1, 5, 15, 5, True)])
    fine = g.fine[0]
    assert fine[fine_index(15, 5)] >> 4 == 2
    assert fine[fine_index(14, 4)] >> 4 == 0  # on the sensor's side: no lobe
    assert fine[fine_index(15, 4)] >> 4 == 1 and fine[fine_index(15, 6)] >> 4 == 1
    # fine lobes (16, 4), (16, 5), (16, 6) map to coarse (8, 2) and (8, 3): once each
    assert g.coarse_cell(8, 2) == 0x10 and g.coarse_cell(8, 3) == 0x10
    # carving is per coarse cell, applied to its four fine cells
    assert fine[fine_index(0, 4)] == 0x01 and fine[fine_index(1, 5)] == 0x01


def test_coarse_endpoint_lobe_into_a_stored_tile_hits_four_fine_cells():
    g = Grid(2, 1, refine_slots=1)
    g.refine(1)  # tile 1 stored fine, tile 0 coarse
    raycast(g, [Beam(1, 4, 15, 4, True)])  # coarse endpoint (7, 2), lobes reach cx = 8
    assert g.coarse_cell(7, 2) == 0x20
    fine = g.fine[1]
    for cy in (1, 2, 3):  # coarse (8, cy) is fine (16..17, 2cy..2cy+1): local x 0..1
        for fy in (2 * cy, 2 * cy + 1):
            assert fine[fine_index(0, fy)] == 0x10 and fine[fine_index(1, fy)] == 0x10
    assert fine[fine_index(2, 4)] == 0


def test_beams_apply_in_order():
    a, b = Grid(1, 1), Grid(1, 1)
    first = Beam(0, 0, 8, 0, True)  # hits (4, 0)
    second = Beam(0, 0, 12, 0, False)  # carves through (4, 0)
    raycast(a, [first, second])
    raycast(b, [second, first])
    assert a.coarse_cell(4, 0) == 0x21 and b.coarse_cell(4, 0) == 0x21
    assert a.coarse_cell(5, 0) == 0x11 and b.coarse_cell(5, 0) == 0x11
    for _ in range(3):
        raycast(a, [first])
        raycast(b, [first])
    raycast(a, [second])  # occ 8 now: protected
    assert a.coarse_cell(4, 0) == 0x81


def wall_beams(x_fine: int) -> list[Beam]:
    """Beams from the left hitting a vertical wall at fine column x_fine, rows 1..13."""
    return [Beam(1, y, x_fine, y, True) for y in range(1, 15)]


def test_edge_cells_and_refinement_after_persistent_edges():
    g = Grid(2, 1, refine_slots=2)
    m = AtopMapper()
    m.apply(g, wall_beams(9))
    assert edge_cells(g, 0) >= 6
    assert m.persist == {0: 1} and g.refined == []
    m.apply(g, [])  # untouched tick: persist unchanged
    assert m.persist == {0: 1}
    m.apply(g, wall_beams(9))
    assert g.refined == []
    m.apply(g, wall_beams(9))
    assert g.refined == [0] and g.stored[0]


def test_persist_resets_on_a_touched_tick_without_edges():
    g = Grid(2, 1)
    persist: dict[int, int] = {}
    raycast(g, wall_beams(9))
    refinement_trigger(g, {0}, persist)
    h = Grid(2, 1)
    raycast(h, [Beam(1, 1, 3, 1, False)])
    refinement_trigger(h, {0}, persist)  # touched, not edgy
    assert persist == {}


def test_logodds_octomap_defaults():
    s = LogOddsMap(1, 1)
    mapper = LogOddsMapper()
    touched = mapper.apply(s, [Beam(0, 0, 8, 0, True)])
    assert touched == {0}
    assert s.logodds[0, 4] == np.float32(0.85)
    assert s.logodds[0, 0] == np.float32(-0.4)
    assert s.logodds[0, 5] == 0 and not s.seen[0, 5]
    for _ in range(10):
        mapper.apply(s, [Beam(0, 0, 8, 0, True), Beam(0, 2, 10, 2, False)])
    assert s.logodds[0, 4] == LOGODDS_MAX and s.logodds[1, 4] == LOGODDS_MIN
    assert s.logodds.dtype == np.float32
    c = s.classify()
    assert c[0, 4] == 1 and c[0, 2] == -1 and c[5, 5] == 0
    # one miss on a cell at +0.85 leaves it occupied (0.45 > 0); three clear it
    t = LogOddsMap(1, 1)
    mapper.apply(t, [Beam(0, 0, 8, 0, True)])
    mapper.apply(t, [Beam(0, 0, 12, 0, False)])
    assert t.classify()[0, 4] == 1
    mapper.apply(t, [Beam(0, 0, 12, 0, False)] * 2)
    assert t.classify()[0, 4] == -1


def test_make_mapper():
    assert make_mapper("atop").name == "atop"
    assert isinstance(make_mapper("logodds").new_state(1, 1, 0), LogOddsMap)
    with pytest.raises(LocalProtocolError, match="mapper must be one of"):
        make_mapper("octomap")


# ---- an independent, slow transcription of the brief, to hold the fast raycast to it ---------
def reference_raycast(g: Grid, bs: list[Beam], lobes: bool = True, protect: bool = True,
                      core: int = 2, lobe: int = 1) -> None:
    w, h = g.width_cells, g.height_cells

    def stored_at(cx: int, cy: int) -> bool:
        return bool(g.stored[(cy // 8) * g.tiles_x + cx // 8])

    def get(kind: str, x: int, y: int) -> int:
        if kind == "c":
            return g.coarse_cell(x, y)
        t = (y // 16) * g.tiles_x + x // 16
        return g.fine[t][fine_index(x % 16, y % 16)]

    def put(kind: str, x: int, y: int, v: int) -> None:
        if kind == "c":
            t = (y // 8) * g.tiles_x + x // 8
            g.set_coarse(t, (y % 8) * 8 + x % 8, v)
        else:
            t = (y // 16) * g.tiles_x + x // 16
            g.set_fine(t, fine_index(x % 16, y % 16), v)

    def add(kind: str, x: int, y: int, occ: int = 0, free: int = 0) -> None:
        v = get(kind, x, y)
        if protect and (v & 15) == 15:
            occ = 0  # ATOP: a saturated free counter takes no occupied evidence
        put(kind, x, y, (min(15, (v >> 4) + occ) << 4) | min(15, (v & 15) + free))

    def ahead(dx: int, dy: int, b: Beam) -> bool:
        return dx * (b.x1 - b.x0) + dy * (b.y1 - b.y0) >= 0

    for b in bs:
        pts = list(line(b.x0 // 2, b.y0 // 2, b.x1 // 2, b.y1 // 2))
        carve = pts[:-1] if b.hit else pts
        for cx, cy in carve:
            if not (0 <= cx < w and 0 <= cy < h):
                continue
            targets = ([("f", 2 * cx + dx, 2 * cy + dy) for dy in (0, 1) for dx in (0, 1)]
                       if stored_at(cx, cy) else [("c", cx, cy)])
            for kind, x, y in targets:
                if not protect or (get(kind, x, y) >> 4) < 4:
                    add(kind, x, y, free=1)
        if not b.hit:
            continue
        amounts: dict[tuple[str, int, int], int] = {}
        ex, ey = b.x1 // 2, b.y1 // 2
        if 0 <= ex < w and 0 <= ey < h and stored_at(ex, ey):
            amounts[("f", b.x1, b.y1)] = core
            for dy in (-1, 0, 1):
                for dx in (-1, 0, 1):
                    fx, fy = b.x1 + dx, b.y1 + dy
                    if ((dx or dy) and lobes and ahead(dx, dy, b)
                            and 0 <= fx < 2 * w and 0 <= fy < 2 * h):
                        key = ("f", fx, fy) if stored_at(fx // 2, fy // 2) else (
                            "c", fx // 2, fy // 2)
                        amounts.setdefault(key, lobe)
        else:
            if 0 <= ex < w and 0 <= ey < h:
                amounts[("c", ex, ey)] = core
            for dy in (-1, 0, 1):
                for dx in (-1, 0, 1):
                    cx, cy = ex + dx, ey + dy
                    if (dx or dy) and lobes and ahead(dx, dy, b) and 0 <= cx < w and 0 <= cy < h:
                        if stored_at(cx, cy):
                            for fy in (2 * cy, 2 * cy + 1):
                                for fx in (2 * cx, 2 * cx + 1):
                                    amounts.setdefault(("f", fx, fy), lobe)
                        else:
                            amounts.setdefault(("c", cx, cy), lobe)
        for (kind, x, y), amount in amounts.items():
            add(kind, x, y, occ=amount)


@settings(max_examples=300)
@given(st.data())
def test_fast_raycast_matches_the_transcribed_brief(data):
    g = data.draw(grid_states(data.draw(st.sampled_from([1, 2]))))
    bs = data.draw(beam_lists(12))
    plain = data.draw(st.booleans())
    fast, slow = g.copy(), g.copy()
    if plain:
        raycast(fast, bs, lobes=False, protect=False, core_occ=1)
        reference_raycast(slow, bs, lobes=False, protect=False, core=1)
    else:
        raycast(fast, bs)
        reference_raycast(slow, bs)
    assert fast == slow
    assert fast.ranks == slow.ranks
    assert fast.masks == slow.masks


def test_thin_pole_survives_grazing_rays_only_with_atop():
    # A 1-cell pole at coarse (10, 4): 3 beams end on it, then 10 noisy beams pass through it
    # (their endpoint lands beyond it). ATOP's protection keeps it; the baselines erode it.
    hits = [Beam(2 * 2, 2 * 4, 2 * 10, 2 * 4, True)] * 3
    grazes = [Beam(2 * 2, 2 * 4, 2 * 14, 2 * 4, True)] * 10
    atop, plain = Grid(2, 1), Grid(2, 1)
    AtopMapper().apply(atop, hits + grazes)
    BresenhamMapper().apply(plain, hits + grazes)
    lo = LogOddsMap(2, 1)
    LogOddsMapper().apply(lo, hits + grazes)
    assert atop.classify()[4, 10] == 1
    assert atop.coarse_cell(10, 4) >> 4 == 6 and atop.coarse_cell(10, 4) & 15 == 0
    assert plain.classify()[4, 10] == -1  # occ 3, free 10
    assert lo.classify()[4, 10] == -1  # 3 * 0.85 - 10 * 0.4 < 0
