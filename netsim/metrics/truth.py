"""Ground truth on the robots' map lattice: what every metric compares the maps against.

The robots' map frame has its origin at the arena's lower-left corner (map coordinates are
``world - arena.origin_m``), coarse cells of ``geometry.cell_size_m`` (2 cm) and 8 x 8-cell
tiles, so the map covers ``ceil(width / 16 cm)`` x ``ceil(height / 16 cm)`` tiles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from netsim_protocol._generated import GEOMETRY_CELL_SIZE_M, GEOMETRY_TILE_SIDE_CELLS

from netsim.world.arena import Arena

CELL_M = GEOMETRY_CELL_SIZE_M
TILE_M = GEOMETRY_CELL_SIZE_M * GEOMETRY_TILE_SIDE_CELLS
SAMPLES_PER_CELL = 4  # sub-samples per side when the arena raster is not 2 cm-aligned
_BAND_SAMPLES = 1 << 22  # sub-samples lattice_classes holds at once (about 200 MB of temporaries)


def map_tiles(arena: Arena) -> tuple[int, int]:
    """Return (tiles_x, tiles_y) of the map that covers the arena."""
    return (max(1, math.ceil(arena.width_m / TILE_M - 1e-9)),
            max(1, math.ceil(arena.height_m / TILE_M - 1e-9)))


@dataclass(frozen=True, eq=False)
class Truth:
    """Ground truth per coarse cell, indexed [cy, cx] like ``Grid.classify()``.

    Attributes:
        cls: int8: +1 occupied (any part of the cell is a wall), -1 free (all of it free),
            0 unknown (outside the arena or unknown in the source map).
        reachable: free cells 4-connected to a robot's start cell.
        observable_occ: occupied cells with a reachable free 8-neighbour (surfaces a robot
            can see; wall interiors are never observable).
        thin: observable occupied cells of thin features: the horizontal or the vertical run
            of occupied cells through the cell is at most 2 cells long.
        eval_mask: reachable free cells plus observable occupied cells (where IoU is taken).
    """

    cls: np.ndarray
    reachable: np.ndarray
    observable_occ: np.ndarray
    thin: np.ndarray
    eval_mask: np.ndarray


def lattice_classes(arena: Arena) -> np.ndarray:
    """Rasterise the arena onto the coarse lattice: int8 [cy, cx] of +1 / -1 / 0."""
    tiles_x, tiles_y = map_tiles(arena)
    w, h = tiles_x * GEOMETRY_TILE_SIDE_CELLS, tiles_y * GEOMETRY_TILE_SIDE_CELLS
    n = SAMPLES_PER_CELL
    offs = (np.arange(n) + 0.5) / n * CELL_M
    xs = (np.arange(w)[:, None] * CELL_M + offs[None, :]).ravel() + arena.origin_m[0]
    ys = (np.arange(h)[:, None] * CELL_M + offs[None, :]).ravel() + arena.origin_m[1]
    ny, nx = arena.shape
    known = arena.known
    assert known is not None
    cls = np.zeros((h, w), dtype=np.int8)
    # In bands of coarse rows, each about _BAND_SAMPLES sub-samples: the same samples and
    # classes as one meshgrid over the whole map, without its float64 grids (7 GiB for a
    # 136 m x 181 m floor; decision 0887).
    band = max(1, _BAND_SAMPLES // (xs.size * n))
    for r0 in range(0, h, band):
        r1 = min(h, r0 + band)
        gx, gy = np.meshgrid(xs, ys[r0 * n:r1 * n])
        ix, iy = arena.cell_of(np.stack([gx, gy], axis=-1))
        inside = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
        cix, ciy = np.clip(ix, 0, nx - 1), np.clip(iy, 0, ny - 1)
        occ = inside & arena.occupancy[ciy, cix] & known[ciy, cix]
        free = inside & ~arena.occupancy[ciy, cix] & known[ciy, cix]
        occ_c = occ.reshape(r1 - r0, n, w, n).any(axis=(1, 3))
        free_c = free.reshape(r1 - r0, n, w, n).all(axis=(1, 3))
        rows = cls[r0:r1]
        rows[free_c] = -1
        rows[occ_c] = 1
    return cls


def _flood(free: np.ndarray, seeds: list[tuple[int, int]]) -> np.ndarray:
    reach = np.zeros_like(free)
    for cx, cy in seeds:
        if 0 <= cy < free.shape[0] and 0 <= cx < free.shape[1] and free[cy, cx]:
            reach[cy, cx] = True
    while True:
        grown = reach.copy()
        grown[1:, :] |= reach[:-1, :]
        grown[:-1, :] |= reach[1:, :]
        grown[:, 1:] |= reach[:, :-1]
        grown[:, :-1] |= reach[:, 1:]
        grown &= free
        if np.array_equal(grown, reach):
            return reach
        reach = grown


def _run_lengths(occ: np.ndarray) -> np.ndarray:
    """Length of the horizontal run of True cells through each cell (0 where False)."""
    out = np.zeros(occ.shape, dtype=np.int64)
    for y in range(occ.shape[0]):
        row = np.concatenate([[False], occ[y], [False]]).astype(np.int8)
        d = np.diff(row)
        for s, e in zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True):
            out[y, s:e] = e - s
    return out


def build_truth(arena: Arena, start_xy_m: np.ndarray) -> Truth:
    """Build the ground truth for metrics from the arena and the robots' start positions."""
    cls = lattice_classes(arena)
    seeds = [(int((x - arena.origin_m[0]) // CELL_M), int((y - arena.origin_m[1]) // CELL_M))
             for x, y in np.asarray(start_xy_m)]
    reach = _flood(cls == -1, seeds)
    near = reach.copy()
    near[1:, :] |= reach[:-1, :]
    near[:-1, :] |= reach[1:, :]
    near[:, 1:] |= reach[:, :-1]
    near[:, :-1] |= reach[:, 1:]
    near[1:, 1:] |= reach[:-1, :-1]
    near[:-1, :-1] |= reach[1:, 1:]
    near[1:, :-1] |= reach[:-1, 1:]
    near[:-1, 1:] |= reach[1:, :-1]
    occ = cls == 1
    observable = occ & near
    runs_h = _run_lengths(occ)
    runs_v = _run_lengths(occ.T).T
    thin = observable & ((runs_h <= 2) | (runs_v <= 2))
    for a in (cls, reach, observable, thin):
        a.setflags(write=False)
    eval_mask = reach | observable
    eval_mask.setflags(write=False)
    return Truth(cls, reach, observable, thin, eval_mask)
