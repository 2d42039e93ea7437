"""The IoU study's measurements (netsim.metrics.iou_gap, decision 0959)."""

import numpy as np
import pytest

from netsim.errors import UsageError
from netsim.metrics.iou_gap import (
    confusion,
    dilate,
    ghost_cells,
    iou_observed,
    iou_tolerant,
    near_points,
    obstacle_distance_counts,
    thin_outer_wall,
    thin_split,
    without_ghosts,
)
from netsim.metrics.maps import iou
from netsim.metrics.truth import build_truth

from .walled_arena import walled_arena


def _truth():
    # 48 x 48 cm at 1 cm: 2 cm walls, a 1 cm pole, an 8 x 8 cm block, an open middle.
    return build_truth(walled_arena(48, 30), np.array([[0.2, 0.05]]))


def _perfect(t):
    return np.where(t.eval_mask, t.cls, 0).astype(np.int8)


def test_tolerance_zero_is_the_frozen_iou_on_random_maps():
    t = _truth()
    rng = np.random.default_rng(5)
    for _ in range(20):
        cls = rng.integers(-1, 2, size=t.cls.shape).astype(np.int8)
        assert iou_tolerant(cls, t, 0) == iou(cls, t)
        # a tolerance never lowers a class's figure
        tol, frozen = iou_tolerant(cls, t, 1), iou(cls, t)
        assert tol[1] >= frozen[1] and tol[2] >= frozen[2]


def test_a_one_cell_shift_is_forgiven_by_the_tolerance_and_two_are_not():
    t = _truth()
    p = _perfect(t)
    assert iou(p, t) == (1.0, 1.0, 1.0) and iou_tolerant(p, t) == (1.0, 1.0, 1.0)
    def shifted(k):
        # everything drawn k cells to the right of the truth, the outer walls kept in place
        out = np.roll(p, k, axis=1)
        out[:, :k] = p[:, :k]
        out[:, -k:] = p[:, -k:]
        return out

    one = shifted(1)
    assert iou(one, t)[1] < 0.8
    assert iou_tolerant(one, t)[1] == 1.0
    two = shifted(2)
    assert iou_tolerant(two, t)[1] < 0.9
    assert iou_tolerant(two, t, 2)[1] == 1.0


def test_ghosts_are_occupied_cells_off_every_true_obstacle():
    t = _truth()
    p = _perfect(t)
    p[12, 20] = 1  # open floor, far from any wall: a ghost (a drifted copy)
    p[5, 6] = 1  # next to the pole's cell (5, 5): a border error, not a ghost
    g = ghost_cells(p, t)
    assert np.count_nonzero(g) == 1 and g[12, 20]
    c = confusion(p, t)
    assert c["free_occ_ghost"] == 1 and c["free_occ_border"] == 1
    assert sum(c.values()) == int(np.count_nonzero(t.eval_mask))
    fixed = without_ghosts(p, t)
    assert fixed[12, 20] == 0 and fixed[5, 6] == 1 and p[12, 20] == 1  # a copy
    assert iou(fixed, t)[1] > iou(p, t)[1]
    assert np.count_nonzero(ghost_cells(p, t, 10)) == 0


def test_confusion_names_the_lost_cells():
    t = _truth()
    p = _perfect(t)
    p[t.reachable & (np.arange(p.shape[1])[None, :] >= 12)] = 0  # the right part unseen
    p[0, 6] = -1  # a wall cell held free
    c = confusion(p, t)
    assert c["occ_free"] == 1 and c["free_unknown"] > 0
    assert c["free_occ_border"] == c["free_occ_ghost"] == 0
    assert sum(c.values()) == int(np.count_nonzero(t.eval_mask))


def test_observed_cells_only_ignores_what_the_map_does_not_know():
    t = _truth()
    p = _perfect(t)
    p[:, 12:] = 0
    assert iou(p, t)[0] < 0.6
    assert iou_observed(p, t) == (1.0, 1.0, 1.0)
    p[4, 4] = 1  # a wrong cell it does know still counts
    assert iou_observed(p, t)[1] < 1.0


def test_dilate_is_a_chebyshev_disc():
    m = np.zeros((7, 7), dtype=bool)
    m[3, 3] = True
    assert np.count_nonzero(dilate(m, 1)) == 9
    assert np.count_nonzero(dilate(m, 2)) == 25
    assert np.array_equal(dilate(m, 0), m)


