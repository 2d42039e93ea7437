"""The ground truth's rasterisation: per-axis indices, blocks of rows, the same classes.

Decision 0877: `lattice_classes` no longer builds a float64 meshgrid of every sub-sample.
The oracle below is the former computation, kept for small arenas.
"""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from netsim.metrics import truth
from netsim.metrics.truth import CELL_M, SAMPLES_PER_CELL, lattice_classes, map_tiles
from netsim.world.arena import Arena


def meshgrid_classes(arena: Arena) -> np.ndarray:
    """The former lattice_classes: every sub-sample of the map on one float64 meshgrid."""
    tiles_x, tiles_y = map_tiles(arena)
    w, h = tiles_x * 8, tiles_y * 8
    n = SAMPLES_PER_CELL
    offs = (np.arange(n) + 0.5) / n * CELL_M
    xs = (np.arange(w)[:, None] * CELL_M + offs[None, :]).ravel() + arena.origin_m[0]
    ys = (np.arange(h)[:, None] * CELL_M + offs[None, :]).ravel() + arena.origin_m[1]
    gx, gy = np.meshgrid(xs, ys)
    ix, iy = arena.cell_of(np.stack([gx, gy], axis=-1))
    ny, nx = arena.shape
    inside = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
    cix, ciy = np.clip(ix, 0, nx - 1), np.clip(iy, 0, ny - 1)
    occ = inside & arena.occupancy[ciy, cix] & arena.known[ciy, cix]
    free = inside & ~arena.occupancy[ciy, cix] & arena.known[ciy, cix]
    cls = np.zeros((h, w), dtype=np.int8)
    cls[free.reshape(h, n, w, n).all(axis=(1, 3))] = -1
    cls[occ.reshape(h, n, w, n).any(axis=(1, 3))] = 1
    return cls


@given(st.integers(0, 2**32 - 1), st.sampled_from([0.005, 0.01, 0.013, 0.02, 0.025, 0.07]),
       st.integers(1, 3000))
def test_the_classes_are_the_meshgrids(seed, res, block):
    rng = np.random.default_rng(seed)
    ny, nx = (int(v) for v in rng.integers(3, 60, 2))
    occ = rng.random((ny, nx)) < rng.random()
    known = rng.random((ny, nx)) > rng.random() * 0.3
    occ[0, 0], known[0, 0] = False, True
    arena = Arena(occ, res, origin_m=(float(rng.normal()), float(rng.normal())), known=known)
    old = truth.BLOCK_SAMPLES
    try:
        truth.BLOCK_SAMPLES = block  # many blocks, ragged last block
        got = lattice_classes(arena)
    finally:
        truth.BLOCK_SAMPLES = old
    assert got.dtype == np.int8
    assert np.array_equal(got, meshgrid_classes(arena))


@pytest.mark.parametrize("side_m", [24.0])
def test_a_large_map_rasterises_in_bounded_memory(side_m):
    # 24 m x 24 m at 2 cm: 1200 x 1200 raster cells, 4800^2 sub-samples. The meshgrid took
    # 2 x 184 MB of float64 (and as much again in int64 indices); the blocks take a few MB.
    n = int(side_m / 0.02)
    occ = np.zeros((n, n), dtype=bool)
    occ[:, :3] = occ[:3, :] = True
    arena = Arena(occ, 0.02)
    tracemalloc.start()
    try:
        cls = lattice_classes(arena)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert cls.shape == (1200, 1200) and cls[600, 600] == -1 and cls[0, 0] == 1
    assert peak < 48 * 2**20, f"peak {peak / 2**20:.0f} MiB"
