"""The incremental update meter gives exactly the old meter's results (decision 0875).

Both meters are fed the same event stream, from seeded runs of both stacks (the meter is
swapped for a tee inside `run_simulation`) and from hypothesis-generated streams with views
that rise, fall and repeat; the summary keys and the per-update table must be equal, value
for value, and so must the live figures a run samples (tiles differing, open updates).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st

from netsim.cstack.binding import available
from netsim.metrics import consensus
from netsim.metrics.consensus import UpdateMeter, coarse_bytes, foremost_arrivals
from netsim.runs import engine_run
from netsim.scenario import load_scenario, with_overrides

from .oracle_update_meter import OracleUpdateMeter, oracle_foremost_arrivals
from .recording_feed import RecordingFeed


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    return type(a) is type(b) and a == b


def assert_same_results(new: tuple[dict[str, Any], pd.DataFrame],
                        old: tuple[dict[str, Any], pd.DataFrame]) -> None:
    (s_new, t_new), (s_old, t_old) = new, old
    assert list(s_new) == list(s_old)
    for k in s_old:
        assert _same(s_new[k], s_old[k]), (k, s_new[k], s_old[k])
    pd.testing.assert_frame_equal(t_new, t_old, check_exact=True)


class Tee:
    """Feeds an UpdateMeter and the oracle alike; checks the live figures at every read."""

    results: list[tuple[Any, Any]] = []

    def __init__(self, n_robots: int, n_tiles: int, max_tracked: int) -> None:
        self.new = UpdateMeter(n_robots, n_tiles, max_tracked)
        self.old = OracleUpdateMeter(n_robots, n_tiles, max_tracked)
        self.partial = 0  # reads the new meter got as (some tiles, their views)

    def _live(self) -> None:
        assert self.new.n_differing == self.old.n_differing
        assert self.new.open_updates == self.old.open_updates
        assert self.new.agreed_since_us == self.old.agreed_since_us
        assert self.new.updates_seen == self.old.updates_seen
        assert sorted(self.new.tracked) == sorted(self.old.tracked)

    def before_tick(self, robot: int, t_us: int, data: bytes) -> None:
        self.new.before_tick(robot, t_us, data)
        self.old.before_tick(robot, t_us, data)
        self._live()

    def after_tick(self, robot: int, t_us: int, data: bytes) -> None:
        self.new.after_tick(robot, t_us, data)
        self.old.after_tick(robot, t_us, data)
        self._live()

    # A run feeds the meter what changed (decision 0910); the oracle reads the node's whole
    # view itself (the nodes of the run's RecordingFeed).
    def before_tick_changes(self, robot: int, t_us: int, tiles: Any, views: bytes) -> None:
        self.new.before_tick_changes(robot, t_us, tiles, views)
        self.old.before_tick(robot, t_us, coarse_bytes(RecordingFeed.nodes[robot]))
        self.partial += tiles is not None
        self._live()

    def after_tick_changes(self, robot: int, t_us: int, tiles: Any, views: bytes) -> None:
        self.new.after_tick_changes(robot, t_us, tiles, views)
        self.old.after_tick(robot, t_us, coarse_bytes(RecordingFeed.nodes[robot]))
        self.partial += tiles is not None
        self._live()

    def settle(self, t_us: int, views: list[bytes]) -> None:
        self.new.settle(t_us, views)
        self.old.settle(t_us, views)

    @property
    def n_differing(self) -> int:
        return self.new.n_differing

    @property
    def open_updates(self) -> int:
        return self.new.open_updates

    def finish(self, *args: Any) -> tuple[dict[str, Any], pd.DataFrame]:
        got = self.new.finish(*args)
        Tee.results.append((got, self.old.finish(*args)))
        return got


def _run_teed(monkeypatch: pytest.MonkeyPatch, cfg: Any, max_tracked: int) -> None:
    Tee.results = []
    tees: list[Tee] = []

    def make(n: int, tiles: int) -> Tee:
        tees.append(Tee(n, tiles, max_tracked))
        return tees[-1]

    monkeypatch.setattr(engine_run, "UpdateMeter", make)
    monkeypatch.setattr(engine_run, "ChangeFeed", RecordingFeed)
    engine_run.run_simulation(cfg)
    assert len(Tee.results) == 1
    assert tees[0].partial > 0  # the run fed the meter from the changed sets
    new, old = Tee.results[0]
    assert new[0]["updates_tracked"] > 0
    assert_same_results(new, old)


CASES = {
    "python-default-8r": (lambda: load_scenario(None, robots=8, duration=3, seed=0), 20_000),
    "python-thinned": (lambda: load_scenario(None, robots=8, duration=3, seed=1), 40),
    "logodds-mean": (lambda: with_overrides(load_scenario(None, robots=6, duration=3, seed=5),
                                            mapper="logodds", merge="mean"), 20_000),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_recorded_runs_give_the_oracles_results(monkeypatch, name):
    make, max_tracked = CASES[name]
    _run_teed(monkeypatch, make(), max_tracked)


@pytest.mark.skipif(not available(), reason="firmware binding not built")
@pytest.mark.parametrize("max_tracked", [20_000, 64])
def test_a_firmware_run_gives_the_oracles_results(monkeypatch, max_tracked):
    _run_teed(monkeypatch, load_scenario(None, robots=8, duration=3, seed=2,
                                         stack="firmware"), max_tracked)


# ---- generated streams -------------------------------------------------------------------
# A few byte values per cell, so views often repeat, dominate, fall and cross.
CELL = st.sampled_from([0x00, 0x01, 0x10, 0x11, 0x21, 0x12, 0x22, 0xF0, 0x0F])


@st.composite
def streams(draw: st.DrawFn) -> tuple[int, int, int, list[tuple[int, int, int, bytes]],
                                      np.ndarray, int | None]:
    n = draw(st.integers(1, 4))
    tiles = draw(st.integers(1, 2))
    max_tracked = draw(st.integers(2, 9))
    events = []
    t = 0
    views = [bytearray(tiles * 64) for _ in range(n)]
    for _ in range(draw(st.integers(0, 80))):
        t += draw(st.integers(0, 3)) * 1000
        r = draw(st.integers(0, n - 1))
        kind = draw(st.integers(0, 1))
        # change a few cells of the robot's view (or none), or copy another robot's view
        if draw(st.booleans()):
            for _ in range(draw(st.integers(0, 3))):
                views[r][draw(st.integers(0, tiles * 64 - 1))] = draw(CELL)
        else:
            views[r][:] = views[draw(st.integers(0, n - 1))]
        events.append((kind, r, t, bytes(views[r])))
    k = draw(st.integers(0, 12))
    rows = [(draw(st.integers(0, n - 1)), draw(st.integers(0, n - 1)),
             draw(st.integers(0, t + 1000)), draw(st.integers(0, 400))) for _ in range(k)]
    deliveries = np.array([(s, r, d, d + a) for s, r, d, a in rows], dtype=np.int64)
    settle = draw(st.none() | st.integers(0, len(events)))
    return n, tiles, max_tracked, events, deliveries.reshape(-1, 4), settle


def _frames(deliveries: np.ndarray) -> tuple[pd.DataFrame, pd.DataFrame]:
    k = len(deliveries)
    packets = pd.DataFrame({"frame_id": np.arange(k), "sender": deliveries[:, 0],
                            "enqueue_us": deliveries[:, 2], "start_us": deliveries[:, 2],
                            "airtime_us": deliveries[:, 3] - deliveries[:, 2]})
    receptions = pd.DataFrame({"frame_id": np.arange(k), "receiver": deliveries[:, 1],
                               "outcome": ["delivered"] * k})
    return packets, receptions


@given(streams(), st.sampled_from([1, 2, 2048]), st.booleans(), st.randoms(use_true_random=False))
def test_generated_streams_give_the_oracles_results(case, block, as_changes, rnd):
    """Both meters fed the same stream: whole views, or (as_changes) the new meter fed the
    changed tiles plus some unchanged ones and their views, now and then the whole view
    (decision 0910), the oracle always the whole view."""
    n, tiles, max_tracked, events, deliveries, settle = case
    tee = Tee(n, tiles, max_tracked)
    last = [bytes(tiles * 64)] * n
    for i, (kind, r, t, data) in enumerate(events):
        if settle == i:
            tee.settle(t, last)
        if not as_changes:
            (tee.after_tick if kind else tee.before_tick)(r, t, data)
        else:
            cand: list[int] | None = None
            views = data
            if rnd.random() >= 0.2:
                cand = [k for k in range(tiles)
                        if data[k * 64:k * 64 + 64] != last[r][k * 64:k * 64 + 64]
                        or rnd.random() < 0.3]
                views = b"".join(data[k * 64:k * 64 + 64] for k in cand)
            feed = tee.new.after_tick_changes if kind else tee.new.before_tick_changes
            feed(r, t, cand, views)
            (tee.old.after_tick if kind else tee.old.before_tick)(r, t, data)
            tee._live()
        last[r] = data
    Tee.results = []
    end_us = (events[-1][2] if events else 0) + 5000
    with pytest.MonkeyPatch.context() as mp:  # finish's tables in blocks of `block` updates
        mp.setattr(consensus, "FINISH_BLOCK_UPDATES", block)
        tee.finish(*_frames(deliveries), end_us, 110)
    new, old = Tee.results[0]
    assert_same_results(new, old)


@given(streams(), st.lists(st.tuples(st.integers(0, 3), st.integers(0, 5000)), max_size=8))
def test_foremost_arrivals_are_the_oracles(case, queries):
    n, _tiles, _mt, _events, deliveries, _settle = case
    queries = sorted({(i % n, t) for i, t in queries} | {(0, 0)})
    want = oracle_foremost_arrivals(n, deliveries, queries)
    # the C sweep (decision 0967) and the Python one; zero-airtime frames are drawn too
    for compiled in (True, False):
        got = foremost_arrivals(n, deliveries, queries, compiled=compiled)
        assert got.keys() == want.keys()
        for k in want:
            assert got[k].tolist() == want[k].tolist()
