"""`netsim budget`, held to a hand calculation of the paper's operating point.

Hand calculation (ESP-NOW v1, 802.11b at 1 Mbps, long preamble, broadcast, no ACK; the
engine's DCF, docs/decisions/0200-mac-timings.md):
  frame  = 192 us preamble+PLCP + (43 B MAC overhead + 110 B payload) * 8 us/B
         = 192 + 153 * 8 = 1416 us
  access = DIFS 50 us + mean backoff 15.5 slots * 20 us + 20 us sensing delay = 380 us
  cost   = 1416 + 380 = 1796 us per frame  ->  capacity 1e6 / 1796 = 556.79 frames/s
  offer  = 40 robots * 20 Hz = 800 frames/s (one collision domain: range 8 m covers the hall)
  load   = 800 * 1796 us = 1.4368 s of medium per second = 143.68 %  ->  does NOT fit
  fixes  : rate <= 1e6 / (40 * 1796) = 13.92 Hz (13 Hz whole);
           packet: 40*20*(192 + 8*(43+P) + 380) <= 1e6  ->  P <= 41.75 -> 41 B, below the
           82 B floor, so packet size alone cannot fix it;
           2 Mbps: 192 + 153*4 + 380 = 1184 us -> 800 * 1184 us = 94.72 % -> fits;
           channels: ceil(1.4368) = 2.
"""

import json

import pytest

from netsim.cli import main


def run_json(capsys, *argv):
    code = main([*argv, "--json"])
    out = capsys.readouterr().out
    assert out.count("\n") == 1  # exactly one JSON object
    return code, json.loads(out)


def test_paper_operating_point_does_not_fit_and_says_why(capsys):
    # The hand calculation is against the full capacity (the default threshold is 70 %).
    code, rep = run_json(capsys, "budget", "lab_hall_40", "--radio", "espnow-v1",
                         "--max-utilisation", "1")
    assert code == 1 and rep["fits"] is False
    assert rep["frame_airtime_us"] == pytest.approx(1416.0)
    assert rep["access_overhead_us"] == pytest.approx(380.0)
    assert rep["per_frame_us"] == pytest.approx(1796.0)
    assert rep["capacity_frames_per_s"] == pytest.approx(1e6 / 1796, rel=1e-9)
    assert rep["offered_frames_per_s"] == 800
    assert rep["utilisation"]["channel"] == pytest.approx(1.4368)
    assert rep["per_robot_bytes_per_s"] == pytest.approx(2200.0)
    assert rep["deferred_share"] == 1.0
    s = rep["suggestions"]
    assert s["max_rate_hz"] == pytest.approx(1e6 / (40 * 1796), abs=1e-3)
    assert s["max_rate_hz_whole"] == 13
    assert s["max_packet_bytes"] == 41
    assert s["min_phy_mbps"] == 2.0
    assert s["channels_needed"] == 2
    assert any("13 Hz" in a for a in rep["advice"])
    assert any("cannot fit" in a for a in rep["advice"])
    assert "channel utilisation 143.7% exceeds 100%" in rep["fails"][0]


def test_the_fixes_really_fit(capsys):
    full = ("--max-utilisation", "1")
    code, rep = run_json(capsys, "budget", "lab_hall_40", "--rate", "13", *full)
    assert code == 0 and rep["utilisation"]["channel"] == pytest.approx(40 * 13 * 1796e-6)
    code, rep = run_json(capsys, "budget", "lab_hall_40", "--phy-mbps", "2", *full)
    assert code == 0 and rep["utilisation"]["channel"] == pytest.approx(800 * 1184e-6)
    # At the default 70 %: 0.7e6 / (40 * 1796) = 9.74 Hz, and 13 Hz (93.4 %) no longer fits.
    code, rep = run_json(capsys, "budget", "lab_hall_40")
    assert rep["suggestions"]["max_rate_hz"] == pytest.approx(0.7e6 / (40 * 1796), abs=1e-3)
    assert run_json(capsys, "budget", "lab_hall_40", "--rate", "9")[0] == 0
    assert run_json(capsys, "budget", "lab_hall_40", "--rate", "13")[0] == 1


