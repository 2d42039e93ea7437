"""Arenas: rasterised ground truth (bool occupancy + resolution + origin) and their builders.

Every arena is a boolean raster ``occupancy[iy, ix]`` (True = wall), row 0 at the bottom, with
cell (ix, iy) covering ``[origin_x + ix * res, origin_x + (ix + 1) * res)`` (same in y), plus a
``known`` mask (False only where a loaded ROS map says "unknown"). Procedural arenas are
rasterised at 1 cm, the robots' fine-cell size (design brief: 1 cm fine, 2 cm coarse), so that
1-2 cm poles and chair legs exist in the ground truth exactly as drawn.

Dimensions of the paper's two physical arenas are not given in the paper (its figures show
them); ours are rebuilt from the description and the robot size, see ``tabletop_arena`` and
``lab_hall_arena`` and docs/decisions/0400-arena-dimensions.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from netsim_protocol import detmath

from netsim.engine import draws
from netsim.engine.rng import ARENA, Streams, as_streams
from netsim.errors import UsageError

DEFAULT_RESOLUTION_M = 0.01


@dataclass(frozen=True, eq=False)
class Arena:
    """A rasterised ground truth.

    Attributes:
        occupancy: bool array (ny, nx), True where a wall or obstacle is.
        resolution_m: side of one raster cell in metres.
        origin_m: world coordinates (x, y) of the lower-left corner of cell (0, 0).
        name: a short label for reports.
        known: bool array (ny, nx); False where the source map holds no information.
    """

    occupancy: np.ndarray
    resolution_m: float
    origin_m: tuple[float, float] = (0.0, 0.0)
    name: str = "arena"
    known: np.ndarray | None = None

    def __post_init__(self) -> None:
        occ = np.asarray(self.occupancy)
        if occ.ndim != 2 or occ.shape[0] < 1 or occ.shape[1] < 1:
            raise UsageError(f"arena {self.name}: occupancy must be a non-empty 2-D raster, "
                             f"got shape {occ.shape}")
        if not (self.resolution_m > 0 and math.isfinite(self.resolution_m)):
            raise UsageError(f"arena {self.name}: resolution_m = {self.resolution_m}; "
                             "allowed: a finite value > 0")
        occ = occ.astype(bool, copy=True)
        occ.setflags(write=False)
        object.__setattr__(self, "occupancy", occ)
        known = np.ones_like(occ) if self.known is None else np.asarray(self.known, dtype=bool)
        if known.shape != occ.shape:
            raise UsageError(f"arena {self.name}: known mask shape {known.shape} differs from "
                             f"occupancy shape {occ.shape}")
        known = known.copy()
        known.setflags(write=False)
        object.__setattr__(self, "known", known)
        blocked = occ | ~known
        blocked.setflags(write=False)
        object.__setattr__(self, "_blocked", blocked)
        object.__setattr__(self, "origin_m", (float(self.origin_m[0]), float(self.origin_m[1])))
        if not bool(np.any(~occ & known)):
            raise UsageError(f"arena {self.name}: no free space (every cell is occupied or "
                             "unknown); allowed: an arena with at least one free cell")

    @property
    def shape(self) -> tuple[int, int]:
        """(ny, nx) of the raster."""
        return (int(self.occupancy.shape[0]), int(self.occupancy.shape[1]))

    @property
    def width_m(self) -> float:
        """Extent in x."""
        return self.shape[1] * self.resolution_m

    @property
    def height_m(self) -> float:
        """Extent in y."""
        return self.shape[0] * self.resolution_m

    def blocked(self) -> np.ndarray:
        """Return the cells a robot cannot enter: walls and unknown cells (read-only, cached)."""
        return self._blocked  # type: ignore[attr-defined]

    def cell_of(self, xy_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Raster indices (ix, iy) of world points (..., 2); may fall outside the raster."""
        pts = np.asarray(xy_m, dtype=float)
        ix = np.floor((pts[..., 0] - self.origin_m[0]) / self.resolution_m).astype(np.int64)
        iy = np.floor((pts[..., 1] - self.origin_m[1]) / self.resolution_m).astype(np.int64)
        return ix, iy


