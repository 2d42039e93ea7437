"""The compiled medium (`CMedium`, netsim._medium) against the reference `Medium` (0990).

Both media are driven by the same random frame schedule over scripted link sets (receivers
with and without decode probabilities, carrier-sense sets, overlapping frames, a sender that
is still receiving or transmitting), scripted MACs that watch the carrier and stop and start
watching as they are called, per-station sinks and a batch sink; every outcome, count,
callback (in order, with the carrier-sense state it sees), record and final station state
must be equal, with and without SINR capture. Whole runs (DCF, CSMA, Gilbert-Elliott,
capture) must give equal traces.
"""

import numpy as np
import pandas as pd
import pytest
import simpy
from hypothesis import given, settings
from hypothesis import strategies as st

from netsim.engine import ArrayGeometry, EngineConfig, MacConfig, Simulation
from netsim.engine import medium as medium_mod
from netsim.engine.events import call_at
from netsim.engine.links import LinkSet
from netsim.engine.loss import GilbertElliott, LogDistance, UnitDisk
from netsim.engine.medium import CMedium, Medium
from netsim.engine.radio import PROFILES
from netsim.engine.rng import Streams
from netsim.errors import UsageError

from .helpers import BroadcastStub, EpochLinks

pytestmark = pytest.mark.skipif(medium_mod._medium_lib is None,
                                reason="compiled medium netsim._medium not built")


class _Mac:
    """Logs its calls; stops watching at every second onset, watches again at its tx end."""

    def __init__(self, station, medium, log):
        self.station, self.medium, self.log = station, medium, log
        self.onsets = 0

    def on_cs_busy(self, now_us):
        self.onsets += 1
        self.log.append(("busy", self.station, now_us, self.medium.cs_busy_until[self.station]))
        if self.onsets % 2 == 0:
            self.medium.set_watch(self.station, False)

    def on_tx_end(self, now_us):
        self.log.append(("tx_end", self.station, now_us, self.medium.busy(self.station, now_us)))
        self.medium.set_watch(self.station, True)


class _Sink:
    def __init__(self, station, log):
        self.station, self.log = station, log

    def on_frame(self, frame, now_us, rssi_dbm):
        self.log.append(("rx", self.station, now_us, len(frame), rssi_dbm))


class _Batch:
    def __init__(self, log):
        self.log = log

    def on_frames(self, frame, now_us, receivers, outcomes):
        self.log.append(("batch", now_us, len(frame), list(receivers), bytes(outcomes)))


@st.composite
def _schedules(draw):
    n = draw(st.integers(2, 8))
    sets = {}
    others = lambda s: [j for j in range(n) if j != s]  # noqa: E731
    for s in range(n):
        for epoch in range(4):
            rx = sorted(draw(st.sets(st.sampled_from(others(s)))))
            cs = sorted(draw(st.sets(st.sampled_from(others(s)))))
            p_ok = None
            if draw(st.booleans()):
                p_ok = np.array([draw(st.sampled_from([0.0, 0.3, 0.7, 1.0])) for _ in rx])
            rssi = np.array([draw(st.sampled_from([-50.0, -60.0, -63.0, -75.0])) for _ in rx])
            sets[(s, epoch)] = LinkSet(np.array(rx, dtype=np.int64), rssi, p_ok,
                                       np.array(cs, dtype=np.int64))
    frames = draw(st.lists(st.tuples(st.integers(0, 4000), st.integers(0, n - 1),
                                     st.integers(1, 250)), max_size=40))
    frames.sort(key=lambda f: f[0])
    watch = draw(st.lists(st.booleans(), min_size=n, max_size=n))
    batched = sorted(draw(st.sets(st.integers(0, n - 1))))
    gilbert = draw(st.sampled_from([None, GilbertElliott(p=0.3, r=0.4)]))
    seed = draw(st.integers(0, 2**16))
    capture = draw(st.sampled_from([None, None, (6.0, None), (10.0, -100.0), (0.0, -70.0)]))
    return n, sets, frames, watch, batched, gilbert, seed, capture


def _drive(compiled, n, sets, frames, watch, batched, gilbert, seed, capture=None):
    env = simpy.Environment()
    capture_db, noise_dbm = capture or (None, None)
    m = Medium(env, n, PROFILES["espnow-v1"], EpochLinks(sets, 1000), Streams(seed),
               gilbert=gilbert, capture_db=capture_db, noise_dbm=noise_dbm, compiled=compiled)
    assert type(m) is (CMedium if compiled else Medium)
    log = []
    for i in range(n):
        m.macs[i] = _Mac(i, m, log)
        m.sinks[i] = _Sink(i, log)
        m.set_watch(i, watch[i])
    if batched:
        m.set_batch_sink(_Batch(log), batched)
    m.observe(0)

    def start(s, fid, nbytes):
        # With capture a station sends one frame at a time, as the MACs do (the compiled
        # medium's pool holds one signal per station at a receiver).
        if capture is not None and m.tx_until[s] > env.now:
            return
        log.append(("start", s, fid, m.start_tx(s, fid, bytes(nbytes))))

    for fid, (t, s, nbytes) in enumerate(frames):
        call_at(env, t, lambda ev, s=s, fid=fid, nb=nbytes: start(s, fid, nb))
    env.run()
    state = [list(a) for a in (m.tx_until, m.rx_end, m.lock_end, m.cs_busy_until, m.cs_watch)]
    return (log, [a.tolist() for a in m.reception_arrays()], list(m.outcome_counts),
            list(m.delivered_to), m.frame_rx_count, m.observed, state, m.watchers)


