"""Map-quality metrics (docs/metrics.md defines each): IoU, coverage, TFRR, disagreement.

Every function takes classified maps (int8 [cy, cx]: -1 free, 0 unknown, +1 occupied, as
``Node.classify()`` returns) and the ground truth; none of them is ever called by robot code.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from netsim_protocol._generated import GEOMETRY_TILE_SIDE_CELLS
from netsim_protocol.cells import CLASS_LUT

from netsim.errors import UsageError
from netsim.metrics.truth import Truth


def _mean(values: Sequence[float]) -> float:
    # NaN for no values, as np.mean gives (with a warning).
    return math.fsum(values) / len(values) if values else math.nan


def _check(cls: np.ndarray, truth: Truth) -> None:
    if cls.shape != truth.cls.shape:
        raise UsageError(f"map shape {cls.shape} differs from the ground truth's "
                         f"{truth.cls.shape}; allowed: the map that covers the arena")


def iou(cls: np.ndarray, truth: Truth) -> tuple[float, float, float]:
    """Return (mean IoU, occupied IoU, free IoU) over the evaluation mask."""
    return iou_over(cls, truth, truth.eval_mask)


def iou_over(cls: np.ndarray, truth: Truth, m: np.ndarray) -> tuple[float, float, float]:
    """Return (mean, occupied, free) IoU over the cells of bool mask `m`.

    `iou` is this over the frozen evaluation mask; a study's narrower mask is reported
    beside it, never instead of it (decision 0959).
    """
    _check(cls, truth)
    out = []
    for label in (1, -1):
        pred = (cls == label) & m
        real = (truth.cls == label) & m
        union = int(np.count_nonzero(pred | real))
        out.append(float(np.count_nonzero(pred & real)) / union if union else 1.0)
    return (out[0] + out[1]) / 2, out[0], out[1]


def coverage(cls: np.ndarray, truth: Truth) -> float:
    """Return the share of reachable free cells that the map holds as free."""
    _check(cls, truth)
    n = int(np.count_nonzero(truth.reachable))
    return float(np.count_nonzero((cls == -1) & truth.reachable)) / n if n else 1.0


def tfrr(cls: np.ndarray, truth: Truth) -> float:
    """Return the thin-feature retention rate: share of thin cells held as occupied."""
    _check(cls, truth)
    n = int(np.count_nonzero(truth.thin))
    return float(np.count_nonzero((cls == 1) & truth.thin)) / n if n else float("nan")


def disagreement(maps: Sequence[np.ndarray], mask: np.ndarray) -> tuple[int, int]:
    """Return (cells whose class differs between robots, cells with a free/occupied conflict).

    The first counts any difference, unknown included (consensus means identical views);
    the second only cells that one robot holds free and another occupied.
    """
    if not maps:
        return 0, 0
    stack = np.stack(list(maps))
    lo, hi = stack.min(axis=0), stack.max(axis=0)
    differ = (lo != hi) & mask
    conflict = (lo == -1) & (hi == 1) & mask
    return int(np.count_nonzero(differ)), int(np.count_nonzero(conflict))


def consensus_time(times_s: Sequence[float], differing: Sequence[int]) -> float | None:
    """Return the first sample time from which disagreement stays 0 to the end, or None."""
    t: float | None = None
    for ts, d in zip(times_s, differing, strict=True):
        if d == 0:
            if t is None:
                t = float(ts)
        else:
            t = None
    return t


@dataclass
class MapSeries:
    """Map metrics sampled over a run (one entry per sample).

    Attributes:
        times_s: sample times.
        iou_mean: mean over robots of their mean IoU.
        iou_occ: mean over robots of occupied IoU.
        coverage_mean: mean over robots of their coverage.
        coverage_union: coverage of the cells any robot holds as free.
        tfrr_mean: mean over robots of their TFRR.
        differing_cells: disagreement (any class difference) between the robots' maps.
        conflict_cells: free/occupied conflicts between the robots' maps.
        changed: whether any robot's classified map changed since the previous sample.
    """

    times_s: list[float] = field(default_factory=list)
    iou_mean: list[float] = field(default_factory=list)
    iou_occ: list[float] = field(default_factory=list)
    coverage_mean: list[float] = field(default_factory=list)
    coverage_union: list[float] = field(default_factory=list)
    tfrr_mean: list[float] = field(default_factory=list)
    differing_cells: list[int] = field(default_factory=list)
    conflict_cells: list[int] = field(default_factory=list)
    changed: list[bool] = field(default_factory=list)
    _last: list[np.ndarray] = field(default_factory=list, repr=False)

    def sample(self, t_s: float, maps: Sequence[np.ndarray], truth: Truth) -> None:
        """Record every metric for the robots' classified maps at time t_s (id order)."""
        scores = [iou(m, truth) for m in maps]
        self.times_s.append(float(t_s))
        # Means as math.fsum / n: correctly rounded, so the same on every CPU and CPython.
        self.iou_mean.append(_mean([s[0] for s in scores]))
        self.iou_occ.append(_mean([s[1] for s in scores]))
        self.coverage_mean.append(_mean([coverage(m, truth) for m in maps]))
        union = np.zeros(truth.cls.shape, dtype=bool)
        for m in maps:
            union |= m == -1
        n = int(np.count_nonzero(truth.reachable))
        self.coverage_union.append(
            float(np.count_nonzero(union & truth.reachable)) / n if n else 1.0)
        self.tfrr_mean.append(_mean([tfrr(m, truth) for m in maps]))
        d, c = disagreement(maps, truth.eval_mask)
        self.differing_cells.append(d)
        self.conflict_cells.append(c)
        changed = (len(self._last) != len(maps)
                   or any(not np.array_equal(a, b) for a, b in zip(self._last, maps,
                                                                   strict=True)))
        self.changed.append(changed)
        self._last = [m.copy() for m in maps]

    def consensus_time_s(self) -> float | None:
        """Return when disagreement reached 0 for good (see ``consensus_time``)."""
        return consensus_time(self.times_s, self.differing_cells)