# ---- rasterisation helpers (all in metres, on a raster with origin (0, 0)) -----------------

def _centres(n: int, res: float) -> np.ndarray:
    # The centre of cell i as (i + 0.5) * res: every form of the canvas computes it so, and
    # a centre keeps its bits whether it sits in the whole raster or in a window of it.
    return (np.arange(n) + 0.5) * res


def _span(lo: float, hi: float, res: float, n: int) -> tuple[int, int]:
    """Cells [i0, i1) that can hold a centre in [lo, hi] (a superset, clipped to the raster).

    A centre (i + 0.5) * res lies in [lo, hi] only for lo / res - 0.5 <= i <= hi / res - 0.5
    up to a few ulp of rounding; one cell of margin on each side covers that many times over.
    A bound that is not finite gives the whole raster (the predicate then decides alone).
    """
    a = lo / res - 0.5
    b = hi / res - 0.5
    if not (math.isfinite(a) and math.isfinite(b)):
        return 0, n
    i0 = min(max(math.floor(a) - 1, 0), n)
    i1 = min(max(math.ceil(b) + 2, i0), n)
    return i0, i1


class _Canvas:
    """A raster being drawn on; cells whose centre lies inside a shape become occupied.

    Each shape is evaluated only over the window of cells its bounding box (widened by a
    cell) can reach: the predicate is per cell and every cell's centre has the same bits as
    in the whole-raster meshgrid, so `occ` is the same as evaluating every cell, which
    ``whole=True`` still does (the reference the tests compare with: decision 1008).
    """

    def __init__(self, width_m: float, height_m: float, res: float, *,
                 whole: bool = False) -> None:
        nx = int(round(width_m / res))
        ny = int(round(height_m / res))
        self.res = res
        self.occ = np.zeros((ny, nx), dtype=bool)
        self.whole = whole
        self._xs = _centres(nx, res)
        self._ys = _centres(ny, res)
        self._mesh: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def x(self) -> np.ndarray:
        """The x of every cell centre, (ny, nx) (built on first use)."""
        return self._meshgrid()[0]

    @property
    def y(self) -> np.ndarray:
        """The y of every cell centre, (ny, nx) (built on first use)."""
        return self._meshgrid()[1]

    def _meshgrid(self) -> tuple[np.ndarray, np.ndarray]:
        if self._mesh is None:
            xx, yy = np.meshgrid(self._xs, self._ys)
            self._mesh = (xx, yy)
        return self._mesh

    def _window(self, lo_x: float, hi_x: float, lo_y: float, hi_y: float
                ) -> tuple[tuple[slice, slice], np.ndarray, np.ndarray]:
        """Return the cells a shape inside [lo_x, hi_x] x [lo_y, hi_y] can reach: (index, x, y).

        x is a (1, w) row and y an (h, 1) column of centres: they broadcast to the window.
        """
        ny, nx = self.occ.shape
        if self.whole:
            return (slice(0, ny), slice(0, nx)), self._xs[None, :], self._ys[:, None]
        i0, i1 = _span(lo_x, hi_x, self.res, nx)
        j0, j1 = _span(lo_y, hi_y, self.res, ny)
        return (slice(j0, j1), slice(i0, i1)), self._xs[None, i0:i1], self._ys[j0:j1, None]

    def _box_mask(self, x0: float, y0: float, x1: float, y1: float
                  ) -> tuple[tuple[slice, slice], np.ndarray]:
        lo_x, hi_x = sorted((x0, x1))
        lo_y, hi_y = sorted((y0, y1))
        win, x, y = self._window(lo_x, hi_x, lo_y, hi_y)
        return win, (x >= lo_x) & (x < hi_x) & (y >= lo_y) & (y < hi_y)

    def rect(self, x0: float, y0: float, x1: float, y1: float) -> None:
        win, inside = self._box_mask(x0, y0, x1, y1)
        self.occ[win] |= inside

    def disc(self, cx: float, cy: float, r: float) -> None:
        # A disc narrower than one cell still marks the cell holding its centre: a 1 cm pole on a
        # 1 cm raster must not vanish because its centre sits off a cell centre.
        ra = abs(r)  # r * r below: a negative radius draws the disc of |r|
        win, x, y = self._window(cx - ra, cx + ra, cy - ra, cy + ra)
        ex, ey = x - cx, y - cy
        self.occ[win] |= ex * ex + ey * ey <= r * r
        ix = min(max(int(cx / self.res), 0), self.occ.shape[1] - 1)
        iy = min(max(int(cy / self.res), 0), self.occ.shape[0] - 1)
        self.occ[iy, ix] = True

    def ring(self, cx: float, cy: float, r_in: float, r_out: float) -> None:
        ra = abs(r_out)  # d2 <= r_out * r_out bounds the ring whatever r_in is
        win, x, y = self._window(cx - ra, cx + ra, cy - ra, cy + ra)
        ex, ey = x - cx, y - cy
        d2 = ex * ex + ey * ey
        self.occ[win] |= (d2 >= r_in * r_in) & (d2 <= r_out * r_out)

    def segment(self, x0: float, y0: float, x1: float, y1: float, width: float) -> None:
        dx, dy = x1 - x0, y1 - y0
        length2 = dx * dx + dy * dy
        half = width / 2
        # The nearest point x0 + t * dx (t clipped to [0, 1]) lies between the ends, so every
        # marked centre is within |half| of the ends' box.
        ha = abs(half)
        win, x, y = self._window(min(x0, x1) - ha, max(x0, x1) + ha,
                                 min(y0, y1) - ha, max(y0, y1) + ha)
        t = np.clip(((x - x0) * dx + (y - y0) * dy) / max(length2, 1e-12), 0.0, 1.0)
        px, py = x0 + t * dx, y0 + t * dy
        ex, ey = x - px, y - py
        self.occ[win] |= ex * ex + ey * ey <= half * half

    def border(self, thickness: float) -> None:
        h, w = self.occ.shape[0] * self.res, self.occ.shape[1] * self.res
        self.rect(0, 0, w, thickness)
        self.rect(0, h - thickness, w, h)
        self.rect(0, 0, thickness, h)
        self.rect(w - thickness, 0, w, h)

    def clear_rect(self, x0: float, y0: float, x1: float, y1: float) -> None:
        win, inside = self._box_mask(x0, y0, x1, y1)
        self.occ[win] &= ~inside