@pytest.mark.parametrize("tol", [-1, 1.5, True])
def test_a_bad_tolerance_is_refused_by_name(tol):
    t = _truth()
    with pytest.raises(UsageError, match="tol_cells"):
        iou_tolerant(_perfect(t), t, tol)


def test_a_map_of_another_shape_is_refused():
    t = _truth()
    with pytest.raises(UsageError, match="map shape"):
        confusion(np.zeros((3, 3), dtype=np.int8), t)


def test_near_points_marks_the_cells_of_a_disc():
    m = near_points((10, 10), np.array([[0.05, 0.05]]), 0.021)
    # centres at 0.01 + 0.02 k: within 2.1 cm of (5, 5) cm are (3, 5), (5, 3), (5, 5), (5, 7),
    # (7, 5): cells (1, 2), (2, 1), (2, 2), (2, 3), (3, 2)
    assert {tuple(c) for c in np.argwhere(m).tolist()} == {(1, 2), (2, 1), (2, 2), (2, 3),
                                                           (3, 2)}
    assert not near_points((10, 10), np.array([[5.0, 5.0]]), 0.02).any()
    with pytest.raises(UsageError, match="radius_m"):
        near_points((4, 4), np.zeros((1, 2)), -1.0)


def test_ghosts_can_be_removed_inside_a_mask_only():
    t = _truth()
    p = _perfect(t)
    p[12, 20] = p[12, 8] = 1  # two ghosts
    only = np.zeros_like(t.eval_mask)
    only[12, 20] = True
    out = without_ghosts(p, t, only=only)
    assert out[12, 20] == 0 and out[12, 8] == 1
    with pytest.raises(UsageError, match="only"):
        without_ghosts(p, t, only=np.zeros((2, 2), dtype=bool))


def test_occupied_cells_are_counted_by_their_distance_to_the_truth():
    t = _truth()
    p = _perfect(t)
    n_true = int(np.count_nonzero(p == 1))
    p[5, 7] = 1  # 2 cells from the pole (5, 5)
    p[12, 8] = 1  # open floor: 7 cells from the pole and the block, 8 from the wall
    counts = obstacle_distance_counts(p, t, 4)
    assert len(counts) == 6 and sum(counts) == n_true + 2
    assert counts[0] == n_true and counts[2] == 1
    assert counts[1] == 0 and np.count_nonzero(ghost_cells(p, t)) == 2


def test_the_thin_split_separates_the_outer_wall_from_the_pole():
    t = _truth()
    outer = thin_outer_wall(t)
    # the 1 cm pole (coarse cell (5, 5)) is the only interior thin feature; the block is not
    inner = t.thin & ~outer
    assert np.argwhere(inner).tolist() == [[5, 5]]
    assert outer.sum() == t.thin.sum() - 1 and not outer[5, 5]
    p = _perfect(t)
    s = thin_split(p, t)
    assert s["tfrr_outer"] == 1.0 and s["tfrr_interior"] == 1.0
    assert s["thin_interior_cells"] == 1.0 and s["thin_outer_cells"] == float(outer.sum())
    # the pole held free: the interior figure falls to 0, the outer wall's stays
    q = p.copy()
    q[5, 5] = -1
    s = thin_split(q, t)
    assert s["tfrr_interior"] == 0.0 and s["tfrr_outer"] == 1.0
    assert s["interior_held_free"] == 1.0 and s["outer_held_free"] == 0.0
    # one outer wall cell and one surface cell of the block held free as well: each counted
    # in its class, and the three classes sum to the confusion's occupied-held-free
    wall = tuple(np.argwhere(outer)[5])
    block = tuple(np.argwhere((t.cls == 1) & t.eval_mask & ~t.thin)[0])
    q[wall] = -1
    q[block] = -1
    s = thin_split(q, t)
    assert (s["outer_held_free"], s["interior_held_free"], s["other_occ_held_free"]) == (
        1.0, 1.0, 1.0)
    assert s["tfrr_outer"] == (outer.sum() - 1) / outer.sum()
    assert confusion(q, t)["occ_free"] == 3
