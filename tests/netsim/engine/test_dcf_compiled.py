"""The compiled DCF (`CDcfMac`, nc_dcf.c, decision 1004) against the reference `DcfMac`.

Both MACs run on the compiled medium over random scripted link sets and random frame
arrivals with random DCF timings (DIFS and sensing delay down to 0, 1 us slots, CW down to
0, short queues): every backoff draw (station, value, time), every engine timer run (time,
engine counter, what it is), every frame's start and status, every reception and the final
countdown state must be equal. The counter is the timers' tie-break, so equal sequences mean
the compiled path scheduled the reference's timers in the reference's order. Whole runs of
the engine compare the traces (and the Python medium with the reference MAC).
"""

import numpy as np
import pandas as pd
import pytest
import simpy
from hypothesis import given, settings
from hypothesis import strategies as st

from netsim.engine import ArrayGeometry, EngineConfig, MacConfig, Simulation, events
from netsim.engine import medium as medium_mod
from netsim.engine.events import call_at
from netsim.engine.links import LinkSet
from netsim.engine.loss import LogDistance, UnitDisk
from netsim.engine.mac import CDcfMac, CompiledDcf, DcfMac, make_mac
from netsim.engine.medium import CMedium, Medium
from netsim.engine.radio import PROFILES
from netsim.engine.rng import MAC, BufferedUniform, Streams
from netsim.engine.trace import FrameLog, frames_frame
from netsim.errors import UsageError

from .helpers import BroadcastStub, EpochLinks

pytestmark = pytest.mark.skipif(medium_mod._medium_lib is None,
                                reason="compiled medium netsim._medium not built")

#: What each timer is, by its callback's name, the same on both paths.
_KIND = {"_run_resumes": "resume", "_run_batch": "resume", "_fire": "fire", "_go": "go",
         "_end": "end"}


class _Draws:
    """A station's backoff stream that logs every draw."""

    def __init__(self, rng, station, env, log):
        self.rng, self.station, self.env, self.log = rng, station, env, log

    def integers(self, high):
        v = self.rng.integers(high)
        self.log.append(("draw", self.station, int(self.env.now), v))
        return v


@st.composite
def _cases(draw):
    n = draw(st.integers(2, 8))
    sets = {}
    for s in range(n):
        others = [j for j in range(n) if j != s]
        for epoch in range(4):
            rx = sorted(draw(st.sets(st.sampled_from(others))))
            # Carrier sense usually reaches the receivers, sometimes more or fewer stations.
            cs = sorted(set(rx) | draw(st.sets(st.sampled_from(others))))
            if draw(st.booleans()):
                cs = sorted(draw(st.sets(st.sampled_from(others))))
            p_ok = None
            if draw(st.booleans()):
                p_ok = np.array([draw(st.sampled_from([0.0, 0.5, 1.0])) for _ in rx])
            sets[(s, epoch)] = LinkSet(np.array(rx, dtype=np.int64), np.full(len(rx), -60.0),
                                       p_ok, np.array(cs, dtype=np.int64))
    # Some arrivals share a time, so that countdowns end together (a frame start at the very
    # end of another station's countdown: it sends too).
    times = st.one_of(st.integers(0, 8000), st.sampled_from([0, 500, 1000, 3000]))
    arrivals = draw(st.lists(st.tuples(times, st.integers(0, n - 1), st.integers(1, 200)),
                             max_size=60))
    arrivals.sort(key=lambda a: a[0])
    cfg = MacConfig(kind="espnow", queue_frames=draw(st.sampled_from([1, 2, 8])),
                    sense_delay_us=draw(st.sampled_from([0, 1, 20])),
                    difs_us=draw(st.sampled_from([0, 1, 50])),
                    slot_time_us=draw(st.sampled_from([1, 9, 20])),
                    cw=draw(st.sampled_from([0, 1, 3, 31])))
    return n, sets, arrivals, cfg, draw(st.integers(0, 2**16))


