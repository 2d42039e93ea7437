"""The per-policy channel load of `netsim budget` (decision 0870) against measured runs.

The analytic figures at consistency are held to what an engine run puts on air once every
map agrees: six standing robots on scripted ring contacts (B = 1, lossless, so every policy
agrees within about a second of the settle start), the firmware stack, Trickle's Imax cut to
16 ticks so a 10 s run holds several Imax intervals after the pending sets drained. The
window starts 3 s (60 ticks) after state agreement: the digest policy's sets drain after a
quiet Imax (16 ticks) and Trickle doubles from Imin = 2 to 16 ticks in 2 + 4 + 8 = 14 ticks,
so by then every robot is at Imax. Tolerances, each from the model's own statement:
- paper: beacons only, exact;
- refresh: exactly one record on every 4th tick of each robot (the window cuts at most one
  refresh tick per robot at each end: +-2 per robot), each record at most FULL (69 B), so
  the measured bytes lie between the beacons alone and the model's upper bound;
- digest: no record at all; root digests at most once per Imax interval per robot (+1 per
  robot for the window's ends) and at least one per interval among a robot and its two ring
  neighbours (Trickle suppression at k = 1 stops the rest, never all).
Every figure is a count of frames of a seeded run: nothing here depends on timing.
"""

from __future__ import annotations

import math

import pytest

from netsim import api
from netsim.reports.budget import (
    BEACON_BYTES,
    FULL_RECORD_BYTES,
    ROOT_DIGEST_BYTES,
    airtime,
    analyse,
    dissemination_load,
)
from netsim.runs.engine_run import run_simulation
from netsim.scenario import DISSEMINATIONS, apply_dotted

N_ROBOTS = 6
IMAX_TICKS = 16
SETTLE_MARGIN_S = 3.0


def _cfg(policy: str):
    return apply_dotted(api.load("contacts_ring", stack="firmware"), {
        "swarm.robots": N_ROBOTS, "contacts.window_steps": 1, "swarm.speed_mps": 0.0,
        "radio.loss_p": 0.0, "run.duration_s": 10.0, "run.settle_s": 1.0,
        "stack.dissemination": policy, "stack.digest.imax_ticks": IMAX_TICKS}, "test")


@pytest.fixture(scope="module", params=sorted(DISSEMINATIONS))
def measured(request):
    """(config, frames sent once consistent, window in ticks per robot) of one policy."""
    cfg = _cfg(request.param)
    r = run_simulation(cfg)
    s = r.summary
    assert s["state_consensus_time_s"] is not None, s.get("state_consensus_reason")
    t0_s = s["settle_s"] + s["state_consensus_time_s"] + SETTLE_MARGIN_S
    p = r.packets
    w = p[(p["start_us"] >= int(t0_s * 1e6)) & (p["status"] == "sent")]
    ticks = len(w) / N_ROBOTS
    assert ticks >= 4 * IMAX_TICKS  # the window holds several Imax intervals
    return request.param, cfg, w, ticks


def test_model_at_consistency_matches_the_frames_on_air(measured):
    policy, cfg, w, ticks = measured
    model = analyse(cfg)["dissemination"]["policies"][policy]["consistency"]
    sizes = w["bytes"].to_numpy()
    assert (sizes >= BEACON_BYTES).all()  # every tick's frame is at least the beacon
    extra = sizes - BEACON_BYTES
    if policy == "paper":
        assert (extra == 0).all()
        assert model["frame_bytes_mean"] == BEACON_BYTES
    elif policy == "refresh":
        with_record = int((extra > 0).sum())
        assert abs(with_record - len(sizes) / cfg.stack.refresh_every_ticks) <= 2 * N_ROBOTS
        assert extra.max() <= FULL_RECORD_BYTES
        assert BEACON_BYTES < sizes.mean() <= model["frame_bytes_mean"]
    else:
        assert set(extra.tolist()) <= {0, ROOT_DIGEST_BYTES}  # no record, root digests only
        fires = int((extra > 0).sum())
        bound = model["frame_bytes_mean"] - BEACON_BYTES  # bytes per frame, upper bound
        assert fires * ROOT_DIGEST_BYTES <= bound * len(sizes) + ROOT_DIGEST_BYTES * N_ROBOTS
        intervals = math.floor(ticks / IMAX_TICKS)
        assert fires >= (intervals - 1) * N_ROBOTS / 3


def test_measured_airtime_is_at_most_the_models(measured):
    policy, cfg, w, _ = measured
    c = analyse(cfg)["dissemination"]["policies"][policy]["consistency"]
    # The model's mean frame costs the airtime of its bytes (linear in bytes: the beacon's
    # airtime plus 8 us per byte beyond it at 1 Mbps); the engine's own airtime of the
    # frames on air is at most that, and exactly it for paper's beacons.
    beacon_us = airtime(cfg.radio.profile, cfg.radio.mac_kind, BEACON_BYTES).frame_us
    model_us = beacon_us + (c["frame_bytes_mean"] - BEACON_BYTES) * 8.0
    got_us = float(w["airtime_us"].mean())
    if policy == "paper":
        assert got_us == beacon_us == model_us
    else:
        assert beacon_us < got_us <= model_us


def test_every_policy_has_a_model_and_the_paper_point_figures():
    cfg = api.load("lab_hall_40")
    d = dissemination_load(cfg, 40)
    assert set(d["policies"]) == set(DISSEMINATIONS)
    util = {k: v["consistency"]["utilisation_max"] for k, v in d["policies"].items()}
    # hand calculation, ESP-NOW 1 Mbps, long preamble, 43 B MAC overhead, 380 us access:
    # a beacon is 192 + (43 + 13) x 8 = 640 us + 380 = 1020 us; 800 frames/s -> 0.816
    assert util["paper"] == pytest.approx(0.816)
    # refresh: a quarter of the frames carry 69 B more (552 us): 0.816 + 200 x 552e-6
    assert util["refresh"] == pytest.approx(0.816 + 200 * 552e-6)
    # digest: 800/128 frames/s carry 8 B more (64 us)
    assert util["digest"] == pytest.approx(0.816 + 800 / 128 * 64e-6)
    for v in d["policies"].values():
        assert v["exploring"]["utilisation_max"] == pytest.approx(1.4368)