def _check_size(name: str, width_m: float, height_m: float, res: float) -> None:
    for label, value in (("width_m", width_m), ("height_m", height_m)):
        if not (0.2 <= value <= 100.0):
            raise UsageError(f"arena {name}: {label} = {value}; allowed: 0.2 to 100 m")
    if not (0.001 <= res <= 0.1):
        raise UsageError(f"arena {name}: resolution_m = {res}; allowed: 0.001 to 0.1 m")


def open_arena(width_m: float = 2.0, height_m: float = 2.0,
               resolution_m: float = DEFAULT_RESOLUTION_M) -> Arena:
    """Build an empty room: 2 cm outer walls only."""
    _check_size("open", width_m, height_m, resolution_m)
    canvas = _Canvas(width_m, height_m, resolution_m)
    canvas.border(0.02)
    return Arena(canvas.occ, resolution_m, (0.0, 0.0), "open")


def randomized_clutter_arena(seed: int | Streams, width_m: float = 3.0,
                             height_m: float = 3.0, obstacles: int = 12,
                             thin_obstacles: int = 6,
                             resolution_m: float = DEFAULT_RESOLUTION_M) -> Arena:
    """Build the paper's procedural "randomized clutter" arena from a seed.

    Solid boxes and discs (10-30 cm), plus thin features: single poles (1-2 cm), chair-leg
    quadruples (four 2 cm legs on a 30 cm square) and thin walls (1-2 cm thick, 20-60 cm long),
    in equal thirds of ``thin_obstacles``. A 30 cm square around the centre is kept clear as
    a deployment zone. The same seed always gives the same raster.

    Args:
        seed: the run's seed or its ``Streams`` (the arena draws from category ARENA).
        width_m: arena extent in x (0.2-100 m).
        height_m: arena extent in y (0.2-100 m).
        obstacles: number of solid blocks (0-10000).
        thin_obstacles: number of thin features (0-10000).
        resolution_m: raster resolution (default 1 cm).
    """
    _check_size("randomized_clutter", width_m, height_m, resolution_m)
    for label, value in (("obstacles", obstacles), ("thin_obstacles", thin_obstacles)):
        if not (0 <= value <= 10_000):
            raise UsageError(f"arena randomized_clutter: {label} = {value}; allowed: 0 to 10000")
    rng = as_streams(seed).generator(ARENA)
    canvas = _Canvas(width_m, height_m, resolution_m)
    canvas.border(0.02)
    margin = 0.08
    for _ in range(obstacles):
        size = draws.uniform(rng, 0.10, 0.30, 2)
        cx = draws.uniform_one(rng, margin + size[0] / 2, width_m - margin - size[0] / 2)
        cy = draws.uniform_one(rng, margin + size[1] / 2, height_m - margin - size[1] / 2)
        if rng.random() < 0.5:
            canvas.rect(cx - size[0] / 2, cy - size[1] / 2, cx + size[0] / 2, cy + size[1] / 2)
        else:
            canvas.disc(cx, cy, size[0] / 2)
    for k in range(thin_obstacles):
        cx = draws.uniform_one(rng, margin + 0.2, max(margin + 0.2, width_m - margin - 0.2))
        cy = draws.uniform_one(rng, margin + 0.2, max(margin + 0.2, height_m - margin - 0.2))
        kind = k % 3
        if kind == 0:  # a pole 1 or 2 cm across
            canvas.disc(cx, cy, float(rng.choice([0.005, 0.01])))
        elif kind == 1:  # chair legs
            half = 0.15
            for sx in (-1, 1):
                for sy in (-1, 1):
                    canvas.disc(cx + sx * half, cy + sy * half, 0.01)
        else:  # a thin wall
            length = draws.uniform_one(rng, 0.2, 0.6)
            angle = draws.uniform_one(rng, 0.0, math.pi)
            sin_a, cos_a = detmath.sincos(angle)
            dx, dy = cos_a * length / 2, sin_a * length / 2
            canvas.segment(cx - dx, cy - dy, cx + dx, cy + dy, float(rng.choice([0.01, 0.02])))
    canvas.clear_rect(width_m / 2 - 0.15, height_m / 2 - 0.15,
                      width_m / 2 + 0.15, height_m / 2 + 0.15)
    return Arena(canvas.occ, resolution_m, (0.0, 0.0), "randomized_clutter")


