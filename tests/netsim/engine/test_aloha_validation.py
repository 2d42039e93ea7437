"""Pure and slotted ALOHA against the closed forms, and the fast path against the engine."""

import math

import numpy as np
import pytest

from netsim.engine.channel import ChannelConfig, engine_frames, fast_frames, run_channel

LOADS = [0.1, 0.25, 0.5, 1.0, 1.5, 2.0]


def _duration_s(success_p: float, load: float, frame_us: int, rel_sigma: float = 0.005) -> float:
    # Frames needed so the binomial relative error of the success count is rel_sigma (3 % is
    # then 6 sigma): n = (1 - p) / (p sigma^2); duration = n T / G.
    n = (1.0 - success_p) / (success_p * rel_sigma**2)
    return n * frame_us / load / 1e6


@pytest.mark.parametrize("load", LOADS)
def test_pure_aloha_within_3_percent_of_g_exp_minus_2g(load):
    # 2000 senders: the finite-population bias e^(2G/N) - 1 is 0.2 % at G = 2.
    base = ChannelConfig(mac="aloha", nodes=2000, load=load, queue_frames=1000)
    dur = _duration_s(math.exp(-2 * load), load, base.frame_time_us)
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
    dur = _duration_s(math.exp(-load), load, base.frame_time_us)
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
