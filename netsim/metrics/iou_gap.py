"""Where a map's IoU is lost: the measurements of the IoU study (issue 18, decision 0959).

The frozen IoU (docs/metrics.md, `netsim.metrics.maps.iou`) is one number; these split it.
Every function takes a classified map (int8 [cy, cx]: -1 free, 0 unknown, +1 occupied) and
the ground truth, like the functions of `maps`; none is a replacement for the frozen figure
and none is ever called by robot code. Each masked or tolerant figure is reported beside the
frozen one, never instead of it.

- `confusion`: inside the evaluation mask, every (truth class, map class) count, with the
  map's occupied cells on true-free ground split into *border* (a true obstacle cell within
  `tol_cells`, Chebyshev) and *ghost* (none: a wall copy drawn where there is no wall).
- `iou_observed`: the frozen IoU over the mask cut to the cells the map knows (not unknown):
  what the IoU would be if coverage were complete and everything else the same.
- `iou_tolerant`: a one-cell tolerance at class borders: a true cell of a class is found when
  the map holds that class within `tol_cells`; a map cell of a class is spurious when no true
  cell of that class lies within `tol_cells`. IoU = found / (true + spurious) per class.
- `ghost_cells` / `without_ghosts`: the map's occupied cells farther than `tol_cells` from any
  true obstacle (anywhere in the map), and the map with them made unknown.
"""

from __future__ import annotations

import numpy as np

from netsim.errors import UsageError
from netsim.metrics.maps import _check as _check_shape
from netsim.metrics.maps import iou_over
from netsim.metrics.truth import Truth


def _check(cls: np.ndarray, truth: Truth, tol_cells: int) -> None:
    _check_shape(cls, truth)
    if not isinstance(tol_cells, int) or isinstance(tol_cells, bool) or tol_cells < 0:
        raise UsageError(f"tol_cells = {tol_cells!r}; allowed: an int >= 0")


def dilate(mask: np.ndarray, cells: int) -> np.ndarray:
    """Return `mask` grown by `cells` in the 8-neighbourhood (a Chebyshev disc), same shape."""
    out = np.asarray(mask, dtype=bool).copy()
    for _ in range(cells):
        grown = out.copy()
        grown[1:, :] |= out[:-1, :]
        grown[:-1, :] |= out[1:, :]
        out = grown
        grown = out.copy()
        grown[:, 1:] |= out[:, :-1]
        grown[:, :-1] |= out[:, 1:]
        out = grown
    return out


def ghost_cells(cls: np.ndarray, truth: Truth, tol_cells: int = 1) -> np.ndarray:
    """Return the map's occupied cells with no true obstacle within `tol_cells` (bool)."""
    _check(cls, truth, tol_cells)
    return (cls == 1) & ~dilate(truth.cls == 1, tol_cells)


def without_ghosts(cls: np.ndarray, truth: Truth, tol_cells: int = 1) -> np.ndarray:
    """Return a copy of the map with its ghost cells (`ghost_cells`) made unknown."""
    out = np.array(cls, dtype=np.int8, copy=True)
    out[ghost_cells(cls, truth, tol_cells)] = 0
    return out


def confusion(cls: np.ndarray, truth: Truth, tol_cells: int = 1) -> dict[str, int]:
    """Count the evaluation mask's cells by (truth, map) class; occupied-on-free split.

    Keys: `occ_occ`, `occ_free`, `occ_unknown` (true obstacle surface held occupied, free,
    unknown), `free_free`, `free_unknown`, `free_occ_border`, `free_occ_ghost` (reachable
    free held occupied within / beyond `tol_cells` of a true obstacle). They sum to the
    mask's size.
    """
    _check(cls, truth, tol_cells)
    m = truth.eval_mask
    t_occ, t_free = (truth.cls == 1) & m, (truth.cls == -1) & m
    p_occ, p_free, p_unk = cls == 1, cls == -1, cls == 0
    near = dilate(truth.cls == 1, tol_cells)

    def n(a: np.ndarray) -> int:
        return int(np.count_nonzero(a))

    return {"occ_occ": n(t_occ & p_occ), "occ_free": n(t_occ & p_free),
            "occ_unknown": n(t_occ & p_unk), "free_free": n(t_free & p_free),
            "free_unknown": n(t_free & p_unk),
            "free_occ_border": n(t_free & p_occ & near),
            "free_occ_ghost": n(t_free & p_occ & ~near)}


def iou_observed(cls: np.ndarray, truth: Truth) -> tuple[float, float, float]:
    """Return (mean, occupied, free) IoU over the evaluation mask cut to the map's known cells.

    The frozen definition otherwise (`maps.iou`; an empty union scores 1).
    """
    _check(cls, truth, 0)
    return iou_over(cls, truth, truth.eval_mask & (cls != 0))


def iou_tolerant(cls: np.ndarray, truth: Truth, tol_cells: int = 1
                 ) -> tuple[float, float, float]:
    """Return (mean, occupied, free) IoU with a `tol_cells` tolerance at class borders.

    Over the evaluation mask, per class c: found = true-c cells with a map-c cell within
    `tol_cells`; spurious = map-c cells with no true-c cell within `tol_cells` (the
    neighbours read over the whole map, wall interiors included: a surface drawn one cell
    into a block is next to the true surface, not "no wall");
    IoU_c = found / (true-c cells + spurious), 1 for an empty denominator. With
    `tol_cells = 0` this is the frozen IoU.
    """
    _check(cls, truth, tol_cells)
    m = truth.eval_mask
    out = []
    for label in (1, -1):
        pred = (cls == label) & m
        real = (truth.cls == label) & m
        found = int(np.count_nonzero(real & dilate(cls == label, tol_cells)))
        spurious = int(np.count_nonzero(pred & ~dilate(truth.cls == label, tol_cells)))
        den = int(np.count_nonzero(real)) + spurious
        out.append(float(found) / den if den else 1.0)
    return (out[0] + out[1]) / 2, out[0], out[1]