def tile_major(a: np.ndarray, tiles_x: int, tiles_y: int) -> np.ndarray:
    """Return a [cy, cx] array in the nodes' tile-major order: (tiles, 64), cell y*8 + x."""
    side = GEOMETRY_TILE_SIDE_CELLS
    return np.ascontiguousarray(
        a.reshape(tiles_y, side, tiles_x, side).transpose(0, 2, 1, 3)
    ).reshape(tiles_x * tiles_y, side * side)


@dataclass
class CoarseMapSeries(MapSeries):
    """`MapSeries` fed the robots' coarse views (tile-major bytes): incremental, same figures.

    A robot's classified map is CLASS_LUT of its coarse view (what `Grid.classify` and the
    firmware node's `classify` compute), so every figure of `MapSeries.sample` is a sum of
    per-cell terms: each robot's IoU, coverage and TFRR counts, and per cell how many robots
    hold it free or occupied (disagreement, conflicts, the union's coverage). A sample finds
    the tiles that changed since the robot's previous sample in one vectorised compare with
    the view kept then, and moves the counts by those tiles only; the fractions and means are
    then the same integer ratios and `math.fsum` means as `MapSeries.sample` takes (decision
    0876). Only for nodes whose `classify()` is CLASS_LUT of `coarse_bytes()`: a log-odds
    mapper's own layer is not in the coarse view (engine_run keeps `MapSeries` for it).

    Args:
        n_robots: robots, in id order.
        truth: the ground truth of the run.
        tiles_x, tiles_y: the map's tiles.
    """

    n_robots: int = 0
    truth: Truth | None = None
    tiles_x: int = 1
    tiles_y: int = 1

    def __post_init__(self) -> None:
        truth = self.truth
        if truth is None or self.n_robots < 1:
            raise UsageError(f"CoarseMapSeries: n_robots = {self.n_robots}, truth = "
                             f"{type(truth).__name__}; allowed >= 1 robot and a Truth")
        side = GEOMETRY_TILE_SIDE_CELLS
        if truth.cls.shape != (self.tiles_y * side, self.tiles_x * side):
            raise UsageError(f"map of {self.tiles_x} x {self.tiles_y} tiles differs from the "
                             f"ground truth's {truth.cls.shape} cells")
        n, tiles = self.n_robots, self.tiles_x * self.tiles_y

        def tm(a: np.ndarray) -> np.ndarray:
            return tile_major(np.asarray(a), self.tiles_x, self.tiles_y)

        m = tm(truth.eval_mask)
        self._mask = m
        self._occ_m = tm(truth.cls == 1) & m
        self._free_m = tm(truth.cls == -1) & m
        self._reach = tm(truth.reachable)
        self._thin = tm(truth.thin)
        self._n_occ_real = int(np.count_nonzero(self._occ_m))
        self._n_free_real = int(np.count_nonzero(self._free_m))
        self._n_reach = int(np.count_nonzero(self._reach))
        self._n_thin = int(np.count_nonzero(self._thin))
        self._views = np.zeros((n, tiles, side * side), dtype=np.uint8)
        self._words = self._views.view(np.uint64)
        # Per robot: [occ pred in mask, occ hit, free pred in mask, free hit, coverage, thin].
        self._counts = np.zeros((n, 6), dtype=np.int64)
        # Per cell: robots holding it free / occupied.
        self._n_free = np.zeros((tiles, side * side), dtype=np.int32)
        self._n_occ = np.zeros((tiles, side * side), dtype=np.int32)
        self._tile_fig = np.zeros((tiles, 3), dtype=np.int64)  # differ, conflict, union cov
        self._totals = np.zeros(3, dtype=np.int64)
        self._sampled = False
        # Every view starts at bottom (byte 0): set the counts for that map once.
        start = np.full((tiles, side * side), CLASS_LUT[0], dtype=np.int8)
        self._counts[:] = self._terms(start, slice(None))
        self._n_free += np.int32(n) * (start == -1)
        self._n_occ += np.int32(n) * (start == 1)
        self._refigure(np.arange(tiles))

    def _terms(self, cls: np.ndarray, tiles: Any) -> np.ndarray:
        occ, free = cls == 1, cls == -1
        return np.array([np.count_nonzero(occ & self._mask[tiles]),
                         np.count_nonzero(occ & self._occ_m[tiles]),
                         np.count_nonzero(free & self._mask[tiles]),
                         np.count_nonzero(free & self._free_m[tiles]),
                         np.count_nonzero(free & self._reach[tiles]),
                         np.count_nonzero(occ & self._thin[tiles])], dtype=np.int64)

    def _refigure(self, tiles: np.ndarray) -> None:
        n = self.n_robots
        nf, no = self._n_free[tiles], self._n_occ[tiles]
        same = (nf == n) | (no == n) | ((nf == 0) & (no == 0))
        m = self._mask[tiles]
        fig = np.column_stack([np.count_nonzero(~same & m, axis=1),
                               np.count_nonzero((nf > 0) & (no > 0) & m, axis=1),
                               np.count_nonzero((nf > 0) & self._reach[tiles], axis=1)])
        self._totals += (fig - self._tile_fig[tiles]).sum(axis=0)
        self._tile_fig[tiles] = fig

    def sample_views(self, t_s: float, views: Sequence[bytes]) -> None:
        """Record every metric for the robots' coarse views at time t_s (id order)."""
        self.sample_changes(t_s, [(None, data) for data in views])

    def sample_changes(self, t_s: float,
                       changes: Sequence[tuple[Sequence[int] | None, bytes]]) -> None:
        """Record every metric at time t_s from what changed, per robot in id order.

        Each robot gives (tiles, views): `tiles` ascending holds every tile whose view
        changed since the robot's previous sample (more is allowed: unchanged tiles are
        dropped by a compare), `views` their coarse views, 64 bytes each; tiles None means
        `views` is the whole view. The same figures as `sample_views` (decision 0910).
        """
        n_tiles = self.tiles_x * self.tiles_y
        if len(changes) != self.n_robots:
            raise UsageError(f"{len(changes)} views; this series has {self.n_robots} robots")
        changed = not self._sampled
        touched = []
        for r, (tiles, data) in enumerate(changes):
            if tiles is None:
                if len(data) != n_tiles * 64:
                    raise UsageError(f"coarse view of {len(data)} bytes; this series needs "
                                     f"{n_tiles * 64} ({n_tiles} tiles)")
                cand = None
                k = n_tiles
            else:
                if len(data) != len(tiles) * 64:
                    raise UsageError(f"{len(data)} bytes of views for {len(tiles)} tiles; "
                                     f"allowed: 64 per tile")
                if not len(tiles):
                    continue
                cand = np.asarray(tiles, dtype=np.intp)
                k = len(cand)
            new_w = np.frombuffer(data, dtype=np.uint64).reshape(k, 8)
            old_w = self._words[r] if cand is None else self._words[r, cand]
            sel = np.flatnonzero((new_w != old_w).any(axis=1))
            if not len(sel):
                continue
            ch = sel if cand is None else cand[sel]
            new = np.frombuffer(data, dtype=np.uint8).reshape(k, 64)[sel]
            old_c, new_c = CLASS_LUT[self._views[r, ch]], CLASS_LUT[new]
            self._views[r, ch] = new
            if not changed and bool((old_c != new_c).any()):
                changed = True
            self._counts[r] += self._terms(new_c, ch) - self._terms(old_c, ch)
            self._n_free[ch] += (new_c == -1).astype(np.int32) - (old_c == -1)
            self._n_occ[ch] += (new_c == 1).astype(np.int32) - (old_c == 1)
            touched.append(ch)
        if touched:
            self._refigure(np.unique(np.concatenate(touched)))
        self._sampled = True
        self._record(t_s, changed)

    def _record(self, t_s: float, changed: bool) -> None:
        ious, ioccs, covs, tfrrs = [], [], [], []
        for occ_p, occ_hit, free_p, free_hit, cov, thin in self._counts.tolist():
            out = []
            for pred, hit, real in ((occ_p, occ_hit, self._n_occ_real),
                                    (free_p, free_hit, self._n_free_real)):
                union = pred + real - hit
                out.append(float(hit) / union if union else 1.0)
            ious.append((out[0] + out[1]) / 2)
            ioccs.append(out[0])
            covs.append(float(cov) / self._n_reach if self._n_reach else 1.0)
            tfrrs.append(float(thin) / self._n_thin if self._n_thin else float("nan"))
        differ, conflict, union_cov = self._totals.tolist()
        self.times_s.append(float(t_s))
        self.iou_mean.append(_mean(ious))
        self.iou_occ.append(_mean(ioccs))
        self.coverage_mean.append(_mean(covs))
        self.coverage_union.append(float(union_cov) / self._n_reach if self._n_reach else 1.0)
        self.tfrr_mean.append(_mean(tfrrs))
        self.differing_cells.append(int(differ))
        self.conflict_cells.append(int(conflict))
        self.changed.append(changed)
