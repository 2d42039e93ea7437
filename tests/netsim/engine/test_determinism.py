"""One seed gives byte-identical traces; another seed gives different ones."""

import numpy as np
import pandas as pd

from netsim.engine import (
    ArrayGeometry,
    EngineConfig,
    GilbertElliott,
    LogDistance,
    MacConfig,
    Simulation,
    WallRaster,
)


class _Echo:
    def __init__(self, i):
        self.i = i
        self.seen = []

    def on_tick(self, now_us):
        return [bytes([self.i]) * (20 + len(self.seen) % 50)]

    def on_frame(self, frame, now_us, rssi_dbm):
        self.seen.append((now_us, frame[0], round(rssi_dbm, 6)))


def _run(seed, mac="espnow"):
    n = 25
    pos = np.random.default_rng(99).uniform(0, 30, (n, 2))
    walls = np.zeros((30, 30), dtype=bool)
    walls[10:20, 15] = True
    geo = ArrayGeometry(pos, WallRaster(walls, 1.0))
    cfg = EngineConfig(
        mac=MacConfig(mac),
        loss=LogDistance(),
        gilbert=GilbertElliott(0.05, 0.3),
        capture_db=8.0,
        seed=seed,
    )
    agents = [_Echo(i) for i in range(n)]
    sim = Simulation(cfg, geo, agents)

    # Robots move: the world rewrites the positions every 100 ms.
    def world(env):
        k = 0
        while True:
            yield env.timeout(100_000)
            k += 1
            geo.set_positions(pos + 0.5 * np.sin(k * 0.3 + np.arange(n))[:, None])

    sim.env.process(world(sim.env))
    sim.run(2_000_000)
    return sim, agents


def _same(a, b):
    pd.testing.assert_frame_equal(a.frames_df(), b.frames_df())
    pd.testing.assert_frame_equal(a.receptions_df(), b.receptions_df())
    pd.testing.assert_frame_equal(a.ticks_df(), b.ticks_df())


def test_same_seed_identical_traces():
    for mac in ("espnow", "csma-ca-154"):
        a, agents_a = _run(3, mac)
        b, agents_b = _run(3, mac)
        _same(a, b)
        assert [x.seen for x in agents_a] == [x.seen for x in agents_b]
        assert len(a.receptions_df()) > 1000
        assert a.frames_df().to_csv().encode() == b.frames_df().to_csv().encode()


def test_different_seeds_differ():
    a, _ = _run(3)
    b, _ = _run(4)
    assert not a.ticks_df().equals(b.ticks_df())
    assert not a.receptions_df().equals(b.receptions_df())


def test_running_in_pieces_gives_the_same_trace_as_one_run():
    a, _ = _run(5)
    n = 25
    pos = np.random.default_rng(99).uniform(0, 30, (n, 2))
    # Same setup as _run but advanced in uneven pieces.
    walls = np.zeros((30, 30), dtype=bool)
    walls[10:20, 15] = True
    geo = ArrayGeometry(pos, WallRaster(walls, 1.0))
    cfg = EngineConfig(
        mac=MacConfig("espnow"),
        loss=LogDistance(),
        gilbert=GilbertElliott(0.05, 0.3),
        capture_db=8.0,
        seed=5,
    )
    b = Simulation(cfg, geo, [_Echo(i) for i in range(n)])

    def world(env):
        k = 0
        while True:
            yield env.timeout(100_000)
            k += 1
            geo.set_positions(pos + 0.5 * np.sin(k * 0.3 + np.arange(n))[:, None])

    b.env.process(world(b.env))
    for t in (1, 333_333, 333_333, 1_000_000, 1_999_999, 2_000_000):
        b.run(t)
    _same(a, b)