@pytest.mark.parametrize("spelling", ["802.15.4", "ieee802154"])
def test_802154_hand_calculation(capsys, spelling):
    # 250 kbit/s: (6 SHR+PHR + 11 MAC + 110) B * 32 us = 4064 us; CSMA-CA mean access
    # 3.5 * 320 + 128 CCA + 192 turnaround = 1440 us; 800 frames/s -> 440.3 %.
    code, rep = run_json(capsys, "budget", "lab_hall_40", "--radio", spelling)
    assert code == 1
    assert (rep["radio"], rep["mac"]) == ("ieee802154", "csma-ca-154")  # canonical names
    assert rep["frame_airtime_us"] == pytest.approx(4064.0)
    assert rep["per_frame_us"] == pytest.approx(5504.0)
    assert rep["utilisation"]["channel"] == pytest.approx(800 * 5504e-6)
    assert rep["mtu_bytes"] == 116


def test_small_swarm_fits(capsys):
    code, rep = run_json(capsys, "budget", "randomized_clutter")
    assert code == 0 and rep["fits"] is True and rep["fails"] == []
    for key in (
        "packet_bytes",
        "utilisation",
        "firmware",
        "assumptions",
        "collision_domain_robots",
    ):
        assert key in rep


def test_text_output_and_bad_input(capsys):
    assert main(["budget", "lab_hall_40"]) == 1
    text = capsys.readouterr().out
    assert "DOES NOT FIT" in text and "1796.0 us" in text
    assert main(["budget", "--phy-mbps", "3"]) == 2
    assert "--phy-mbps: got 3; allowed one of 1, 2, 5.5, 11" in capsys.readouterr().err
    # Over the MTU is "does not fit" (exit 1), not bad input.
    assert main(["budget", "--budget", "300"]) == 1
    text = capsys.readouterr().out
    assert "DOES NOT FIT: packets up to 300 B exceed the 250 B MTU of espnow-v1" in text
    assert "lower stack.budget_bytes (--budget) to at most 250 B" in text


def test_measured_packet_sizes(tmp_path, capsys):
    import pandas as pd

    trace = tmp_path / "packets.parquet"
    pd.DataFrame(
        {"event": ["tx"] * 4 + ["rx"], "payload_bytes": [12, 60, 110, 110, 999]}
    ).to_parquet(trace)
    code, rep = run_json(capsys, "budget", "lab_hall_40", "--packets", str(trace))
    assert rep["packet_bytes"] == {"p50": 60.0, "p95": 110.0, "max": 110.0, "mean": 73.0}
    assert rep["packet_size_source"] == "measured"
    # mean 73 B: 192 + 8 * 116 + 380 = 1500 us; 800 * 1500 us = 120 %
    assert rep["utilisation"]["channel"] == pytest.approx(1.2)
    assert code == 1


def test_firmware_size_when_built(capsys):
    from netsim.api import REPO_ROOT

    build = REPO_ROOT / "firmware" / "build-xtensa"
    if not (build / "ns_image.elf").is_file():
        pytest.skip("firmware not cross-built yet (firmware/test.sh builds it)")
    code, rep = run_json(capsys, "budget", "randomized_clutter")
    fw = rep["firmware"]
    assert fw["flash_bytes"] > 0 and fw["static_ram_limit_bytes"] == 512 * 1024
    # Both images the size check links are counted: the robot runs the core and its apps.
    if (build / "ns_robot_image.elf").is_file():
        assert "ns_robot_image.elf" in fw["artifact"]
        size = json.loads((build / "size.json").read_text())
        assert fw["static_ram_bytes"] == size["total"]["static_ram_bytes"]
    assert fw["fits"] is (code == 0)


def test_measured_deferral_from_a_real_run(tmp_path, capsys):
    # a real trace: 4 robots, 1 s; then 40 robots in one domain must defer far more often
    for n in (4, 40):
        out = tmp_path / str(n)
        assert main(["run", "lab_hall_40", "--robots", str(n), "--duration", "1",
                     "--out", str(out), "--no-progress", "--no-gif", "--json"]) == 0
        capsys.readouterr()
    _, few = run_json(capsys, "budget", "lab_hall_40", "--packets", str(tmp_path / "4" /
                                                                        "packets.parquet"))
    _, many = run_json(capsys, "budget", "lab_hall_40", "--packets", str(tmp_path / "40" /
                                                                         "packets.parquet"))
    assert 0.0 <= few["deferred_share_measured"] < many["deferred_share_measured"] <= 1.0
    assert many["packet_size_source"] == "measured"
    assert many["packet_bytes"]["max"] <= 110


