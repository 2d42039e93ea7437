"""Where the stations are and what stands between them: the medium's geometry.

- `WallRaster`: a wall grid and the count of wall cells (or of walls, runs of wall cells) on a
  line of sight (sampled every half cell), per segment or for many senders at once;
- `GeometryProvider`: what the medium asks the world for (positions, a version that changes
  with them, the walls); `ArrayGeometry` is one over a positions array;
- `GridIndex`: a uniform-grid spatial hash giving each station's neighbour candidates.

Distances use the project's own functions (`netsim.engine.detmath_np`, decision 0802).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from netsim.engine import detmath_np as dnp
from netsim.errors import UsageError

try:  # the engine's compiled module (decisions 0990, 0989); the numpy code is the reference
    from netsim._medium import ffi as _walls_ffi
    from netsim._medium import lib as _walls_lib

    if not hasattr(_walls_lib, "nc_walls_crossed_rows"):  # a build from before 0989
        _walls_lib = None
except ImportError:  # pragma: no cover - a tree whose C is not built
    _walls_ffi = None
    _walls_lib = None


@dataclass(frozen=True, eq=False)
class WallRaster:
    """Wall cells for line-of-sight attenuation.

    Attributes:
        walls: bool array, shape (rows, cols); walls[iy, ix] covers x in
            [origin_x + ix * res, origin_x + (ix + 1) * res), likewise y.
        resolution_m: side of one raster cell.
        origin_m: world coordinates of the corner of cell (0, 0).
    """

    walls: np.ndarray
    resolution_m: float
    origin_m: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        if self.walls.ndim != 2 or self.walls.dtype != np.bool_:
            raise UsageError("walls must be a 2-D bool array")
        if not self.resolution_m > 0:
            raise UsageError(f"resolution_m must be > 0, got {self.resolution_m}")

    def cells_crossed(self, p0: np.ndarray, pts: np.ndarray) -> np.ndarray:
        """Count the distinct wall cells on each segment p0 -> pts[i].

        Sampled every half cell along each segment, so a segment that only clips a wall
        cell's corner by less than half a cell may miss it (documented approximation).
        """
        if len(pts) == 0:
            return np.zeros(0, dtype=np.int64)
        return self._walls_sampled(*self._segment_samples(p0, pts))

    def _segment_samples(self, p0: np.ndarray, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(xs, ys): every half cell along each segment p0 -> pts[i] (len(pts) > 0)."""
        d = dnp.hypot(pts[:, 0] - p0[0], pts[:, 1] - p0[1])
        m = max(2, int(math.ceil(float(d.max()) / (0.5 * self.resolution_m))) + 1)
        t = np.linspace(0.0, 1.0, m)
        xs = p0[0] + t[None, :] * (pts[:, 0:1] - p0[0])
        ys = p0[1] + t[None, :] * (pts[:, 1:2] - p0[1])
        return xs, ys

    def walls_crossed(self, p0: np.ndarray, pts: np.ndarray) -> np.ndarray:
        """Count the walls on each segment p0 -> pts[i]: runs of consecutive wall samples.

        The same samples as `cells_crossed` (every half cell); a wall is each stretch of the
        segment inside wall cells, however many cells thick, so a 10 cm block and a 1 cm pole
        both count one (the radio's per-wall attenuation, decision 0881). Two walls less than
        half a cell apart along the segment may merge into one (the sampling's limit).
        """
        if len(pts) == 0:
            return np.zeros(0, dtype=np.int64)
        wall, _cell = self._wall_samples(*self._segment_samples(p0, pts))
        entered = wall.copy()
        entered[:, 1:] &= ~wall[:, :-1]
        return entered.sum(axis=1)

    def _wall_samples(self, xs: np.ndarray, ys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(is a wall, cell index) of every sample point (xs, ys in metres)."""
        ix = np.floor((xs - self.origin_m[0]) / self.resolution_m).astype(np.int64)
        iy = np.floor((ys - self.origin_m[1]) / self.resolution_m).astype(np.int64)
        rows, cols = self.walls.shape
        inside = (ix >= 0) & (ix < cols) & (iy >= 0) & (iy < rows)
        wall = np.zeros_like(inside)
        wall[inside] = self.walls[iy[inside], ix[inside]]
        return wall, iy * cols + ix

    def _walls_sampled(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """Count, per row of sample points (xs, ys in metres), the distinct wall cells hit."""
        wall, cell = self._wall_samples(xs, ys)
        new = np.ones_like(wall)
        new[:, 1:] = cell[:, 1:] != cell[:, :-1]
        return (wall & new).sum(axis=1)

    # Pieces of a segment whose bounding boxes clear it of walls (see cells_crossed_rows).
    BOX_PIECES = 8

    def _summed_area(self) -> np.ndarray:
        # (rows + 1, cols + 1) prefix sums of the wall cells, built on first use and kept
        # (the raster is frozen: its walls never change).
        sat = self.__dict__.get("_sat")
        if sat is None:
            sat = np.zeros((self.walls.shape[0] + 1, self.walls.shape[1] + 1), dtype=np.int64)
            sat[1:, 1:] = self.walls.astype(np.int64).cumsum(axis=0).cumsum(axis=1)
            object.__setattr__(self, "_sat", sat)
        return sat

    @staticmethod
    def samples_for(d_max_m: np.ndarray, resolution_m: float) -> np.ndarray:
        """Return the samples per segment `cells_crossed` takes when the farthest is d_max_m."""
        return np.maximum(2, np.ceil(d_max_m / (0.5 * resolution_m)).astype(np.int64) + 1)

    def cells_crossed_rows(self, p0: np.ndarray, pts: np.ndarray,
                           samples: np.ndarray, compiled: bool | None = None) -> np.ndarray:
        """`cells_crossed` of many senders at once: row k is segment p0[k] -> pts[k].

        Row k is sampled at `samples[k]` points, the count `cells_crossed(p0[k], P)` would
        take for that row's sender with its whole target set P (`samples_for` of the
        farthest target), and goes through the same floating-point operations, so each row's
        count is the per-sender call's, bit for bit. Rows are grouped by sample count: one
        numpy pass per distinct count instead of one per sender.

        compiled: None (the default) counts in C when `netsim._medium` has the wall count
        (nc_walls.c: the same operations, one row at a time, decision 0989), else in numpy;
        False forces numpy, the reference; True requires the C one.
        """
        if compiled is None:
            compiled = _walls_lib is not None
        if compiled:
            return self._cells_crossed_rows_c(p0, pts, samples)
        out = np.zeros(len(pts), dtype=np.int64)
        if len(pts) == 0:
            return out
        ox, oy = self.origin_m
        res = self.resolution_m
        rows, cols = self.walls.shape
        # Only a segment with a wall cell near it can count one. The segment is cut into
        # BOX_PIECES pieces and each piece's bounding box (one cell wider on each side: a
        # sample within rounding of the line can fall in the next cell) is looked up in a
        # summed-area table, O(1) per piece; a segment whose boxes hold no wall counts 0.
        sat = self._summed_area()
        frac = np.arange(self.BOX_PIECES + 1) / self.BOX_PIECES
        bx = np.floor((p0[:, 0:1] + frac[None, :] * (pts[:, 0:1] - p0[:, 0:1]) - ox) / res)
        by = np.floor((p0[:, 1:2] + frac[None, :] * (pts[:, 1:2] - p0[:, 1:2]) - oy) / res)
        x0 = np.clip(np.minimum(bx[:, :-1], bx[:, 1:]) - 1, 0, cols).astype(np.int64)
        x1 = np.clip(np.maximum(bx[:, :-1], bx[:, 1:]) + 2, 0, cols).astype(np.int64)
        y0 = np.clip(np.minimum(by[:, :-1], by[:, 1:]) - 1, 0, rows).astype(np.int64)
        y1 = np.clip(np.maximum(by[:, :-1], by[:, 1:]) + 2, 0, rows).astype(np.int64)
        boxed = sat[y1, x1] - sat[y0, x1] - sat[y1, x0] + sat[y0, x0]
        maybe = (boxed > 0).any(axis=1)
        for m in np.unique(samples[maybe]).tolist():
            sel = np.flatnonzero(maybe & (samples == m))
            t = np.linspace(0.0, 1.0, m)
            x0, y0 = p0[sel, 0:1], p0[sel, 1:2]
            xs = x0 + t[None, :] * (pts[sel, 0:1] - x0)
            ys = y0 + t[None, :] * (pts[sel, 1:2] - y0)
            out[sel] = self._walls_sampled(xs, ys)
        return out

    def _cells_crossed_rows_c(self, p0: np.ndarray, pts: np.ndarray,
                              samples: np.ndarray) -> np.ndarray:
        """`cells_crossed_rows` in C (nc_walls.c): one call for every row."""
        if _walls_lib is None or _walls_ffi is None:
            raise UsageError("the compiled wall count needs netsim._medium: run "
                             "`pip install -e .` (or scripts/setup.sh) to build it")
        n = len(pts)
        out = np.zeros(n, dtype=np.int64)
        if n == 0:
            return out
        a = np.ascontiguousarray(p0, dtype=np.float64)
        b = np.ascontiguousarray(pts, dtype=np.float64)
        m = np.ascontiguousarray(samples, dtype=np.int64)
        walls = np.ascontiguousarray(self.walls).view(np.uint8)
        sat = self._summed_area()
        rows, cols = self.walls.shape
        fb = _walls_ffi.from_buffer
        _walls_lib.nc_walls_crossed_rows(
            fb("double[]", a), fb("double[]", b), fb("int64_t[]", m), n,
            fb("uint8_t[]", walls), fb("int64_t[]", sat), rows, cols,
            float(self.origin_m[0]), float(self.origin_m[1]), float(self.resolution_m),
            self.BOX_PIECES, fb("int64_t[]", out, require_writable=True))
        return out


class GeometryProvider(Protocol):
    """What the medium asks the world for.

    `positions_m()` returns an (N, 2) float array in metres (row = station id); `version`
    changes whenever the positions change (the medium caches link sets per version);
    `walls` is an optional `WallRaster`.
    """

    @property
    def version(self) -> int:
        """A number that changes whenever the positions change."""
        ...

    @property
    def walls(self) -> WallRaster | None:
        """Wall raster for line-of-sight attenuation, or None."""
        ...

    def positions_m(self) -> np.ndarray:
        """Return the current positions, shape (N, 2), metres."""
        ...


class ArrayGeometry:
    """A geometry provider over one positions array; `set_positions` bumps the version.

    Args:
        positions_m: (N, 2) array in metres.
        walls: optional wall raster.
    """

    def __init__(self, positions_m: np.ndarray, walls: WallRaster | None = None) -> None:
        pos = np.asarray(positions_m, dtype=np.float64)
        if pos.ndim != 2 or pos.shape[1] != 2 or len(pos) < 1:
            raise UsageError(f"positions_m must have shape (N, 2) with N >= 1, got {pos.shape}")
        self._pos = pos.copy()
        self._walls = walls
        self._version = 0

    @property
    def version(self) -> int:
        """Bumped by every `set_positions`."""
        return self._version

    @property
    def walls(self) -> WallRaster | None:
        """The wall raster, if any."""
        return self._walls

    def positions_m(self) -> np.ndarray:
        """Return the current positions (do not modify the returned array)."""
        return self._pos

    def set_positions(self, positions_m: np.ndarray) -> None:
        """Replace every position (same N) and bump the version."""
        pos = np.asarray(positions_m, dtype=np.float64)
        if pos.shape != self._pos.shape:
            raise UsageError(f"positions_m must keep shape {self._pos.shape}, got {pos.shape}")
        self._pos = pos.copy()
        self._version += 1



class GridIndex:
    """Uniform-grid spatial hash of positions: neighbour candidates in O(local density).

    Args:
        pos: (N, 2) positions.
        cell_m: grid cell side (>= the largest range queried).
    """

    def __init__(self, pos: np.ndarray, cell_m: float) -> None:
        self.cell_m = cell_m
        cxy = np.floor(pos / cell_m).astype(np.int64)
        self._cxy = cxy
        keys = cxy[:, 0] * 1_000_003 + cxy[:, 1]
        order = np.argsort(keys, kind="stable")
        sk = keys[order]
        uniq, starts = np.unique(sk, return_index=True)
        ends = np.append(starts[1:], len(sk))
        self._order = order
        self._cells = {
            int(k): (int(s), int(e)) for k, s, e in zip(uniq.tolist(), starts, ends, strict=True)
        }

    def candidates(self, i: int) -> np.ndarray:
        """Ids in the 3 x 3 cells around station i (including i), ascending."""
        cx, cy = int(self._cxy[i, 0]), int(self._cxy[i, 1])
        parts = []
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                se = self._cells.get((cx + dx) * 1_000_003 + (cy + dy))
                if se is not None:
                    parts.append(self._order[se[0] : se[1]])
        out = np.concatenate(parts)
        out.sort()
        return out