def _drive(compiled_mac, n, sets, arrivals, cfg, seed, monkeypatch, compiled_medium=True):
    monkeypatch.setattr(CompiledDcf, "trace_cap", 100_000)
    env = simpy.Environment()
    streams = Streams(seed)
    m = Medium(env, n, PROFILES["espnow-v1"], EpochLinks(sets, 2000), streams,
               compiled=compiled_medium)
    log = []
    flog = FrameLog()
    macs = []
    for i in range(n):
        mac = make_mac(i, cfg, m, flog, _Draws(BufferedUniform(streams.generator(MAC, i)), i,
                                                env, log), compiled=compiled_mac)
        assert type(mac) is (CDcfMac if compiled_mac else DcfMac)
        m.macs[i] = mac
        macs.append(mac)
    real_pop = events.heappop
    timers_run = []
    stale = [0]

    def logging_pop(heap):
        top = real_pop(heap)
        if len(top) == 4:  # a timer (t_us, eid, fn, value); guards are (t_us, eid)
            name = getattr(top[2], "__name__", "?")
            owner = getattr(top[2], "__self__", None)
            if name == "_fire" and top[3] != owner.token:
                stale[0] += 1  # a frozen countdown end: it does nothing (the C path drops it)
            else:
                timers_run.append((top[0], top[1], _KIND.get(name, name)))
        return top

    monkeypatch.setattr(events, "heappop", logging_pop)

    def arrive(s, nbytes):
        fid = flog.new(s, nbytes, int(env.now), m.airtime_us(nbytes), bytes(nbytes))
        macs[s].enqueue(fid, bytes(nbytes), int(env.now))

    for t, s, nbytes in arrivals:
        call_at(env, t, lambda ev, s=s, nb=nbytes: arrive(s, nb))
    env.run()
    monkeypatch.undo()
    if compiled_mac:
        # The DCF's timers run in C: the engine's loop merged them with its own by key.
        timers_run += [(t, e, ("resume", "fire")[k]) for t, e, k in m.dcf.traced()]
        ran, removed = m.dcf.counts()
        assert ran == sum(k in ("resume", "fire") for _t, _e, k in timers_run)
        stale[0] = removed
    # Every timer runs in key order (time, engine counter at scheduling) on both paths.
    timers_run.sort()
    state = []
    for mac in macs:
        if compiled_mac:
            slots, start, fire_at, pos, pending = mac.dcf.state(mac.station)
            state.append((slots, start, fire_at))
            assert pos == pending == -1  # the run ended: no DCF timer is left
        else:
            state.append((getattr(mac, "slots_left", 0), getattr(mac, "count_start", 0),
                          getattr(mac, "fire_at", 0)))
    frames = frames_frame(flog, m.frame_rx_count)
    return (log, frames, [a.tolist() for a in m.reception_arrays()], list(m.outcome_counts),
            state, [bool(x) for x in m.cs_watch], next(env._eid), timers_run, stale[0])


@settings(max_examples=150, deadline=None)
@given(_cases())
def test_the_compiled_dcf_gives_the_reference_draws_timers_and_frames(case):
    with pytest.MonkeyPatch.context() as mp:
        got = _drive(True, *case, mp)
    with pytest.MonkeyPatch.context() as mp:
        want = _drive(False, *case, mp)
    assert got[0] == want[0]
    pd.testing.assert_frame_equal(got[1], want[1])
    for g, w in zip(got[2:], want[2:], strict=True):
        assert g == w


def test_the_cases_reach_freezes_repeat_waits_batches_and_stale_countdowns(monkeypatch):
    # Not a vacuous comparison: a dense fixed case freezes countdowns, waits again, shares
    # resume timers and leaves countdown ends stale (counted on the reference).
    n = 6
    rx = {s: np.array([j for j in range(n) if j != s], dtype=np.int64) for s in range(n)}
    sets = {(s, e): LinkSet(rx[s], np.full(n - 1, -60.0), None, rx[s])
            for s in range(n) for e in range(4)}
    arrivals = [(t, s, 100) for t in range(0, 6000, 500) for s in range(n)]
    cfg = MacConfig(kind="espnow")
    ran = {"batches": [], "attempts": 0, "stale": 0}
    real_run, real_attempt, real_fire = Medium._run_resumes, DcfMac._attempt, DcfMac._fire

    # Named as the methods they wrap: the timer log names a timer by its callback.
    def _run_resumes(self, ev):
        ran["batches"].append(len(ev._value))
        real_run(self, ev)

    def _attempt(self, now_us):
        ran["attempts"] += 1
        real_attempt(self, now_us)

    def _fire(self, ev):
        ran["stale"] += ev._value != self.token
        real_fire(self, ev)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Medium, "_run_resumes", _run_resumes)
        mp.setattr(DcfMac, "_attempt", _attempt)
        mp.setattr(DcfMac, "_fire", _fire)
        want = _drive(False, n, sets, arrivals, cfg, 3, monkeypatch)
    assert max(ran["batches"]) > 1 and ran["stale"] > 10 and want[-1] == ran["stale"]
    assert ran["attempts"] > len(ran["batches"])  # repeat waits (resumes that wait again)
    got = _drive(True, n, sets, arrivals, cfg, 3, monkeypatch)
    assert got[0] == want[0]
    pd.testing.assert_frame_equal(got[1], want[1])
    assert got[2:] == want[2:]