# --- one formula: the report's airtime and access are the engine's, for every radio/MAC ---

from netsim import api  # noqa: E402
from netsim.engine import ArrayGeometry, EngineConfig, MacConfig, Simulation, UnitDisk  # noqa: E402
from netsim.engine.mac import idle_access, macs_for  # noqa: E402
from netsim.engine.radio import RADIOS  # noqa: E402
from netsim.reports.budget import analyse  # noqa: E402
from netsim.scenario import SCENARIO_MACS, apply_dotted, load_scenario  # noqa: E402


def _engine_airtime_us(radio, mac, payload):
    """Airtime of one frame as the engine puts it on the air."""
    sim = Simulation(EngineConfig(radio=radio, mac=MacConfig(kind=mac), loss=UnitDisk(2.0)),
                     ArrayGeometry([[0.0, 0.0], [1.0, 0.0]]), [None, None])
    sim.send(0, bytes(payload), 0)
    sim.run(1_000_000)
    return int(sim.frames_df().airtime_us[0])


@pytest.mark.parametrize(
    ("radio", "mac"),
    [(r.name, m) for r in RADIOS for m in ["default", *macs_for(r.name)] if m in SCENARIO_MACS],
)
def test_budget_airtime_and_access_are_the_engines(radio, mac):
    cfg = apply_dotted(load_scenario("lab_hall_40"), {"radio.profile": radio, "radio.mac": mac},
                       "test")
    rp = next(r for r in RADIOS if r.name == radio)
    access = idle_access(MacConfig(kind=cfg.radio.mac_kind), rp)
    for payload in (1, 37, 110, rp.max_payload_bytes):
        rep = analyse(cfg, packet_sizes=[payload])
        assert rep["radio"] == radio and rep["mac"] == cfg.radio.mac_kind
        assert rep["frame_airtime_us"] == _engine_airtime_us(radio, cfg.radio.mac_kind, payload)
        assert rep["access_overhead_us"] == access.mean_us


@pytest.mark.parametrize(("radio", "mac"), [(r.name, m) for r in RADIOS
                                            for m in macs_for(r.name)])
def test_trace_deferral_bound_is_the_engines_longest_idle_access(tmp_path, radio, mac):
    import pandas as pd

    longest = idle_access(MacConfig(kind=mac), next(r for r in RADIOS if r.name == radio)).max_us
    trace = tmp_path / "packets.parquet"
    pd.DataFrame({"payload_bytes": [50, 50, 50], "enqueue_us": [0, 0, 0],
                  "start_us": [longest, longest + 1, -1]}).to_parquet(trace)
    sizes, deferred = api.read_packet_trace(trace, radio, mac)
    assert sizes == [50, 50] and deferred == pytest.approx(2 / 3)  # the bound itself is on time


@pytest.mark.parametrize(("old", "new"), [("802.15.4", "ieee802154"), ("ble-ext", "ble-ext-adv")])
def test_old_radio_spellings_work_and_print_canonical(capsys, old, new):
    _, rep_old = run_json(capsys, "budget", "lab_hall_40", "--radio", old)
    _, rep_new = run_json(capsys, "budget", "lab_hall_40", "--radio", new)
    assert rep_old == rep_new and rep_old["radio"] == new


