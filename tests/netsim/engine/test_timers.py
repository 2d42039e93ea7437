"""The engine's timer queue runs callbacks exactly where SimPy would have run them as events."""

from heapq import heappush

import numpy as np
import pandas as pd
import pytest
import simpy
from simpy.events import NORMAL

from netsim.engine import (
    ArrayGeometry,
    EngineConfig,
    LogDistance,
    MacConfig,
    Simulation,
    UnitDisk,
    events,
)
from netsim.engine.events import Wake, call_at, timers
from netsim.engine.medium import Medium
from netsim.engine.radio import PROFILES
from netsim.engine.rng import Streams

# Each test runs on the compiled medium and on the reference (conftest.py, decision 0990).
pytestmark = pytest.mark.usefixtures("both_media")


def _as_simpy_events(self, t_us, fn, value=None):
    # The reference: every callback its own SimPy event (the engine before the timer queue).
    if t_us < self.env._now:
        raise ValueError("past")
    heappush(self.env._queue, (t_us, NORMAL, next(self.env._eid), Wake(fn, value)))


def _order(env_ops):
    """Run a mix of timers, SimPy timeouts and a process; return what ran, in order."""
    env = simpy.Environment()
    seen = []

    def cb(ev):
        seen.append(("timer", env.now, ev._value))
        if ev._value % 3 == 0:  # a callback scheduling more, some at the same time
            call_at(env, env.now + (ev._value % 2) * 5, cb, ev._value + 100)

    def proc():
        for k in range(6):
            yield env.timeout(k % 3 * 5)
            seen.append(("proc", env.now, k))
            call_at(env, env.now, cb, 1000 + k)

    rng = np.random.default_rng(3)
    for i, t in enumerate(rng.integers(0, 30, 40).tolist()):
        call_at(env, t, cb, i)
        if i % 7 == 0:
            env.timeout(t).callbacks.append(lambda ev, i=i: seen.append(("timeout", env.now, i)))
    env.process(proc())
    env_ops(env)
    return seen


def test_timers_interleave_with_simpy_events_as_simpy_events_would(monkeypatch):
    def ops(env):
        env.run(until=12)
        env.run(until=13)
        env.run()

    got = _order(ops)
    monkeypatch.setattr(events.Timers, "at", _as_simpy_events)
    want = _order(ops)
    assert len(got) > 60 and got == want


def test_run_until_stops_before_the_timers_of_that_time():
    env = simpy.Environment()
    seen = []
    call_at(env, 10, lambda ev: seen.append(env.now))
    env.run(until=10)
    assert seen == [] and env.now == 10
    env.run(until=11)
    assert seen == [10]


def test_a_time_in_the_past_is_refused():
    env = simpy.Environment()
    env.run(until=5)
    with pytest.raises(ValueError, match="in the past"):
        call_at(env, 4, lambda ev: None)


def test_timers_count_what_ran():
    env = simpy.Environment()
    for t in (3, 1, 2):
        call_at(env, t, lambda ev: None)
    env.run()
    assert timers(env).ran == 3


class _Stub:
    def __init__(self, size):
        self.frame = bytes(size)
        self.heard = 0

    def on_tick(self, now_us):
        return [self.frame]

    def on_frame(self, frame, now_us, rssi_dbm):
        self.heard += 1


def _trace(mac, mac_kw, loss, seed, spread_m, compiled_mac=None):
    rng = np.random.default_rng(seed)
    n = 30
    pos = rng.uniform(0, spread_m, (n, 2))
    cfg = EngineConfig(mac=MacConfig(kind=mac, **mac_kw), loss=loss, seed=seed)
    sim = Simulation(cfg, ArrayGeometry(pos), [_Stub(90) for _ in range(n)],
                     compiled_mac=compiled_mac)
    sim.run(400_000)
    sim.run(900_000)
    return sim.frames_df(), sim.receptions_df(), sim.ticks_df()


@pytest.mark.parametrize("mac,mac_kw,loss,spread_m", [
    # Dense DCF: every frame freezes and resumes most stations' countdowns.
    ("espnow", {}, UnitDisk(range_m=4.0), 1.0),
    ("espnow", {"difs_us": 0, "sense_delay_us": 0, "cw": 3}, UnitDisk(range_m=4.0), 1.0),
    ("espnow", {}, LogDistance(), 8.0),
    ("csma", {"sense_delay_us": 0}, UnitDisk(range_m=2.0), 3.0),
])
def test_a_run_on_the_timer_queue_equals_one_on_simpy_events(monkeypatch, mac, mac_kw, loss,
                                                            spread_m):
    got = _trace(mac, mac_kw, loss, 5, spread_m)
    monkeypatch.setattr(events.Timers, "at", _as_simpy_events)
    want = _trace(mac, mac_kw, loss, 5, spread_m)
    assert len(got[0]) > 100
    for g, w in zip(got, want, strict=True):
        pd.testing.assert_frame_equal(g, w)


