"""The scan's compiled body test (netsim._world `nw_bodies`) against numpy, bit for bit.

The numpy reference tests only the beams within a window around each other body's bearing
(an atan2); C tests every beam, which gives the same nearest entries and ids because a body
at least 2 r away is never more than 30 degrees off a beam that meets it (decision 1008).
Here both run on random swarms (bodies at any distance from 2 r up, touching ones exactly at
2 r, bodies stacked on a line so entries tie, 1 to 360 beams) and on whole worlds' scans.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from netsim.engine import detmath_np as dnp
from netsim.world import world as W
from netsim.world.arena import open_arena

pytestmark = pytest.mark.skipif(W._cw_lib is None, reason="netsim._world not built")

R_M = 0.025


@st.composite
def swarms(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, int, float]:
    """Poses of robots none of which overlap, and a beam count and range."""
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    beams = draw(st.sampled_from([1, 2, 3, 4, 6, 8, 12, 16, 90, 360]))
    n = draw(st.integers(2, 14))
    kind = draw(st.sampled_from(["random", "touching", "line", "grid"]))
    if kind == "touching":  # a chain of bodies exactly 2 r apart along x or y
        along = np.arange(n) * (2 * R_M)
        xy = np.column_stack([along, np.zeros(n)]) if rng.random() < 0.5 else \
            np.column_stack([np.zeros(n), along])
    elif kind == "line":  # bodies behind each other: entries of one beam tie or shadow
        xy = np.column_stack([np.arange(n) * 0.06, np.zeros(n)])
        xy[1::2, 1] = rng.choice([0.0, 0.01, -0.01], xy[1::2, 1].shape)
    elif kind == "grid":
        side = int(math.ceil(math.sqrt(n)))
        xy = np.array([(i % side, i // side) for i in range(n)], dtype=float) * 0.05
    else:
        xy = rng.uniform(0, 0.4, (n, 2))
    heading = rng.uniform(-math.pi, math.pi, n)
    axis = rng.random(n) < 0.4
    heading[axis] = rng.integers(-4, 5, int(axis.sum())) * (math.pi / 4)
    pose = np.column_stack([xy, heading])
    max_range = draw(st.sampled_from([0.3, 0.1, 0.05]))
    return pose, rng.random((n, beams)), beams, max_range


def _no_overlap(pose: np.ndarray) -> bool:
    ii, _ = W._pairs_within_np(pose[:, :2], 2 * R_M)
    return ii.size == 0


@settings(max_examples=300, deadline=None)
@given(swarms())
def test_compiled_body_test_equals_numpy(case: tuple[np.ndarray, np.ndarray, int, float]
                                         ) -> None:
    pose, u, beams, max_range = case
    if not _no_overlap(pose):
        return
    n = len(pose)
    angles = np.arange(beams) * (2 * math.pi / beams)
    bs, bc = dnp.sincos(angles)
    h_sin, h_cos = dnp.sincos(pose[:, 2])
    dir_x = h_cos[:, None] * bc[None, :] - h_sin[:, None] * bs[None, :]
    dir_y = h_sin[:, None] * bc[None, :] + h_cos[:, None] * bs[None, :]
    ii, jj = W._pairs_within_np(pose[:, :2], max_range + R_M)
    rows, others = np.concatenate([ii, jj]), np.concatenate([jj, ii])
    if not rows.size:
        return
    ex = pose[others, 0] - pose[rows, 0]
    ey = pose[others, 1] - pose[rows, 1]
    # Wall ranges: max range, random, and some exactly at a body's entry (ties with the wall).
    wall = np.where(u < 0.5, max_range, u * max_range)
    results = []
    for fn in (W._bodies_np, W._bodies_c):
        who = np.full((n, beams), -1, dtype=np.int64)
        best = fn(rows, others, ex, ey, pose[rows, 2], dir_x, dir_y, wall, R_M, who)
        results.append((best, who))
    (b0, w0), (b1, w1) = results
    assert b0.tobytes() == b1.tobytes()
    assert w0.tolist() == w1.tolist()
    # Again with the walls set to the bodies' nearest entries: ties with the wall never win.
    wall2 = np.where(b0 < wall, b0, wall)
    for fn in (W._bodies_np, W._bodies_c):
        who = np.full((n, beams), -1, dtype=np.int64)
        best = fn(rows, others, ex, ey, pose[rows, 2], dir_x, dir_y, wall2, R_M, who)
        results.append((best, who))
    (b2, w2), (b3, w3) = results[2:]
    assert b2.tobytes() == b3.tobytes() and w2.tolist() == w3.tolist()
    assert (w2 == -1).all()


def test_whole_scans_equal_numpy(monkeypatch: pytest.MonkeyPatch) -> None:
    # A cluster in an open room, scanned as the run does (scan_all) and one robot alone.
    arena = open_arena(1.0, 1.0)
    side = np.arange(6) * 0.07 + 0.3
    xy = np.array([(x, y) for y in side for x in side])
    heading = np.random.default_rng(3).uniform(-math.pi, math.pi, len(xy))
    poses = np.column_stack([xy, heading])
    scans = []
    for fn in (W._bodies_np, W._bodies_c):
        monkeypatch.setattr(W, "_bodies", fn)
        world = W.World(arena, poses, 5)
        r, h = world.scan_all()
        one = world.scan(7)
        scans.append((r.tobytes(), h.tolist(), world.last_scan_who.tolist(), one[0].tobytes()))
    assert scans[0] == scans[1]
    assert any(v >= 0 for row in scans[0][2] for v in row)  # bodies were hit