def test_bad_radio_and_foreign_mac_exit_2_with_one_line(tmp_path, capsys):
    assert main(["budget", "lab_hall_40", "--radio", "lora"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--radio: got 'lora'; allowed one of 'espnow-v1'" in err
    bad = tmp_path / "bad.toml"
    bad.write_text("[radio]\nprofile = 'ble-ext'\nmac = 'csma-ca-154'\n")
    assert main(["budget", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert f"{bad}: radio.mac: 'csma-ca-154' does not run on radio.profile 'ble-ext-adv'" in err


def test_the_domain_and_its_source_are_stated(capsys):
    # 40 robots in the default 2 m x 2 m room at 0.5 m range: 40 * pi * 0.25 / 4 -> 8
    assert main(["budget", "--robots", "40"]) == 0
    text = capsys.readouterr().out
    assert ("collision domain: 8 robots (expected robots in one disk of radio.range_m 0.5 m in "
            "the 2 m x 2 m arena at uniform density; --all-in-range or --domain-robots N sets "
            "it)") in text
    # The paper's operating point with every robot in range: 143.7 %, exit 1.
    code, rep = run_json(capsys, "budget", "--robots", "40", "--all-in-range")
    assert code == 1 and rep["collision_domain_robots"] == 40
    assert rep["utilisation"]["channel"] == pytest.approx(1.4368)
    assert "--all-in-range" in rep["collision_domain_source"]
    assert "exceeds 70% of capacity (40 robots per collision domain" in rep["fails"][0]
    code, rep = run_json(capsys, "budget", "--robots", "40", "--domain-robots", "20")
    assert rep["collision_domain_robots"] == 20 and rep["offered_frames_per_s"] == 400
    assert rep["utilisation"]["channel"] == pytest.approx(0.7184) and code == 1
    assert rep["collision_domain_source"] == "set by --domain-robots"
    assert any(a.startswith("collision domain 20 robots") for a in rep["assumptions"])


def test_bad_domain_options_are_bad_input(capsys):
    assert main(["budget", "--robots", "10", "--domain-robots", "11"]) == 2
    assert "--domain-robots: got 11; allowed 1..10" in capsys.readouterr().err
    assert main(["budget", "--domain-robots", "0"]) == 2
    assert main(["budget", "--domain-robots", "2", "--all-in-range"]) == 2
    assert "give one of them, not both" in capsys.readouterr().err


def test_a_failure_never_prints_fitting_advice(capsys):
    # The channel has room, the auth floor does not: the advice is about the floor only.
    code, rep = run_json(capsys, "budget", "--auth", "--budget", "90")
    assert code == 1 and len(rep["fails"]) == 1 and "96 B floor with auth" in rep["fails"][0]
    assert rep["advice"] == ["raise stack.budget_bytes (--budget) to at least 96 B"]
    assert main(["budget", "--auth", "--budget", "90"]) == 1
    text = capsys.readouterr().out
    assert "DOES NOT FIT" in text and "fits" not in text.split("DOES NOT FIT")[1].lower()


def test_a_radio_whose_mtu_the_budget_exceeds_does_not_fit(tmp_path, capsys):
    # The scenario's own budget, valid for its radio, over the MTU of the radio asked for.
    p = tmp_path / "s.toml"
    p.write_text('[stack]\nbudget_bytes = 200\n')
    code, rep = run_json(capsys, "budget", str(p), "--radio", "ieee802154")
    assert code == 1 and "exceed the 116 B MTU of ieee802154" in rep["fails"][0]
    # A run still refuses such a scenario as bad input: it could not send its frames.
    bad = tmp_path / "bad.toml"
    bad.write_text('[stack]\nbudget_bytes = 200\n[radio]\nprofile = "ieee802154"\n')
    assert main(["run", str(bad), "--duration", "1", "--no-progress",
                 "--out", str(tmp_path / "out")]) == 2
    assert "does not fit radio 'ieee802154'" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_the_default_threshold_is_below_saturation(capsys):
    from netsim.reports.budget import DEFAULT_MAX_UTILISATION

    assert DEFAULT_MAX_UTILISATION == 0.7
    code, rep = run_json(capsys, "budget")
    assert code == 0 and rep["max_utilisation"] == 0.7
    assert rep["advice"][0].startswith("headroom: the rate could rise to")


def test_dissemination_flag_marks_the_policy_and_auth_widens_the_beacon(capsys):
    code, rep = run_json(capsys, "budget", "clutter_40", "--dissemination", "refresh")
    d = rep["dissemination"]
    assert code == 0 and d["policy"] == "refresh" and d["beacon_bytes"] == 13
    # refresh at consistency: 13 B beacons plus a 69 B record on every 4th tick
    assert d["policies"]["refresh"]["consistency"]["frame_bytes_mean"] == pytest.approx(
        13 + 69 / 4)
    _, rep = run_json(capsys, "budget", "clutter_40", "--set", "stack.dissemination=paper",
                      "--auth")
    assert rep["dissemination"]["policy"] == "paper"
    assert rep["dissemination"]["beacon_bytes"] == 27  # every frame carries counter and tag
    assert main(["budget", "clutter_40"]) == 0
    text = capsys.readouterr().out
    assert "channel load per dissemination policy" in text and "  *digest" in text
