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
- `thin_outer_wall` / `thin_split`: the thin cells of the outer wall (the thin components
  touching the map's edge) and the rest (interior thin features); TFRR over each, and the true
  obstacle cells held free per class (outer wall, interior thin, other), decision 1016.
- `ghost_cells` / `without_ghosts`: the map's occupied cells farther than `tol_cells` from any
  true obstacle (anywhere in the map), and the map with them made unknown (optionally only
  those inside a given mask, e.g. `near_points` of the robots' sampled positions: the cells
  a robot's body stood on, where a ghost is a neighbour mapped as an obstacle).
"""

from __future__ import annotations

import numpy as np

from netsim.errors import UsageError
from netsim.metrics.maps import _check as _check_shape
from netsim.metrics.maps import iou_over
from netsim.metrics.truth import CELL_M, Truth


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


def obstacle_distance_counts(cls: np.ndarray, truth: Truth, max_cells: int = 6) -> list[int]:
    """Count the map's occupied cells by Chebyshev distance to the nearest true obstacle.

    Entry d (0..max_cells) counts those at distance d, the last entry those farther: a wall
    copy offset by drift sits at a small distance (2-3 cells), a neighbour mapped as an
    obstacle in open floor anywhere.
    """
    _check(cls, truth, max_cells)
    occ = cls == 1
    seen = np.zeros_like(occ)
    out = []
    for d in range(max_cells + 1):
        near = dilate(truth.cls == 1, d)
        out.append(int(np.count_nonzero(occ & near & ~seen)))
        seen |= near
    out.append(int(np.count_nonzero(occ & ~seen)))
    return out


def without_ghosts(cls: np.ndarray, truth: Truth, tol_cells: int = 1,
                   only: np.ndarray | None = None) -> np.ndarray:
    """Return a copy of the map with its ghost cells (`ghost_cells`) made unknown.

    `only`: a bool mask of the map's shape; then only the ghost cells inside it.
    """
    g = ghost_cells(cls, truth, tol_cells)
    if only is not None:
        if only.shape != g.shape:
            raise UsageError(f"only: mask of shape {only.shape}; allowed: the map's {g.shape}")
        g &= only
    out = np.array(cls, dtype=np.int8, copy=True)
    out[g] = 0
    return out


def near_points(shape: tuple[int, int], points_m: np.ndarray, radius_m: float,
                cell_m: float = CELL_M) -> np.ndarray:
    """Return the cells [cy, cx] whose centre lies within radius_m of any point (map metres).

    `points_m`: (..., 2) map-frame positions (the arena's lower-left corner is 0), e.g. a
    run's sampled true positions minus the arena's origin.
    """
    if not radius_m >= 0:
        raise UsageError(f"radius_m = {radius_m}; allowed: >= 0")
    h, w = shape
    out = np.zeros(shape, dtype=bool)
    cx = (np.arange(w) + 0.5) * cell_m
    cy = (np.arange(h) + 0.5) * cell_m
    r2 = radius_m * radius_m
    for x, y in np.asarray(points_m, dtype=float).reshape(-1, 2).tolist():
        x0, x1 = (int(np.searchsorted(cx, x - radius_m, side="left")),
                  int(np.searchsorted(cx, x + radius_m, side="right")))
        y0, y1 = (int(np.searchsorted(cy, y - radius_m, side="left")),
                  int(np.searchsorted(cy, y + radius_m, side="right")))
        if x0 >= x1 or y0 >= y1:
            continue
        dx = cx[x0:x1] - x
        dy = cy[y0:y1] - y
        dx2, dy2 = dx * dx, dy * dy  # products, not pow (decision 0801)
        out[y0:y1, x0:x1] |= (dy2[:, None] + dx2[None, :]) <= r2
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



def thin_outer_wall(truth: Truth) -> np.ndarray:
    """Return the thin cells of the outer wall (bool [cy, cx]).

    Those are the 8-connected thin components that touch the map's edge; the other thin
    cells are the interior thin features.

    docs/metrics.md counts the outer walls as thin, and on `clutter_40` they are three
    quarters of the thin cells (decision 0998); this split is reported beside the frozen
    TFRR, never instead of it.
    """
    thin = np.asarray(truth.thin, dtype=bool)
    edge = np.zeros_like(thin)
    edge[0, :] = edge[-1, :] = True
    edge[:, 0] = edge[:, -1] = True
    cur = thin & edge
    while True:  # grow within the thin cells until nothing joins (a flood, 8-connected)
        nxt = dilate(cur, 1) & thin
        if np.array_equal(nxt, cur):
            return cur
        cur = nxt


def thin_split(cls: np.ndarray, truth: Truth,
               outer: np.ndarray | None = None) -> dict[str, float]:
    """Return the TFRR split into outer wall and interior, and obstacle cells held free.

    Keys: `tfrr_outer`, `tfrr_interior` (share of that class's thin cells held occupied; nan
    for an empty class), `thin_outer_cells`, `thin_interior_cells` (the class sizes),
    `outer_held_free`, `interior_held_free` (thin cells of the class the map holds free) and
    `other_occ_held_free` (the true obstacle surface cells of the evaluation mask that are
    not thin, held free): the three held-free counts sum to `confusion`'s `occ_free`.
    `outer`: `thin_outer_wall(truth)`, when the caller has it (it depends on the truth only).
    """
    _check(cls, truth, 0)
    if outer is None:
        outer = thin_outer_wall(truth)
    thin = np.asarray(truth.thin, dtype=bool)
    inner = thin & ~outer
    held_occ, held_free = cls == 1, cls == -1

    def n(a: np.ndarray) -> int:
        return int(np.count_nonzero(a))

    n_out, n_in = n(outer), n(inner)
    other = (truth.cls == 1) & truth.eval_mask & ~thin
    return {"tfrr_outer": n(outer & held_occ) / n_out if n_out else float("nan"),
            "tfrr_interior": n(inner & held_occ) / n_in if n_in else float("nan"),
            "thin_outer_cells": float(n_out), "thin_interior_cells": float(n_in),
            "outer_held_free": float(n(outer & held_free)),
            "interior_held_free": float(n(inner & held_free)),
            "other_occ_held_free": float(n(other & held_free))}
