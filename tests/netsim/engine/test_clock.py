"""Robot tasks: 20 Hz with phase, drift and jitter; compute time; overruns slip the next tick."""

import numpy as np
import pytest

from netsim.engine import (
    ArrayGeometry,
    ComputeCost,
    EngineConfig,
    MacConfig,
    RobotTiming,
    Simulation,
)
from netsim.errors import UsageError


class _Quiet:
    def __init__(self):
        self.ticks = []

    def on_tick(self, now_us):
        self.ticks.append(now_us)
        return [bytes(10)]

    def on_frame(self, frame, now_us, rssi_dbm):
        pass


def _sim(timing, n=4, seed=0):
    agents = [_Quiet() for _ in range(n)]
    cfg = EngineConfig(mac=MacConfig("aloha"), timing=timing, seed=seed)
    pos = np.c_[np.arange(n) * 100.0, np.zeros(n)]  # out of range of each other
    return Simulation(cfg, ArrayGeometry(pos), agents), agents


def test_ticks_follow_each_robots_phase_drift_and_jitter():
    timing = RobotTiming(drift_ppm_max=50.0, jitter_us=300)
    sim, agents = _sim(timing)
    sim.run(10_000_000)
    t = sim.ticks_df()
    for task, agent in zip(sim.tasks, agents, strict=True):
        ticks = np.asarray(agent.ticks)
        k = np.arange(len(ticks))
        nominal = task.phase_us + np.round(k * 50_000 * (1 + task.drift_ppm * 1e-6))
        late = ticks - nominal
        assert late.min() >= 0 and late.max() <= 300
        assert len(ticks) in (199, 200)
    assert len({task.phase_us for task in sim.tasks}) == 4
    assert not t.overrun.any()
    assert (t.slip_us == 0).all()


def test_frames_leave_after_the_compute_time():
    cost = ComputeCost(atop_us=1000, ekf_us=0, pde_us=0, scc_us=0, scc_per_frame_us=0, tfc_us=0)
    sim, agents = _sim(RobotTiming(jitter_us=0, compute=cost), n=1)
    sim.run(1_000_000)
    f = sim.frames_df()
    np.testing.assert_array_equal(f.start_us.to_numpy()[:5], np.asarray(agents[0].ticks[:5]) + 1000)


def test_an_overrun_is_counted_and_the_next_tick_slips():
    cost = ComputeCost(atop_us=70_000, ekf_us=0, pde_us=0, scc_us=0, scc_per_frame_us=0, tfc_us=0)
    sim, agents = _sim(RobotTiming(jitter_us=0, drift_ppm_max=0.0, compute=cost), n=1)
    sim.run(1_000_000)
    t = sim.ticks_df()
    assert t.overrun.all()
    starts = t.start_us.to_numpy()
    np.testing.assert_array_equal(np.diff(starts), 70_000)  # back to back, 70 ms apart
    assert (t.slip_us.to_numpy()[1:] > 0).all()
    assert sim.summary()["overruns"] == len(t)


def test_scc_cost_grows_with_frames_received():
    cost = ComputeCost(atop_us=0, ekf_us=0, pde_us=0, scc_us=0, scc_per_frame_us=100, tfc_us=0)
    agents = [_Quiet() for _ in range(3)]
    cfg = EngineConfig(mac=MacConfig("espnow"), timing=RobotTiming(compute=cost))
    sim = Simulation(cfg, ArrayGeometry(np.zeros((3, 2))), agents)
    sim.run(2_000_000)
    t = sim.ticks_df()
    later = t[t.tick > 2]
    assert set(later.compute_us.tolist()) <= {0, 100, 200, 300, 400}
    assert later.compute_us.mean() == pytest.approx(200, abs=30)  # two neighbours, 1 frame each


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"period_us": 10}, "period_us"),
        ({"jitter_us": 60_000}, "jitter_us"),
        ({"drift_ppm_max": -1.0}, "drift_ppm_max"),
    ],
)
def test_bad_timing_names_the_field(kw, field):
    with pytest.raises(UsageError, match=field):
        RobotTiming(**kw)


def test_bad_compute_cost_names_the_stage():
    with pytest.raises(UsageError, match="atop_us"):
        ComputeCost(atop_us=-5)
