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


#: Sub-sample cells a block of coarse rows may hold while rasterising (bounds the memory).
BLOCK_SAMPLES = 1 << 22


def _axis_cells(arena: Arena, cells: int, axis: int) -> tuple[np.ndarray, np.ndarray]:
    """Raster indices of one axis's sub-sample points, clipped, and whether each is inside.

    The sub-sample grid is separable: a point's raster column depends on its x alone and its
    row on its y alone, so each axis is computed once (`cells * SAMPLES_PER_CELL` points)
    with exactly the float operations `Arena.cell_of` applies to a point, instead of on a
    float64 meshgrid of every sub-sample (7.3 GiB for a 136 m x 181 m map).
    """
    n = SAMPLES_PER_CELL
    offs = (np.arange(n) + 0.5) / n * CELL_M
    pos = (np.arange(cells)[:, None] * CELL_M + offs[None, :]).ravel() + arena.origin_m[axis]
    pts = np.zeros((len(pos), 2))
    pts[:, axis] = pos
    pts[:, 1 - axis] = arena.origin_m[1 - axis]
    idx = arena.cell_of(pts)[axis]
    size = arena.shape[1 - axis]  # shape is (ny, nx)
    inside = (idx >= 0) & (idx < size)
    return np.clip(idx, 0, size - 1), inside


def lattice_classes(arena: Arena) -> np.ndarray:
    """Rasterise the arena onto the coarse lattice: int8 [cy, cx] of +1 / -1 / 0.

    A coarse cell is occupied when any of its SAMPLES_PER_CELL^2 sub-samples falls on a
    known wall, free when all fall on known free raster cells inside the arena. Computed a
    block of coarse rows at a time with integer indices (decision 0877): memory is the
    int8 result plus at most BLOCK_SAMPLES booleans.
    """
    tiles_x, tiles_y = map_tiles(arena)
    w, h = tiles_x * GEOMETRY_TILE_SIDE_CELLS, tiles_y * GEOMETRY_TILE_SIDE_CELLS
    n = SAMPLES_PER_CELL
    cix, in_x = _axis_cells(arena, w, 0)
    ciy, in_y = _axis_cells(arena, h, 1)
    known = arena.known
    assert known is not None
    cls = np.zeros((h, w), dtype=np.int8)
    rows = max(1, BLOCK_SAMPLES // (n * n * w))
    for y0 in range(0, h, rows):
        y1 = min(h, y0 + rows)
        sub = slice(y0 * n, y1 * n)
        occ_r = arena.occupancy[ciy[sub]][:, cix]
        known_r = known[ciy[sub]][:, cix]
        inside = in_y[sub, None] & in_x[None, :]
        occ = (inside & occ_r & known_r).reshape(y1 - y0, n, w, n).any(axis=(1, 3))
        free = (inside & ~occ_r & known_r).reshape(y1 - y0, n, w, n).all(axis=(1, 3))
        block = cls[y0:y1]
        block[free] = -1
        block[occ] = 1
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
    out = np.zeros(occ.shape, dtype=np.int32)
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
