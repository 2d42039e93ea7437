"""run.stop_after_agreement_s (decision 0963): a run may end once agreement has held.

The stopped run must be the full run cut short: the same frames, samples and consensus
figures up to its end, and the full run's maps must stay agreed from there on (in the settle
phase nothing writes observations, so what held for the hold keeps holding here).
"""

from __future__ import annotations

import pandas as pd
import pytest

from netsim import api
from netsim.errors import UsageError
from netsim.runs.engine_run import run_simulation
from netsim.scenario import apply_dotted

RING = {"swarm.robots": 6, "contacts.window_steps": 1, "swarm.speed_mps": 0.0,
        "stack.impl": "firmware", "run.settle_s": 5.0}


def _run(**extra: object):
    cfg = apply_dotted(api.load("contacts_ring", duration=20.0), {**RING, **extra}, "test")
    return run_simulation(cfg)


def test_a_stopped_run_is_the_full_run_cut_at_its_stop():
    full = _run()
    cut = _run(**{"run.stop_after_agreement_s": 2.0})
    s, f = cut.summary, full.summary
    assert "stopped_at_s" not in f  # no rule, no key: the summary is as before
    stop = s["stopped_at_s"]
    assert stop is not None and 5.0 + 2.0 <= stop < 20.0
    assert s["sim_s"] == stop
    for key in ("consensus_time_s", "state_consensus_time_s", "disagreement_final"):
        assert s[key] == f[key], key
    # the full run stays agreed from the stop to its end: the stop lost no later change
    after = full.timeseries[full.timeseries["t_s"] >= stop]
    assert len(after) > 0 and (after["disagreement"] == 0).all()
    # up to the stop, every sample and frame is the full run's
    cols = ["t_s", "disagreement", "bytes_on_air"]
    pd.testing.assert_frame_equal(cut.timeseries[cols],
                                  full.timeseries[cols].iloc[:len(cut.timeseries)])
    sent = full.packets[full.packets["start_us"] < int(stop * 1e6) - 100_000]
    assert sent["frame_id"].isin(cut.packets["frame_id"]).all()


def test_a_hold_longer_than_the_run_runs_to_the_end():
    s = _run(**{"run.stop_after_agreement_s": 60.0}).summary
    assert s["stopped_at_s"] is None and s["sim_s"] == 20.0


def test_the_rule_needs_a_settle_phase():
    with pytest.raises(UsageError, match=r"run\.stop_after_agreement_s: needs run\.settle_s"):
        apply_dotted(api.load("contacts_ring", duration=20.0),
                     {"run.stop_after_agreement_s": 2.0}, "test")
    with pytest.raises(UsageError, match=r"run\.stop_after_agreement_s"):
        apply_dotted(api.load("contacts_ring", duration=20.0),
                     {"run.settle_s": 5.0, "run.stop_after_agreement_s": 0.0}, "test")
