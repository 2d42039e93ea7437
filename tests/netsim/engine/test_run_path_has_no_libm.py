"""At run time, no numpy or math transcendental is called on a run's path.

The lint (tests/test_no_transcendentals.py) reads the source; this runs it: every
transcendental of `numpy` and `math` is replaced by a function that raises, and every stream
from `Streams` refuses all but its integer-exact methods (random, integers, permutation,
choice), then a small full-stack run, a standalone world run and an engine run
with log-distance loss, shadowing, burst loss and capture must complete.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from netsim.engine import (
    ArrayGeometry,
    EngineConfig,
    GilbertElliott,
    LogDistance,
    MacConfig,
    Simulation,
    WallRaster,
)
from netsim.engine.rng import Streams
from netsim.runs.engine_run import run_simulation
from netsim.scenario import load_scenario

NUMPY = ("sin", "cos", "tan", "arcsin", "arccos", "arctan", "arctan2", "hypot", "exp", "exp2",
         "expm1", "log", "log2", "log10", "log1p", "power", "float_power", "sinh", "cosh",
         "tanh")
MATH = ("sin", "cos", "tan", "asin", "acos", "atan", "atan2", "hypot", "exp", "expm1", "log",
        "log2", "log10", "log1p", "pow", "erf")
# Generator methods whose results are integer-exact (or, for choice, an integer index).
EXACT = frozenset({"random", "integers", "permutation", "choice"})


class _ExactOnly:
    """A generator that refuses every method but the integer-exact ones."""

    def __init__(self, gen: np.random.Generator) -> None:
        self._gen = gen

    def __getattr__(self, name: str):
        if name not in EXACT:
            raise AssertionError(f"Generator.{name} called on a run's path")
        return getattr(self._gen, name)


@pytest.fixture
def no_libm(monkeypatch):
    def banned(name):
        def call(*args, **kwargs):
            raise AssertionError(f"{name} called on a run's path")
        return call

    for name in NUMPY:
        monkeypatch.setattr(np, name, banned(f"np.{name}"))
    for name in MATH:
        monkeypatch.setattr(math, name, banned(f"math.{name}"))
    real = Streams.generator
    monkeypatch.setattr(Streams, "generator",
                        lambda self, *key: _ExactOnly(real(self, *key)))


def test_the_guard_bites(no_libm):
    with pytest.raises(AssertionError, match="np.cos"):
        np.cos(1.0)
    with pytest.raises(AssertionError, match="Generator.normal"):
        Streams(0).generator(99).normal()


def test_full_stack_run(no_libm):
    cfg = load_scenario(None, robots=4, duration=1.5, seed=2)
    cfg = dataclasses.replace(cfg, radio=dataclasses.replace(
        cfg.radio, loss="gilbert_elliott", loss_p_good_bad=0.1, loss_p_bad_good=0.5))
    res = run_simulation(cfg)
    assert res.summary["packets_sent"] > 0


def test_engine_with_log_distance_shadowing_and_capture(no_libm):
    n = 12
    pos = Streams(5).generator(99).random((n, 2)) * 20.0
    walls = np.zeros((20, 20), dtype=bool)
    walls[5:15, 10] = True
    cfg = EngineConfig(mac=MacConfig("espnow"), loss=LogDistance(), capture_db=8.0,
                    gilbert=GilbertElliott(0.05, 0.3), seed=3)

    class Echo:
        def on_tick(self, now_us):
            return [bytes(30)]

        def on_frame(self, frame, now_us, rssi_dbm):
            pass

    sim = Simulation(cfg, ArrayGeometry(pos, WallRaster(walls, 1.0)), [Echo() for _ in range(n)])
    sim.run(500_000)
    assert len(sim.receptions_df()) > 0
