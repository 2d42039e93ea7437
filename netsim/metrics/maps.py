"""Map-quality metrics (docs/metrics.md defines each): IoU, coverage, TFRR, disagreement.

Every function takes classified maps (int8 [cy, cx]: -1 free, 0 unknown, +1 occupied, as
``Node.classify()`` returns) and the ground truth; none of them is ever called by robot code.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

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
    _check(cls, truth)
    m = truth.eval_mask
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