def tabletop_arena(resolution_m: float = DEFAULT_RESOLUTION_M) -> Arena:
    """Build the paper's 19-robot tabletop arena, rebuilt: 1.8 m x 1.2 m.

    The paper shows a walled tabletop with "internal rounded obstacles" mapped as thin
    outlines. 1.8 m x 1.2 m (2.16 m^2) gives 19 robots of 50 mm about 0.11 m^2 each, a
    density at which robots meet often (B-connectivity) yet can spread out. Inside: two
    discs (r 10 and 8 cm), a rounded capsule (40 x 12 cm), a rounded-corner block and two
    1 cm poles, with 2 cm perimeter walls.
    """
    canvas = _Canvas(1.8, 1.2, resolution_m)
    canvas.border(0.02)
    canvas.disc(0.45, 0.80, 0.10)
    canvas.disc(1.35, 0.35, 0.08)
    canvas.segment(0.95, 0.85, 1.35, 0.85, 0.12)  # capsule: a segment with round caps
    # Rounded-corner block: a rectangle grown by a 4 cm radius.
    canvas.rect(0.30, 0.25, 0.52, 0.37)
    canvas.rect(0.34, 0.21, 0.48, 0.41)
    for cx, cy in ((0.34, 0.25), (0.48, 0.25), (0.34, 0.37), (0.48, 0.37)):
        canvas.disc(cx, cy, 0.04)
    canvas.disc(0.90, 0.40, 0.005)
    canvas.disc(1.55, 0.95, 0.005)
    return Arena(canvas.occ, resolution_m, (0.0, 0.0), "tabletop")