@settings(max_examples=200, deadline=None)
@given(_schedules())
def test_the_compiled_medium_gives_the_reference_results(case):
    got = _drive(True, *case)
    want = _drive(False, *case)
    for g, w in zip(got, want, strict=True):
        assert g == w


def test_the_schedule_reaches_every_outcome_and_the_callbacks():
    # Not a vacuous comparison: one dense schedule exercises every outcome code, onsets and
    # batch calls (a check on the generator's reach, on a fixed case).
    rng = np.random.default_rng(3)
    n = 6
    sets = {}
    for s in range(n):
        for epoch in range(4):
            rx = np.array([j for j in range(n) if j != s], dtype=np.int64)
            sets[(s, epoch)] = LinkSet(rx, -50.0 - rx, rng.uniform(0.5, 1.0, len(rx)), rx)
    frames = sorted((int(t), int(s), 60) for t, s in zip(rng.integers(0, 80000, 30),
                                                         rng.integers(0, n, 30), strict=True))
    case = (n, sets, frames, [True] * n, [1, 2], GilbertElliott(p=0.2, r=0.5), 7)
    got = _drive(True, *case)
    assert got == _drive(False, *case)
    counts = got[2]
    assert all(c > 0 for c in counts), counts
    kinds = {e[0] for e in got[0]}
    assert kinds == {"start", "busy", "tx_end", "rx", "batch"}


def _trace(compiled, mac, mac_kw, loss, gilbert, capture_db, seed, spread_m):
    rng = np.random.default_rng(seed)
    n = 20
    pos = rng.uniform(0, spread_m, (n, 2))
    cfg = EngineConfig(mac=MacConfig(kind=mac, **mac_kw), loss=loss, seed=seed, gilbert=gilbert,
                       capture_db=capture_db, sensitivity_dbm=-90.0)

    sim = Simulation(cfg, ArrayGeometry(pos), [BroadcastStub() for _ in range(n)],
                     compiled_medium=compiled)
    assert isinstance(sim.medium, CMedium) == compiled
    sim.run(600_000)
    return (sim.frames_df(), sim.receptions_df(), sim.ticks_df()), sim.summary()


@pytest.mark.parametrize("mac,mac_kw,loss,gilbert,capture_db,spread_m", [
    ("espnow", {}, UnitDisk(range_m=4.0), None, None, 1.0),
    ("espnow", {}, LogDistance(), GilbertElliott(p=0.1, r=0.3), None, 8.0),
    ("csma", {"sense_delay_us": 0}, UnitDisk(range_m=2.0), None, None, 3.0),
    ("aloha", {}, LogDistance(), None, None, 6.0),
    ("aloha", {}, LogDistance(), None, 6.0, 6.0),
    ("espnow", {}, LogDistance(), None, 3.0, 8.0),
])
def test_a_whole_run_on_the_compiled_medium_equals_the_reference(mac, mac_kw, loss, gilbert,
                                                                  capture_db, spread_m):
    got, got_sum = _trace(True, mac, mac_kw, loss, gilbert, capture_db, 5, spread_m)
    want, want_sum = _trace(False, mac, mac_kw, loss, gilbert, capture_db, 5, spread_m)
    assert len(got[1]) > 100 and got_sum["rx_collided"] > 0
    if capture_db is not None:  # the case compares captures: without, other outcomes
        assert _trace(True, mac, mac_kw, loss, gilbert, None, 5, spread_m)[1] != got_sum
    assert got_sum == want_sum
    for g, w in zip(got, want, strict=True):
        pd.testing.assert_frame_equal(g, w)


def test_the_compiled_medium_is_the_default_and_false_forces_the_reference():
    env = simpy.Environment()
    args = (env, 3, PROFILES["espnow-v1"], None, Streams(1))
    assert type(Medium(*args)) is CMedium
    assert type(Medium(*args, capture_db=6.0)) is CMedium
    assert type(Medium(*args, compiled=False)) is Medium
    assert type(Medium(*args, capture_db=6.0, compiled=False)) is Medium


def test_a_station_with_more_frames_on_air_than_the_pool_holds_is_a_clear_error():
    # Three stations: the pool holds 4 signals per receiver; one station overlapping itself
    # five times at station 1 overflows it (no MAC does this).
    rx = np.array([1], dtype=np.int64)
    sets = {(s, e): LinkSet(rx, np.array([-50.0]), None, rx) for s in range(3) for e in range(4)}
    env = simpy.Environment()
    m = Medium(env, 3, PROFILES["espnow-v1"], EpochLinks(sets, 1000), Streams(1), capture_db=6.0)
    for fid in range(4):
        m.start_tx(0, fid, bytes(10))
    with pytest.raises(RuntimeError, match="more than 4 signals present"):
        m.start_tx(0, 4, bytes(10))


def test_compiled_true_without_the_build_says_how_to_build_it(monkeypatch):
    monkeypatch.setattr(medium_mod, "_medium_lib", None)
    args = (simpy.Environment(), 3, PROFILES["espnow-v1"], None, Streams(1))
    assert type(Medium(*args)) is Medium  # the silent fallback
    with pytest.raises(UsageError, match="pip install -e"):
        Medium(*args, compiled=True)
