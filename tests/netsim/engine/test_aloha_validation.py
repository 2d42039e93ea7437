"""Pure and slotted ALOHA against the closed forms, and the fast path against the engine."""

import math

import numpy as np
import pytest

from netsim.engine.channel import ChannelConfig, engine_frames, fast_frames, run_channel

LOADS = [0.1, 0.25, 0.5, 1.0, 1.5, 2.0]


def _duration_s(throughput: float, frame_us: int, rel_sigma: float = 0.006) -> float:
    # The success count is close to Poisson (the offered count is Poisson and successes are
    # a thinning of it), so its relative error is 1 / sqrt(successes): ask for enough
    # successes that rel_sigma = 0.6 %, and 3 % is 5 sigma.
    successes = 1.0 / rel_sigma**2
    return successes * frame_us / throughput / 1e6


@pytest.mark.parametrize("load", LOADS)
def test_pure_aloha_within_3_percent_of_g_exp_minus_2g(load):
    # 2000 senders: the finite-population bias e^(2G/N) - 1 is 0.2 % at G = 2.
    base = ChannelConfig(mac="aloha", nodes=2000, load=load, queue_frames=1000)
    dur = _duration_s(load * math.exp(-2 * load), base.frame_time_us)
    res = run_channel(
        ChannelConfig(mac="aloha", nodes=2000, load=load, duration_s=dur, queue_frames=1000, seed=1)
    )
    assert res["path"] == "fast"
    expected = load * math.exp(-2 * load)
    assert abs(res["throughput"] - expected) / expected < 0.03
    assert abs(res["measured_offered_load"] - load) / load < 0.03


@pytest.mark.parametrize("load", LOADS)
def test_slotted_aloha_within_3_percent_of_g_exp_minus_g(load):
    base = ChannelConfig(mac="slotted-aloha", nodes=2000, load=load, queue_frames=1000)
    dur = _duration_s(load * math.exp(-load), base.frame_time_us)
    res = run_channel(
        ChannelConfig(
            mac="slotted-aloha", nodes=2000, load=load, duration_s=dur, queue_frames=1000, seed=2
        )
    )
    assert res["path"] == "fast"
    expected = load * math.exp(-load)
    assert abs(res["throughput"] - expected) / expected < 0.03


@pytest.mark.parametrize("mac", ["aloha", "slotted-aloha"])
@pytest.mark.parametrize("load", [0.3, 1.2])
def test_fast_path_gives_the_engines_frames_and_outcomes(mac, load):
    cfg = ChannelConfig(mac=mac, nodes=30, load=load, duration_s=3.0, seed=5, fast=False)
    fast = fast_frames(cfg)
    assert fast is not None
    sender, start, out, _ = engine_frames(cfg)
    assert len(start) > 500
    np.testing.assert_array_equal(fast[0], sender)
    np.testing.assert_array_equal(fast[1], start)
    np.testing.assert_array_equal(fast[2], out)


def test_fast_path_steps_aside_when_a_queue_could_overflow():
    # One sender offering 5 frames per frame time must queue: the engine handles drops.
    cfg = ChannelConfig(mac="aloha", nodes=1, load=5.0, duration_s=0.5, queue_frames=4)
    assert fast_frames(cfg) is None
    res = run_channel(cfg)
    assert res["path"] == "engine"
    assert res["queue_drops"] > 0
    assert res["frames_collided"] == 0  # a lone sender never collides with itself


def test_csma_beats_aloha_at_moderate_load():
    for load in (0.5, 1.0):
        common = dict(nodes=50, load=load, duration_s=5.0, seed=3)
        aloha = run_channel(ChannelConfig(mac="aloha", **common))
        for mac in ("csma", "espnow"):
            other = run_channel(ChannelConfig(mac=mac, **common))
            assert other["throughput"] > aloha["throughput"], (mac, load)
            assert other["collision_fraction"] < aloha["collision_fraction"], (mac, load)


@pytest.mark.parametrize(("delay_us", "load"), [(20, 1.0), (142, 0.3), (142, 1.0), (354, 0.6)])
def test_non_persistent_csma_matches_kleinrock_tobagi_at_the_measured_attempt_rate(delay_us, load):
    # S = G e^-aG / (G (1 + 2a) + e^-aG), G = carrier-sense attempts per frame time. The
    # model assumes Poisson attempts from an infinite population; 150 senders with uniform
    # re-sense delays come within a few per cent, so the tolerance is 6 %.
    cfg = ChannelConfig(
        mac="csma",
        nodes=150,
        load=load,
        duration_s=10.0,
        sense_delay_us=delay_us,
        queue_frames=1000,
        seed=8,
    )
    res = run_channel(cfg)
    assert res["queue_drops"] == 0 and res["attempt_load"] > load
    assert abs(res["throughput"] - res["theory_throughput"]) / res["theory_throughput"] < 0.06


def _bianchi_broadcast(n, frame_us, difs_us=50, slot_us=20, w=32):
    # Bianchi (2000) with no retries (m = 0): tau = 2 / (W + 1); broadcast has no ACK, so a
    # success and a collision both occupy the channel for DIFS + the frame.
    tau = 2.0 / (w + 1)
    p_tr = 1.0 - (1.0 - tau) ** n
    p_s = n * tau * (1.0 - tau) ** (n - 1) / p_tr
    return p_s * p_tr * frame_us / ((1.0 - p_tr) * slot_us + p_tr * (frame_us + difs_us))


def _slot_model(n, frame_us, difs_us=50, slot_us=20, w=32, busy_periods=60_000, seed=0):
    # The same DCF rules at slot level (counters frozen while busy, fresh counter after each
    # own transmission): an independent implementation to hold the event engine to.
    rng = np.random.default_rng(seed)
    c = rng.integers(0, w, n)
    t = 0.0
    ok = 0
    for _ in range(busy_periods):
        m = c.min()
        t += m * slot_us
        c -= m
        z = np.flatnonzero(c == 0)
        t += frame_us + difs_us
        ok += len(z) == 1
        c[z] = rng.integers(0, w, len(z))
    return ok * frame_us / t


@pytest.mark.parametrize(
    ("n", "duration_s", "tol"), [(5, 20.0, 0.03), (20, 20.0, 0.03), (40, 30.0, 0.04)]
)
def test_espnow_dcf_saturation_throughput(n, duration_s, tol):
    # Saturated senders (G = 5 per frame time). Successes: ~11000, ~7000, ~5500, so the
    # relative error of S is ~1.0-1.3 %: the tolerances are about 3 sigma.
    cfg = ChannelConfig(
        mac="espnow",
        nodes=n,
        load=5.0,
        duration_s=duration_s,
        sense_delay_us=0,
        queue_frames=50,
        seed=2,
    )
    res = run_channel(cfg)
    t = res["frame_time_us"]
    assert abs(res["throughput"] / _slot_model(n, t) - 1.0) < tol
    if n <= 20:
        # Bianchi's decoupling approximation holds for few stations; at n = 40 with CW 31 and
        # no backoff stages it underestimates by ~15 % (the slot model and the engine agree).
        assert abs(res["throughput"] / _bianchi_broadcast(n, t) - 1.0) < 0.03
