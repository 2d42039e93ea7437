"""`netsim budget`, held to a hand calculation of the paper's operating point.

Hand calculation (ESP-NOW v1, 802.11b at 1 Mbps, long preamble, broadcast, no ACK):
  frame  = 192 us preamble+PLCP + (43 B MAC overhead + 110 B payload) * 8 us/B
         = 192 + 153 * 8 = 1416 us
  access = DIFS 50 us + mean backoff 15.5 slots * 20 us = 360 us
  cost   = 1416 + 360 = 1776 us per frame  ->  capacity 1e6 / 1776 = 563.06 frames/s
  offer  = 40 robots * 20 Hz = 800 frames/s (one collision domain: range 8 m covers the hall)
  load   = 800 * 1776 us = 1.4208 s of medium per second = 142.08 %  ->  does NOT fit
  fixes  : rate <= 1e6 / (40 * 1776) = 14.08 Hz (14 Hz whole);
           packet: 40*20*(192 + 8*(43+P) + 360) <= 1e6  ->  P <= 44.25 -> 44 B, below the
           81 B floor, so packet size alone cannot fix it;
           2 Mbps: 192 + 153*4 + 360 = 1164 us -> 800 * 1164 us = 93.12 % -> fits;
           channels: ceil(1.4208) = 2.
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
    code, rep = run_json(capsys, "budget", "lab_hall_40", "--radio", "espnow-v1")
    assert code == 1 and rep["fits"] is False
    assert rep["frame_airtime_us"] == pytest.approx(1416.0)
    assert rep["access_overhead_us"] == pytest.approx(360.0)
    assert rep["per_frame_us"] == pytest.approx(1776.0)
    assert rep["capacity_frames_per_s"] == pytest.approx(1e6 / 1776, rel=1e-9)
    assert rep["offered_frames_per_s"] == 800
    assert rep["utilisation"]["channel"] == pytest.approx(1.4208)
    assert rep["per_robot_bytes_per_s"] == pytest.approx(2200.0)
    assert rep["deferred_share"] == 1.0
    s = rep["suggestions"]
    assert s["max_rate_hz"] == pytest.approx(1e6 / (40 * 1776), abs=1e-3)
    assert s["max_rate_hz_whole"] == 14
    assert s["max_packet_bytes"] == 44
    assert s["min_phy_mbps"] == 2.0
    assert s["channels_needed"] == 2
    assert any("14 Hz" in a for a in rep["advice"])
    assert any("cannot fit" in a for a in rep["advice"])
    assert "channel utilisation 142.1% exceeds 100%" in rep["fails"][0]


def test_the_fixes_really_fit(capsys):
    code, rep = run_json(capsys, "budget", "lab_hall_40", "--rate", "14")
    assert code == 0 and rep["utilisation"]["channel"] == pytest.approx(40 * 14 * 1776e-6)
    code, rep = run_json(capsys, "budget", "lab_hall_40", "--phy-mbps", "2")
    assert code == 0 and rep["utilisation"]["channel"] == pytest.approx(800 * 1164e-6)


def test_802154_hand_calculation(capsys):
    # 250 kbit/s: (6 SHR+PHR + 11 MAC + 110) B * 32 us = 4064 us; CSMA-CA mean access
    # 3.5 * 320 + 128 CCA + 192 turnaround + 640 LIFS = 2080 us; 800 frames/s -> 491.5 %.
    code, rep = run_json(capsys, "budget", "lab_hall_40", "--radio", "802.15.4")
    assert code == 1
    assert rep["frame_airtime_us"] == pytest.approx(4064.0)
    assert rep["per_frame_us"] == pytest.approx(6144.0)
    assert rep["utilisation"]["channel"] == pytest.approx(800 * 6144e-6)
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
    assert "DOES NOT FIT" in text and "1776.0 us" in text
    assert main(["budget", "--phy-mbps", "3"]) == 2
    assert "--phy-mbps: got 3; allowed one of 1, 2, 5.5, 11" in capsys.readouterr().err
    assert main(["budget", "--budget", "300"]) == 2
    assert "does not fit radio 'espnow-v1'" in capsys.readouterr().err


def test_measured_packet_sizes(tmp_path, capsys):
    import pandas as pd

    trace = tmp_path / "packets.parquet"
    pd.DataFrame(
        {"event": ["tx"] * 4 + ["rx"], "payload_bytes": [12, 60, 110, 110, 999]}
    ).to_parquet(trace)
    code, rep = run_json(capsys, "budget", "lab_hall_40", "--packets", str(trace))
    assert rep["packet_bytes"] == {"p50": 60.0, "p95": 110.0, "max": 110.0, "mean": 73.0}
    assert rep["packet_size_source"] == "measured"
    # mean 73 B: 192 + 8 * 116 + 360 = 1480 us; 800 * 1480 us = 118.4 %
    assert rep["utilisation"]["channel"] == pytest.approx(1.184)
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
