"""End to end: World + EKF + sensing + Node + TFC at 20 Hz with ideal delivery."""

import numpy as np
import pytest

from netsim.errors import UsageError
from netsim.metrics.truth import map_tiles
from netsim.world.arena import randomized_clutter_arena
from netsim.world.demo import node_factory, replay_mappers, run_standalone, summary

ARENA = randomized_clutter_arena(5, 1.2, 1.2, 3, 6)


@pytest.fixture(scope="module")
def run():
    return run_standalone(ARENA, 4, 8.0, 2, node_factory("atop"), record=True,
                          sample_every_s=2.0)


def test_robots_map_explore_and_exchange(run):
    m = run.maps
    assert m.times_s == [2.0, 4.0, 6.0, 8.0]
    assert m.coverage_mean[-1] > m.coverage_mean[0] > 0
    assert m.iou_mean[-1] > m.iou_mean[0]
    assert all(node.frames_applied > 0 for node in run.nodes)
    assert all(sum(node.rejected.values()) == 0 for node in run.nodes)
    # One frame per robot per tick, within the default budget.
    assert run.traffic.tx_frames.tolist() == [run.ticks] * 4
    assert 12 <= run.traffic.bytes_per_packet() <= 110
    # The estimator stays within a few cells of the truth with map updates on.
    assert run.pose_error_cm[-1] < 6.0
    assert sum(e.updates_applied for e in run.ekfs) > 0
    s = summary(run)
    assert 0 < s["battery_soc"] < 1


def test_same_seed_same_bytes(run):
    again = run_standalone(ARENA, 4, 8.0, 2, node_factory("atop"), sample_every_s=2.0)
    assert [n.grid.state() for n in again.nodes] == [n.grid.state() for n in run.nodes]
    assert np.array_equal(again.world.poses_m(), run.world.poses_m())
    other = run_standalone(ARENA, 4, 2.0, 3, node_factory("atop"), sample_every_s=2.0)
    assert not np.array_equal(other.world.poses_m(), run.world.poses_m())


def test_replay_scores_mappers_on_the_same_trajectory(run):
    rep = replay_mappers(run.recording, run.truth, map_tiles(ARENA),
                         {name: node_factory(name) for name in ("atop", "bresenham", "logodds")},
                         sample_every_s=2.0)
    assert sorted(rep) == ["atop", "bresenham", "logodds"]
    # Replaying the recorded beams through ATOP reproduces the live run exactly.
    assert rep["atop"].iou_mean == run.maps.iou_mean
    assert rep["atop"].tfrr_mean == run.maps.tfrr_mean
    # The paper's claim in miniature: endpoint lobes + protection keep more thin-feature
    # cells than plain Bresenham carving on the very same beams.
    assert rep["atop"].tfrr_mean[-1] > rep["bresenham"].tfrr_mean[-1]


def test_bad_arguments_name_themselves():
    with pytest.raises(UsageError, match="n_robots"):
        run_standalone(ARENA, 0, 1.0, 0, node_factory())
    with pytest.raises(UsageError, match="duration_s"):
        run_standalone(ARENA, 1, 0.0, 0, node_factory())
    with pytest.raises(UsageError, match="gyro_calibration_s"):
        run_standalone(ARENA, 1, 1.0, 0, node_factory(), gyro_calibration_s=1.0)
    with pytest.raises(UsageError, match="radio_range_m"):
        run_standalone(ARENA, 1, 1.0, 0, node_factory(), radio_range_m=0)


def test_oracle_pose_source_sends_the_true_pose():
    res = run_standalone(ARENA, 2, 1.0, 4, node_factory("atop"), record=True,
                         pose_source="truth", gyro_calibration_s=0.0)
    true = res.world.poses_m()
    for i, pose in enumerate(res.recording.poses[-1]):
        assert (pose.x_cm, pose.y_cm) == (round(true[i, 0] * 100), round(true[i, 1] * 100))
    with pytest.raises(UsageError, match="pose_source"):
        run_standalone(ARENA, 1, 1.0, 0, node_factory(), pose_source="gps")
