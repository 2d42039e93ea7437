"""The physics step's compiled wall test (netsim._world) against numpy, answer for answer.

`World.step` asks `_wall_overlap` twice a step whether each body (and each body grown by the
contact hysteresis) touches a blocked cell; the disc loop runs in C (`nw_wall_overlap`) when
netsim._world is built (decision 1008). Here both forms answer the same discs: random rasters
(empty to 60 % blocked) of several resolutions and origins, centres on cell lines, corners,
a radius away from one, anywhere and outside the raster, radii on and between cell multiples,
with and without the clearance shortcut.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from netsim.world import world as W
from netsim.world.arena import Arena

pytestmark = pytest.mark.skipif(W._cw_lib is None, reason="netsim._world not built")


@st.composite
def cases(draw: st.DrawFn) -> tuple[Arena, np.ndarray, float, np.ndarray]:
    res = draw(st.sampled_from([0.01, 0.02, 0.005]))
    ny, nx = draw(st.integers(1, 30)), draw(st.integers(1, 30))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    density = draw(st.sampled_from([0.0, 0.02, 0.1, 0.6]))
    occ = rng.random((ny, nx)) < density
    occ[rng.integers(0, ny), rng.integers(0, nx)] = False  # an arena needs one free cell
    origin = draw(st.sampled_from([(0.0, 0.0), (-0.13, 0.07), (0.005, -0.25)]))
    arena = Arena(occ, res, origin)
    radius = draw(st.sampled_from([0.025, 0.03, res, 2.5 * res, 0.0007]))
    n = draw(st.integers(0, 40))
    cx = rng.uniform(-3, nx + 3, n)
    cy = rng.uniform(-3, ny + 3, n)
    kind = rng.integers(0, 4, n)
    # On a cell line or corner; a radius off a cell line (the touch test's boundary); anywhere.
    cx[kind == 0] = np.floor(cx[kind == 0])
    cy[kind <= 1] = np.floor(cy[kind <= 1])
    cx[kind == 2] = np.floor(cx[kind == 2]) + radius / res
    xy = np.column_stack([origin[0] + cx * res, origin[1] + cy * res])
    reach = int(math.ceil(max(radius, 0.03) / res)) + 3
    clearance = W.chebyshev_clearance(arena.blocked(), reach)
    return arena, xy, radius, clearance


@settings(max_examples=300, deadline=None)
@given(cases())
def test_compiled_wall_test_equals_numpy(case: tuple[Arena, np.ndarray, float, np.ndarray]
                                         ) -> None:
    arena, xy, radius, clearance = case
    for clear in (None, clearance):
        want = W._wall_overlap_np(arena, xy, radius, clear)
        got = W._wall_overlap_c(arena, xy, radius, clear)
        assert got.dtype == want.dtype == np.bool_
        assert got.tolist() == want.tolist()


def test_the_world_uses_the_compiled_test() -> None:
    # One blocked cell: a disc touching it and one a cell further than its radius.
    occ = np.zeros((10, 10), dtype=bool)
    occ[5, 5] = True
    arena = Arena(occ, 0.01)
    xy = np.array([[0.045, 0.055], [0.02, 0.02], [0.0, 0.05], [0.07, 0.055]])
    want = [True, False, True, False]  # the third leaves the map
    assert W._wall_overlap(arena, xy, 0.006).tolist() == want
    assert W._wall_overlap_c(arena, xy, 0.006).tolist() == want
