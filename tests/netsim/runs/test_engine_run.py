"""The full-stack run: the world, robots on the engine, observers, one summary."""

import numpy as np
import pandas as pd
import pytest

from netsim.runs.engine_run import run_simulation
from netsim.scenario import load_scenario

SUMMARY_KEYS = {
    "robots", "seed", "sim_s", "wall_s", "real_time_factor", "iou", "tfrr", "coverage",
    "disagreement_final", "consensus_time_s", "packet_bytes_p50", "packet_bytes_p95",
    "packet_bytes_max", "packets_sent", "packets_delivered", "collisions", "measured_B_s",
    "pose_error_cm", "pose_error_cm_mean", "mask_precision", "mask_recall",
}


def _small(**kw):
    kw.setdefault("robots", 4)
    kw.setdefault("duration", 2.0)
    return load_scenario(None, **kw)


@pytest.fixture(scope="module")
def run_a():
    return run_simulation(_small(seed=3))


def test_summary_has_the_documented_keys_and_sane_values(run_a):
    s = run_a.summary
    assert SUMMARY_KEYS <= set(s)
    assert s["robots"] == 4 and s["seed"] == 3 and s["sim_s"] == 2.0
    # 4 robots x 20 Hz x 2 s, one frame per tick (a pose beacon even with no records).
    assert s["packets_sent"] == 160
    assert 12 <= s["packet_bytes_p50"] <= s["packet_bytes_max"] <= 110
    assert 0.0 <= s["iou"] <= 1.0 and 0.0 < s["coverage"] <= 1.0
    assert s["packets_delivered"] > 0
    assert sum(s["frames_rejected"].values()) == 0
    # Robots start at their true pose and hold still for the 1 s gyro calibration, so the
    # estimate can only have drifted while driving the second second: well under a body.
    assert 0.0 < s["pose_error_cm"] < 5.0 and 0.0 < s["pose_error_cm_mean"] <= s["pose_error_cm"]
    assert s["mask_precision"] is None or 0.0 <= s["mask_precision"] <= 1.0


def test_timeseries_and_traces(run_a):
    ts = run_a.timeseries
    assert list(ts["t_s"]) == [1.0, 2.0]
    for col in ("iou", "coverage", "tfrr", "disagreement", "bytes_on_air", "energy_j"):
        assert col in ts
    assert ts["bytes_on_air"].is_monotonic_increasing
    assert ts["energy_j"].is_monotonic_increasing and ts["energy_j"].iloc[-1] > 0
    assert len(run_a.packets) == 160 and set(run_a.packets["sender"]) == {0, 1, 2, 3}
    assert len(run_a.maps) == 4 and run_a.maps[0].dtype == np.int8


def test_same_seed_same_bytes_different_seed_differs(run_a):
    again = run_simulation(_small(seed=3))
    pd.testing.assert_frame_equal(run_a.packets, again.packets)
    pd.testing.assert_frame_equal(run_a.receptions, again.receptions)
    pd.testing.assert_frame_equal(run_a.timeseries.drop(columns=[]), again.timeseries)
    for a, b in zip(run_a.maps, again.maps, strict=True):
        assert np.array_equal(a, b)
    other = run_simulation(_small(seed=4))
    assert not run_a.packets["start_us"].equals(other.packets["start_us"])


def test_recorded_commands_give_identical_trajectories_for_another_mapper(run_a):
    from netsim.scenario import with_overrides

    cfg = with_overrides(_small(seed=3), mapper="bresenham")
    own = run_simulation(cfg)
    driven = run_simulation(cfg, drive=run_a.commands)
    assert run_a.commands.shape == (40, 4, 2)  # 2 s of 50 ms physics steps
    assert np.array_equal(driven.trajectory, run_a.trajectory)
    assert np.array_equal(driven.commands, run_a.commands)
    # Without the recording the bresenham robots steer from their own maps.
    assert not np.array_equal(own.commands, run_a.commands)


def test_a_recording_of_the_wrong_shape_is_refused(run_a):
    from netsim.errors import UsageError

    with pytest.raises(UsageError, match="drive"):
        run_simulation(_small(seed=3, robots=5), drive=run_a.commands)


def test_the_float_reference_filter_runs_on_the_same_trajectories(run_a):
    """ekf_factory + drive: the float EKF sees the very motion and noise the Q16.16 one saw."""
    from netsim_protocol.ekf import FloatEkf

    ref = run_simulation(_small(seed=3), drive=run_a.commands, ekf_factory=FloatEkf)
    assert np.array_equal(ref.trajectory, run_a.trajectory)
    fixed_err, float_err = run_a.summary["pose_error_cm"], ref.summary["pose_error_cm"]
    # The two filters differ by quantisation only: far below a 2 cm cell.
    assert abs(fixed_err - float_err) < 0.2
    assert "pose_error_cm" in ref.timeseries


def test_robots_explore_map_and_their_filters_read_the_map():
    # Moved here from the standalone loop's tests when that loop was deleted (decision 0808).
    from netsim_protocol.ekf import FixedEkf

    from netsim.scenario import with_overrides

    filters = []

    def keep(*args):
        filters.append(FixedEkf(*args))
        return filters[-1]

    cfg = _small(seed=2, duration=8.0)
    atop = run_simulation(cfg, sample_every_s=2.0, ekf_factory=keep)
    ts = atop.timeseries
    assert list(ts["t_s"]) == [2.0, 4.0, 6.0, 8.0]
    assert ts["coverage"].iloc[-1] > ts["coverage"].iloc[0] > 0
    assert ts["iou"].iloc[-1] > ts["iou"].iloc[0]
    assert 0 < ts["battery_soc"].iloc[-1] < 1
    assert len(filters) == 4 and sum(f.updates_applied for f in filters) > 0
    # The paper's claim in miniature: on the very same trajectories, endpoint lobes and
    # protection keep more thin-feature cells than plain Bresenham carving.
    plain = run_simulation(with_overrides(cfg, mapper="bresenham"), sample_every_s=2.0,
                           drive=atop.commands)
    assert np.array_equal(plain.trajectory, atop.trajectory)
    assert atop.summary["tfrr"] > plain.summary["tfrr"]


def test_a_pose_oracle_is_the_pose_the_robot_sends():
    from netsim_protocol import fixed as fx
    from netsim_protocol.codec import decode_packet

    from netsim.runs.swarm import build_swarm

    swarm = build_swarm(_small(robots=2, seed=4))
    agent = swarm.agents[1]
    agent.pose_oracle = lambda i: (fx.from_float(123.4), fx.from_float(56.7), 0)
    frames = agent.on_tick(50_000)
    assert (agent.last_pose.x_cm, agent.last_pose.y_cm) == (123, 57)
    assert decode_packet(frames[0]).pose == agent.last_pose
