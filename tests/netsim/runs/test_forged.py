"""The forged-robot scenario holds the contrast: without authentication one forger blacks out
every robot's map within seconds; with it the swarm maps as if the forger were not there.

6 robots, 4 simulated seconds per run (a few seconds of wall time each).
"""

from __future__ import annotations

import pytest
from netsim_protocol.auth import SecureNode
from netsim_protocol.plausibility import DEFAULT_CAPS

from netsim.errors import UsageError
from netsim.runs.forged import AdversarySpec, ForgerNode, run_forged
from netsim.scenario import load_scenario

SCENARIO = "scenarios/forged_robot.toml"


def _cfg():
    return load_scenario(SCENARIO, duration=4.0, seed=2)


@pytest.fixture(scope="module")
def runs():
    cfg = _cfg()
    # Closed loop (not driven along the clean trajectories): the attack may also act through
    # the robots' motion, and that must stay within noise too.
    return {
        "clean": run_forged(cfg, AdversarySpec(forgers=(), auth=True)),
        "open": run_forged(cfg, AdversarySpec(auth=False)),
        "auth": run_forged(cfg, AdversarySpec(auth=True)),
    }


def test_without_auth_the_forgery_reaches_every_robot(runs):
    r = runs["open"]
    assert r.sent["saturate"] > 0 and r.sent["replay"] > 0 and r.sent["garbage"] > 0
    # Every honest robot's map is (almost) all blacked out at the end...
    assert min(r.blackout[-1]) >= 0.9
    # ...and it got there in the first seconds: it spreads as fast as frames do.
    first = [next(i for i, f in enumerate(r.blackout[:, k]) if f > 0.5)
             for k in range(r.blackout.shape[1])]
    assert max(r.times_s[i] for i in first) <= 3.0
    assert r.result.summary["iou"] < 0.5 * runs["clean"].result.summary["iou"]


def test_with_auth_nothing_forged_is_merged_and_the_map_matches_the_clean_run(runs):
    r, clean = runs["auth"], runs["clean"]
    assert r.blackout.max() == 0.0
    rej = r.result.summary["frames_rejected"]
    assert rej["bad_tag"] > 0  # forged AUTH frames with guessed tags
    assert rej["replay"] > 0   # replayed frames of teammates
    assert rej["bad_flags"] + rej["bad_version"] + rej["unauthenticated"] + rej["short"] > 0
    s, c = r.result.summary, clean.result.summary
    # Within noise: the forger's extra airtime changes collisions and so the draws.
    assert abs(s["iou"] - c["iou"]) < 0.05
    assert abs(s["coverage"] - c["coverage"]) < 0.05
    assert s["packet_bytes_max"] <= 110


def test_every_honest_node_is_behind_the_auth_layer(runs):
    nodes = runs["auth"].nodes
    assert len(nodes) == 6 and isinstance(nodes[0], ForgerNode)
    assert all(isinstance(n, SecureNode) for n in nodes[1:])
    assert isinstance(nodes[0].inner, SecureNode)


def test_an_insider_is_authenticated_and_only_the_clip_limits_it():
    cfg = _cfg()
    spec = dict(auth=True, insider=True, attacks=("saturate",))
    raw = run_forged(cfg, AdversarySpec(**spec))
    clipped = run_forged(cfg, AdversarySpec(**spec, clip=DEFAULT_CAPS))
    assert min(raw.blackout[-1]) >= 0.9  # the key lets it through
    assert clipped.blackout[-1][1:].max() == 0.0  # received occ is capped at 3 < 15
    assert clipped.result.summary["iou"] > raw.result.summary["iou"]


def test_bad_specs_name_the_field():
    with pytest.raises(UsageError, match="attacks"):
        AdversarySpec(attacks=("jam",))
    with pytest.raises(UsageError, match="insider"):
        AdversarySpec(insider=True)
    with pytest.raises(UsageError, match="robot 9"):
        run_forged(_cfg(), AdversarySpec(forgers=(9,)))


def test_budget_counts_the_auth_trailer(capsys):
    import json

    from netsim.cli import main

    assert main(["budget", SCENARIO, "--auth", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    a = rep["auth"]
    # 110 B frame: 98 B after header + CRC, 84 B after the 6 B counter and 8 B tag.
    assert (a["trailer_bytes"], a["record_bytes_plain"], a["record_bytes_auth"]) == (14, 97, 83)
    assert a["min_budget_bytes"] == 96 and rep["suggestions"]["packet_floor_bytes"] == 96
    assert main(["budget", SCENARIO, "--auth", "--budget", "90", "--json"]) == 1
    rep = json.loads(capsys.readouterr().out)
    assert not rep["fits"] and "96 B floor with auth" in rep["fails"][-1]