def _trace(compiled_medium, compiled_mac, mac_kw, loss, seed, spread_m):
    rng = np.random.default_rng(seed)
    n = 20
    pos = rng.uniform(0, spread_m, (n, 2))
    cfg = EngineConfig(mac=MacConfig(kind="espnow", **mac_kw), loss=loss, seed=seed)

    sim = Simulation(cfg, ArrayGeometry(pos), [BroadcastStub() for _ in range(n)],
                     compiled_medium=compiled_medium, compiled_mac=compiled_mac)
    assert all(type(m) is (CDcfMac if compiled_mac else DcfMac) for m in sim.macs)
    sim.run(300_000)
    sim.run(500_000)
    return (sim.frames_df(), sim.receptions_df(), sim.ticks_df()), sim.summary()


@pytest.mark.parametrize("mac_kw,loss,spread_m", [
    ({}, UnitDisk(range_m=4.0), 1.0),
    ({"difs_us": 0, "sense_delay_us": 0, "cw": 3}, UnitDisk(range_m=4.0), 1.0),
    ({"slot_time_us": 1, "difs_us": 1, "sense_delay_us": 1}, UnitDisk(range_m=2.0), 3.0),
    ({}, LogDistance(), 8.0),
])
def test_a_whole_run_with_the_compiled_dcf_equals_the_reference(mac_kw, loss, spread_m):
    got, got_sum = _trace(True, True, mac_kw, loss, 5, spread_m)
    want, want_sum = _trace(True, False, mac_kw, loss, 5, spread_m)
    python, python_sum = _trace(False, False, mac_kw, loss, 5, spread_m)
    assert len(got[0]) > 100 and got_sum["rx_collided"] > 0
    assert got_sum == want_sum == python_sum
    for g, w, p in zip(got, want, python, strict=True):
        pd.testing.assert_frame_equal(g, w)
        pd.testing.assert_frame_equal(g, p)


def test_the_compiled_dcf_is_the_default_on_the_compiled_medium_and_false_forces_the_reference():
    pos = np.array([[0.0, 0.0], [1.0, 0.0]])
    cfg = EngineConfig(mac=MacConfig(kind="espnow"))
    assert all(type(m) is CDcfMac for m in Simulation(cfg, ArrayGeometry(pos), [None] * 2).macs)
    assert all(type(m) is DcfMac for m in Simulation(cfg, ArrayGeometry(pos), [None] * 2,
                                                     compiled_mac=False).macs)
    # The reference medium takes the reference DCF by default; compiled=True needs CMedium.
    assert all(type(m) is DcfMac for m in Simulation(cfg, ArrayGeometry(pos), [None] * 2,
                                                     compiled_medium=False).macs)
    with pytest.raises(UsageError, match="needs the compiled medium"):
        Simulation(cfg, ArrayGeometry(pos), [None] * 2, compiled_medium=False,
                   compiled_mac=True)


def test_one_medium_takes_one_dcf_configuration():
    env = simpy.Environment()
    m = Medium(env, 2, PROFILES["espnow-v1"], None, Streams(1))
    assert isinstance(m, CMedium)
    streams = Streams(1)
    make_mac(0, MacConfig(kind="espnow"), m, FrameLog(),
             BufferedUniform(streams.generator(MAC, 0)))
    with pytest.raises(UsageError, match="one MAC configuration per medium"):
        make_mac(1, MacConfig(kind="espnow", cw=7), m, FrameLog(),
                 BufferedUniform(streams.generator(MAC, 1)))
    with pytest.raises(UsageError, match="station 5"):
        m.dcf.state(5)