def lab_hall_arena(resolution_m: float = DEFAULT_RESOLUTION_M) -> Arena:
    """Build the paper's 40-robot laboratory hall at micro-robot scale: 6 m x 4 m.

    The paper describes a curved stage, a central circular dais, rows of seats and a
    doorway at the lower right. For 50 mm robots the seats' legs (2 cm) and the thin stage
    and dais edges are the thin features. Layout: the stage is a filled circular segment
    along the top wall (chord 3.6 m, sagitta 0.6 m); the dais a disc of radius 0.45 m at
    (3.0, 2.1); three rows of six chairs (four 2 cm legs on a 30 cm square, 50 cm pitch)
    in the lower part; a 30 cm doorway in the right wall near the bottom that opens into a
    closed 40 cm vestibule. A 6 m x 4 m hall at 2 cm cells is 38 x 25 tiles (950 tiles,
    61 kB of cell bytes per robot), within an ESP32-S3's 512 kB.
    """
    w, h = 6.0, 4.0
    canvas = _Canvas(w + 0.4, h, resolution_m)  # +40 cm to the right: the vestibule
    canvas.rect(0, 0, w, 0.02)
    canvas.rect(0, h - 0.02, w, h)
    canvas.rect(0, 0, 0.02, h)
    canvas.rect(w - 0.02, 0, w, h)
    canvas.clear_rect(w - 0.02, 0.30, w, 0.60)  # the doorway
    canvas.rect(w, 0.10, w + 0.40, 0.12)  # vestibule walls
    canvas.rect(w, 0.78, w + 0.40, 0.80)
    canvas.rect(w + 0.38, 0.10, w + 0.40, 0.80)
    canvas.occ[: int(round(0.10 / resolution_m)), int(round(w / resolution_m)):] = True
    canvas.occ[int(round(0.80 / resolution_m)):, int(round(w / resolution_m)):] = True
    # Stage: circle through the chord ends (1.2, 4.0), (4.8, 4.0) with sagitta 0.6 below.
    chord, sagitta = 3.6, 0.6
    radius = (chord * chord / 4 + sagitta * sagitta) / (2 * sagitta)
    cy = h - sagitta + radius
    r2 = radius * radius
    ex, ey = canvas.x - w / 2, canvas.y - cy
    canvas.occ |= (ex * ex + ey * ey <= r2) & (canvas.y < h)
    canvas.disc(3.0, 2.1, 0.45)
    for row in range(3):
        for seat in range(6):
            sx = 1.5 + seat * 0.5 + (0.25 if row % 2 else 0.0)
            sy = 0.45 + row * 0.45
            for dx in (-0.15, 0.15):
                for dy in (-0.15, 0.15):
                    canvas.disc(sx + dx, sy + dy, 0.01)
    return Arena(canvas.occ, resolution_m, (0.0, 0.0), "lab_hall")
