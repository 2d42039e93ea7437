"""The measurement-only true-pose variant of a run (`map_at_true_pose`, decision 0959)."""

import math

import numpy as np
import pytest
from netsim_protocol import fixed as fx

from netsim.runs import engine_run
from netsim.runs.engine_run import run_simulation, true_pose_oracle
from netsim.scenario import load_scenario


class _World:
    def __init__(self, poses):
        self.poses = np.array(poses, dtype=float)

    def poses_m(self):
        return self.poses.copy()


def test_the_oracle_gives_the_filters_frame_in_q16():
    w = _World([[1.25, 2.5, 0.5], [0.1, 0.2, 3.5], [0.3, 0.4, -7.0]])
    o = true_pose_oracle(w, (0.5, 1.0))
    assert o(0) == (fx.from_float(75.0), fx.from_float(150.0), fx.from_float(50.0))
    # headings wrapped into [-pi, pi) like FixedEkf's, in crad
    assert o(1)[2] == fx.from_float((3.5 - 2 * math.pi) * 100)
    assert o(2)[2] == fx.from_float((-7.0 + 2 * math.pi) * 100)
    w.poses[0, 0] = 2.25  # read now, not when made
    assert o(0)[0] == fx.from_float(175.0)


@pytest.fixture(scope="module")
def base():
    cfg = load_scenario(None, robots=4, duration=3.0, seed=5, stack="firmware")
    return cfg, run_simulation(cfg)


def test_true_pose_mapping_keeps_the_trajectories_and_calls_the_oracle(base, monkeypatch):
    cfg, today = base
    calls = []

    def counting(world, origin_m):
        inner = true_pose_oracle(world, origin_m)

        def oracle(i):
            calls.append(i)
            return inner(i)
        return oracle

    monkeypatch.setattr(engine_run, "true_pose_oracle", counting)
    tp = run_simulation(cfg, drive=today.commands, map_at_true_pose=True)
    assert np.array_equal(tp.trajectory, today.trajectory)
    assert len(calls) >= 4 * 50 and set(calls) == {0, 1, 2, 3}  # every robot, every tick


def test_the_oracle_is_where_the_robots_map(base, monkeypatch):
    """A deliberately wrong oracle (10 cm off) moves every map: the maps follow the oracle."""
    cfg, today = base

    def shifted(world, origin_m):
        inner = true_pose_oracle(world, origin_m)

        def oracle(i):
            x, y, th = inner(i)
            return x + fx.from_float(10.0), y, th
        return oracle

    monkeypatch.setattr(engine_run, "true_pose_oracle", shifted)
    off = run_simulation(cfg, drive=today.commands, map_at_true_pose=True)
    assert np.array_equal(off.trajectory, today.trajectory)
    assert off.summary["iou"] < today.summary["iou"] - 0.01
    assert all(not np.array_equal(a, b) for a, b in zip(off.maps, today.maps, strict=True))
