"""The settle phase stops mapping but not driving (decision 0900).

Once the maps stop changing, a frontier can never resolve, so a robot that kept steering to
one would park on it and freeze the contacts. In the settle phase the controller wanders:
no frontier goal, repulsion, separation and cohesion still steer.
"""

import numpy as np
import pytest

from netsim.runs.engine_run import run_simulation
from netsim.scenario import load_scenario


def _speeds(stack: str, robots: int, duration_s: float, settle_s: float) -> np.ndarray:
    cfg = load_scenario(None, sets=[("run.settle_s", settle_s, "--set")], robots=robots,
                        duration=duration_s, seed=1, stack=stack)
    return np.abs(run_simulation(cfg).commands[..., 0])  # (steps, robots) |v|


def test_robots_keep_their_speed_in_the_settle_phase():
    # Default room, 8 robots: exploring 3-6 s against settled 9-12 s. Before 0900 the settled
    # mean fell to about 0.6 of the exploring one (robots parked on frontiers).
    v = _speeds("firmware", 8, 12.0, 6.0)
    per_s = v.shape[0] // 12
    exploring = v[3 * per_s:6 * per_s].mean()
    settled = v[9 * per_s:12 * per_s].mean()
    assert settled >= 0.9 * exploring, (settled, exploring)
    assert (v[9 * per_s:].max(axis=0) > 1e-3).all()  # every robot still moves


@pytest.mark.parametrize("settle_s", [1.0])
def test_settle_phase_commands_identical_in_both_stacks(settle_s):
    py = _speeds("python", 4, 3.0, settle_s)
    fw = _speeds("firmware", 4, 3.0, settle_s)
    assert np.array_equal(py, fw)
