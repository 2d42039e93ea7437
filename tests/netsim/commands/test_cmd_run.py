"""`netsim run` on small cases: files written, JSON keys, bad input exits 2."""

import json
from pathlib import Path

import pandas as pd
import pytest

from netsim.cli import main

REPO = Path(__file__).resolve().parents[3]
SUMMARY_KEYS = {
    "robots", "seed", "sim_s", "wall_s", "real_time_factor", "iou", "tfrr", "coverage",
    "disagreement_final", "consensus_time_s", "packet_bytes_p50", "packet_bytes_p95",
    "packet_bytes_max", "packets_sent", "packets_delivered", "collisions", "measured_B_s",
}
FILES = {"summary.json", "timeseries.parquet", "packets.parquet", "maps.png",
         "disagreement.png", "curves.png", "contact_graph.png"}


def test_run_writes_everything_and_one_json_object(tmp_path, capsys):
    out = tmp_path / "r"
    code = main(["run", "--robots", "3", "--duration", "2", "--seed", "1", "--out", str(out),
                 "--no-progress", "--json"])
    assert code == 0
    stdout = capsys.readouterr().out
    assert stdout.count("\n") == 1
    rep = json.loads(stdout)
    assert SUMMARY_KEYS <= set(rep["summary"])
    assert rep["summary"]["robots"] == 3 and rep["summary"]["seed"] == 1
    assert FILES | {"run.gif"} == set(rep["files"])
    for name in rep["files"]:
        assert (out / name).stat().st_size > 0
    assert json.loads((out / "summary.json").read_text()) == rep["summary"]
    ts = pd.read_parquet(out / "timeseries.parquet")
    assert {"t_s", "iou", "coverage", "disagreement", "bytes_on_air", "energy_j"} <= set(ts)
    assert len(pd.read_parquet(out / "packets.parquet")) == rep["summary"]["packets_sent"]


def test_same_seed_same_results(tmp_path, capsys):
    outs = []
    for k in range(2):
        assert main(["run", "--robots", "2", "--duration", "1", "--out", str(tmp_path / str(k)),
                     "--no-progress", "--no-gif", "--json"]) == 0
        outs.append(json.loads(capsys.readouterr().out)["summary"])
    for s in outs:
        s.pop("wall_s"), s.pop("real_time_factor")
    assert outs[0] == outs[1]
    a = pd.read_parquet(tmp_path / "0" / "packets.parquet")
    b = pd.read_parquet(tmp_path / "1" / "packets.parquet")
    pd.testing.assert_frame_equal(a, b)


@pytest.mark.parametrize("folder", ["turtlebot3_world", "depot"])
def test_real_map(tmp_path, capsys, folder):
    ros_map = REPO.parent / "shared" / "maps" / folder / "map.yaml"
    if not ros_map.is_file():
        pytest.skip("shared maps not present")
    code = main(["run", "real_map", "--map", str(ros_map), "--robots", "2", "--duration", "1",
                 "--out", str(tmp_path), "--no-progress", "--no-gif", "--json"])
    assert code == 0
    assert json.loads(capsys.readouterr().out)["summary"]["robots"] == 2


def test_a_map_run_is_labelled_with_its_map_and_scale(tmp_path, capsys):
    # A 30 x 30 px room (walls 0, floor 254) at 0.05 m/px, run as real_map (1 cm per px).
    rows = [[0 if min(x, y, 29 - x, 29 - y) == 0 else 254 for x in range(30)] for y in range(30)]
    (tmp_path / "room.pgm").write_bytes(b"P5\n30 30\n255\n" + bytes(v for r in rows for v in r))
    (tmp_path / "room.yaml").write_text(
        "image: room.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    for argv, label in ((["real_map"], "at 0.01 m/px (the file's 0.05 m/px rescaled)"),
                        ([], "at 0.05 m/px, 2 robots")):
        assert main(["run", *argv, "--map", str(tmp_path / "room.yaml"), "--robots", "2",
                     "--duration", "0.5", "--out", str(tmp_path / "o"), "--no-progress",
                     "--no-gif"]) == 0
        first = capsys.readouterr().out.splitlines()[0]
        name = argv[0] if argv else "randomized_clutter"
        assert first.startswith(f"run: {name} on map {tmp_path.name}/room.yaml {label}"), first


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--robots", "0"], "--robots: got 0; allowed an integer with 1 <= value <= 4096"),
        (["--duration", "-1"], "--duration: got -1.0; allowed a number with 0 < value"),
        (["nope"], "scenario: 'nope' is neither a built-in nor a .toml file"),
        (["real_map"], "needs a ROS map_server YAML path (or --map PATH)"),
    ],
)
def test_bad_input_exits_2(tmp_path, capsys, argv, message):
    assert main(["run", *argv, "--out", str(tmp_path), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
