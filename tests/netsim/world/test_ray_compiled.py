"""The compiled ray casts (netsim._world) against the numpy loops, bit for bit (decision 0995).

The world casts its IR beams with `grid_raycast` and `skip_raycast`, whose loops run in C when
netsim._world is built. Here both loops are run on the same rays (random rasters, origins on
and off cell corners, axis-parallel and diagonal directions, origins outside the raster) and
every range must have the same bytes (signed zeros included) and every hit the same flag.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from netsim.engine import detmath_np as dnp
from netsim.world import world as W

pytestmark = pytest.mark.skipif(W._cw_lib is None, reason="netsim._world not built")

RES_M = 0.01


@st.composite
def scenes(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """A raster, ray origins (metres, some outside), angles, and a range (metres)."""
    ny, nx = draw(st.integers(1, 24)), draw(st.integers(1, 24))
    seed = draw(st.integers(0, 2**32 - 1))
    density = draw(st.sampled_from([0.0, 0.05, 0.2, 0.6]))
    rng = np.random.default_rng(seed)
    blocked = rng.random((ny, nx)) < density
    n = draw(st.integers(1, 40))
    # Origins in cells, some exactly on a corner or an edge (integer coordinates: the start
    # crossings are zeros there), some just outside.
    ox = rng.uniform(-2.0, nx + 2.0, n)
    oy = rng.uniform(-2.0, ny + 2.0, n)
    on_grid = rng.random(n) < 0.3
    ox[on_grid] = np.floor(ox[on_grid])
    oy[on_grid] = np.floor(oy[on_grid])
    angle = rng.uniform(-math.pi, math.pi, n)
    axis = rng.random(n) < 0.3
    angle[axis] = rng.integers(-4, 5, int(axis.sum())) * (math.pi / 4)
    max_range_m = draw(st.sampled_from([0.0, 0.03, 0.1, 0.3]))
    return blocked, ox * RES_M, oy * RES_M, angle, max_range_m


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def _both(monkeypatch: pytest.MonkeyPatch, call: Callable[[], Any]) -> tuple[Any, Any]:
    with monkeypatch.context() as m:
        m.setattr(W, "_traverse", W._traverse_np)
        m.setattr(W, "_skip", W._skip_np)
        want = call()
    with monkeypatch.context() as m:
        m.setattr(W, "_traverse", W._traverse_c)
        m.setattr(W, "_skip", W._skip_c)
        got = call()
    return want, got


@settings(max_examples=200, deadline=None)
@given(scenes())
def test_grid_raycast_compiled_equals_numpy(scene: Any) -> None:
    blocked, ox, oy, angle, max_range_m = scene
    mp = pytest.MonkeyPatch()
    try:
        (r0, h0), (r1, h1) = _both(mp, lambda: W.grid_raycast(
            blocked, RES_M, (0.0, 0.0), ox, oy, angle, max_range_m))
    finally:
        mp.undo()
    assert _same(r0, r1) and _same(h0, h1)


@settings(max_examples=200, deadline=None)
@given(scenes(), st.integers(3, 12))
def test_skip_raycast_compiled_equals_numpy(scene: Any, cap: int) -> None:
    blocked, ox, oy, angle, max_range_m = scene
    clearance = W.chebyshev_clearance(blocked, cap)
    dy, dx = dnp.sincos(angle)
    mp = pytest.MonkeyPatch()
    try:
        (r0, h0), (r1, h1) = _both(mp, lambda: W.skip_raycast(
            blocked, clearance, RES_M, (0.0, 0.0), ox, oy, angle, max_range_m,
            direction=(dx, dy)))
    finally:
        mp.undo()
    assert _same(r0, r1) and _same(h0, h1)


@settings(max_examples=100, deadline=None)
@given(scenes())
def test_loops_leave_the_same_scratch_state(scene: Any) -> None:
    # The traversal's state after the loop (cells and next crossings) matches too: the C
    # loop does the numpy loop's additions, +0.0 on the axis that does not move included.
    blocked, ox, oy, angle, _ = scene
    px, py = ox / RES_M, oy / RES_M
    dy, dx = dnp.sincos(angle)
    ix, iy = np.floor(px).astype(np.int64), np.floor(py).astype(np.int64)
    with np.errstate(divide="ignore", invalid="ignore"):
        sx, sy = np.where(dx > 0, 1, -1), np.where(dy > 0, 1, -1)
        tdx = np.where(dx != 0, np.abs(1.0 / dx), np.inf)
        tdy = np.where(dy != 0, np.abs(1.0 / dy), np.inf)
        tmx = np.where(dx > 0, (ix + 1 - px) / dx, np.where(dx < 0, (ix - px) / dx, np.inf))
        tmy = np.where(dy > 0, (iy + 1 - py) / dy, np.where(dy < 0, (iy - py) / dy, np.inf))
    limit = np.full(px.size, 1e9)  # never beyond: every ray runs until it stops or n_iter
    state = [ix, iy, tmx, tmy]
    a = [x.copy() for x in state]
    b = [x.copy() for x in state]
    t0, h0 = W._traverse_np(blocked, *a, tdx, tdy, sx, sy, limit, 6)
    t1, h1 = W._traverse_c(blocked, *b, tdx, tdy, sx, sy, limit, 6)
    assert _same(t0, t1) and _same(h0, h1)
    # The numpy loop leaves a stopped ray's state where it stopped; so does the C loop.
    for x, y in zip(a, b, strict=True):
        assert _same(x, y)


def test_a_ray_from_a_cell_corner_keeps_its_signed_zero(monkeypatch: pytest.MonkeyPatch
                                                        ) -> None:
    # From an exact corner heading -x, the start crossing is (ix - px) / dx = 0.0 / -1 = -0.0
    # and the blocked neighbour stops the ray at once: both loops return -0.0 m.
    blocked = np.array([[True, False], [False, False]])
    ox, oy = np.array([0.01]), np.array([0.0])
    got = []
    for traverse in (W._traverse_np, W._traverse_c):
        monkeypatch.setattr(W, "_traverse", traverse)
        r, h = W.grid_raycast(blocked, RES_M, (0.0, 0.0), ox, oy, np.array([math.pi]), 0.05)
        assert bool(h[0]) and r[0] == 0.0
        got.append(r.tobytes())
    assert got[0] == got[1] == np.array([-0.0]).tobytes()


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 60), st.integers(0, 2**32 - 1),
       st.sampled_from([0.0, 0.01, 0.05, 0.325, 2.0]),
       st.booleans())
def test_pairs_within_compiled_equals_numpy(n: int, seed: int, distance_m: float,
                                            lattice: bool) -> None:
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0.0, 1.0, (n, 2))
    if lattice:  # ties in x and distances exactly at the threshold
        xy = np.round(xy * 20) / 20
    a0, b0 = W._pairs_within_np(xy, distance_m)
    a1, b1 = W._pairs_within_c(xy, distance_m)
    assert _same(a0, a1) and _same(b0, b1)