def _one_timer_per_resume(self, mac, t_us):
    # The reference: every frozen MAC its own resume timer (the engine before decision 0954).
    mac.token += 1
    self._timer(t_us, self._run_resumes, [(mac, mac.token)])


@pytest.mark.parametrize("mac_kw,spread_m", [
    ({}, 1.0),
    ({}, 4.0),
    ({"difs_us": 0, "sense_delay_us": 0, "cw": 3}, 1.0),
    ({"slot_time_us": 1, "difs_us": 1, "sense_delay_us": 1}, 1.0),
])
def test_batched_dcf_resumes_give_the_run_of_one_timer_per_resume(monkeypatch, mac_kw, spread_m):
    ran = []
    real = Medium._run_resumes

    def counting(self, ev):
        ran.append(len(ev._value))
        real(self, ev)

    # The default DCF of the medium under test (compiled on the compiled medium) first ...
    compiled = _trace("espnow", mac_kw, UnitDisk(range_m=4.0), 7, spread_m)
    monkeypatch.setattr(Medium, "_run_resumes", counting)
    # ... then the reference DcfMac (its resumes go through the medium; the compiled DCF
    # batches as it does: tests/netsim/engine/test_dcf_compiled.py, timer by timer).
    got = _trace("espnow", mac_kw, UnitDisk(range_m=4.0), 7, spread_m, compiled_mac=False)
    batched = list(ran)
    ran.clear()
    monkeypatch.setattr(Medium, "defer_resume", _one_timer_per_resume)
    want = _trace("espnow", mac_kw, UnitDisk(range_m=4.0), 7, spread_m, compiled_mac=False)
    for g, w, c in zip(got, want, compiled, strict=True):
        pd.testing.assert_frame_equal(g, w)
        pd.testing.assert_frame_equal(c, w)
    assert set(ran) == {1} and sum(batched) == len(ran)  # the same resumes, fewer timers
    assert len(batched) < 0.9 * len(ran)


class _Resumer:
    """A ResumeListener with a script: what its resume at each time does (decision 0969)."""

    def __init__(self, name, station, medium, seen, script):
        self.name, self.station, self.token = name, station, 0
        self.medium, self.seen, self.script = medium, seen, script

    def _attempt(self, now_us):
        self.seen.append((now_us, "resume", self.name))
        act = self.script.get(now_us)
        if act is None:
            return
        kind, t_us = act
        if kind == "again":  # wait again (what DcfMac does on a busy carrier)
            self.medium.defer_resume(self, t_us)
        else:  # a countdown ending at t_us, as DcfMac._attempt schedules it
            self.medium.close_resumes_at(t_us)
            self.token += 1
            timers(self.medium.env).at(
                t_us, lambda ev: self.seen.append((self.medium.env.now, "fire", self.name)))


def _resume_order():
    # Three MACs frozen in one step (start_tx's carrier-sense loop, opened here by hand) resume
    # in one batch at 10 on an idle carrier. A waits again until 20, B starts a countdown that
    # ends at exactly 20 (the open batch's time), C then waits until 20 too. As one timer per
    # resume, C's resume at 20 was scheduled after B's countdown end, so it runs after it.
    env = simpy.Environment()
    medium = Medium(env, 3, PROFILES["espnow-v1"], None, Streams(1))
    seen = []
    scripts = {"A": {10: ("again", 20)}, "B": {10: ("fire", 20)}, "C": {10: ("again", 20)}}
    macs = [_Resumer(name, i, medium, seen, scripts[name]) for i, name in enumerate("ABC")]
    medium._resumes = {}
    for mac in macs:
        medium.defer_resume(mac, 10)
    medium._resumes = None
    env.run()
    return seen


def test_a_countdown_end_at_an_open_batchs_time_closes_it(monkeypatch):
    got = _resume_order()
    monkeypatch.setattr(Medium, "defer_resume", _one_timer_per_resume)
    want = _resume_order()
    assert got == want == [
        (10, "resume", "A"), (10, "resume", "B"), (10, "resume", "C"),
        (20, "resume", "A"), (20, "fire", "B"), (20, "resume", "C"),
    ]
    # The case is what makes the two equal: without it C joins the batch opened by A.
    monkeypatch.undo()
    monkeypatch.setattr(Medium, "close_resumes_at", lambda self, t_us: None)
    assert _resume_order()[3:] == [(20, "resume", "A"), (20, "resume", "C"), (20, "fire", "B")]
