"""The medium's per-frame cost in engine events: one per frame, whatever the receivers."""

import numpy as np
import pytest

import netsim.engine.medium as medium_mod
from netsim.engine import LogDistance

from .helpers import small_sim

# Each test runs on the compiled medium and on the reference (conftest.py, decision 0990).
pytestmark = pytest.mark.usefixtures("both_media")


@pytest.mark.parametrize("capture_db", [None, 10.0])
def test_the_medium_schedules_one_event_per_frame_and_the_run_at_most_three(
        monkeypatch, capture_db):
    scheduled = []
    real = medium_mod.call_at

    def counting(env, t_us, fn, value=None):
        scheduled.append(t_us)
        real(env, t_us, fn, value)

    monkeypatch.setattr(medium_mod, "call_at", counting)
    rng = np.random.default_rng(4)
    pos = rng.uniform(0, 3, (12, 2))  # everyone hears everyone: many receivers per frame
    loss = LogDistance(sigma_db=0.0, floor_dbm=-200.0, cs_threshold_dbm=0.0)
    sim = small_sim(pos, loss=loss, capture_db=capture_db)
    for s in range(12):
        sim.add_traffic(s, np.sort(rng.integers(0, 400_000, 30)), bytes(40))
    eid0 = next(sim.env._eid)
    sim.run(1_000_000)
    events = next(sim.env._eid) - eid0 - 1
    frames = sim.frames_df()
    sent = int((frames.status == "sent").sum())
    assert sent == 360 and len(scheduled) == sent  # the medium: one event per frame
    assert (frames.n_receivers == 11).all()
    # ALOHA: the frame's arrival at the MAC, and the medium's end of frame.
    assert events <= 3 * sent
