"""Every output says which netsim and which stack made it (summary, --json, Parquet metadata)."""

import json

import pyarrow.parquet as pq
import pytest

from netsim import __version__
from netsim.cli import main


def test_run_records_version_and_stack_everywhere(tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["run", "--robots", "2", "--duration", "1", "--out", str(out), "--no-progress",
                 "--no-gif", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert (rep["netsim_version"], rep["stack"]) == (__version__, "python")
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["netsim_version"], summary["stack"]) == (__version__, "python")
    for name in ("timeseries.parquet", "packets.parquet"):
        meta = pq.read_schema(out / name).metadata
        assert meta[b"netsim_version"] == __version__.encode() and meta[b"stack"] == b"python"
        assert b"pandas" in meta  # pandas' own metadata is kept beside ours


@pytest.mark.parametrize(
    ("argv", "stack"),
    [
        (["budget", "--radio", "espnow-v1", "--json"], "python"),
        (["fuzz-merge", "--examples", "5", "--json"], "python"),
        (["channel", "--mac", "aloha", "--load", "0.5", "--nodes", "5", "--duration", "0.2",
          "--json"], None),
    ],
)
def test_json_outputs_carry_version_and_stack(capsys, argv, stack):
    assert main(argv) in (0, 1)
    rep = json.loads(capsys.readouterr().out)
    assert rep["netsim_version"] == __version__ and rep["stack"] == stack


def test_sweep_rows_and_json_carry_version_and_stack(tmp_path, capsys):
    sweep = tmp_path / "sw.toml"
    sweep.write_text('[sweep]\nrunner = "budget"\nscenario = "lab_hall_40"\n'
                     '[sweep.grid]\n"stack.impl" = ["python", "firmware"]\n')
    out = tmp_path / "o"
    assert main(["sweep", str(sweep), "--out", str(out), "--workers", "1", "--no-progress",
                 "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["netsim_version"] == __version__ and rep["stacks"] == ["firmware", "python"]
    stacks = set()
    for f in (out / "runs").glob("*.parquet"):
        meta = pq.read_schema(f).metadata
        assert meta[b"netsim_version"] == __version__.encode()
        row = pq.read_table(f).to_pylist()[0]
        assert meta[b"stack"] == row["stack"].encode()
        stacks.add(row["stack"])
    assert stacks == {"python", "firmware"}


def test_channel_sweep_rows_say_no_stack(tmp_path, capsys):
    sweep = tmp_path / "sw.toml"
    sweep.write_text('[sweep]\nrunner = "channel"\n[sweep.grid]\nmac = ["aloha"]\n'
                     'load = [0.5]\nnodes = [4]\nduration_s = [0.2]\n')
    out = tmp_path / "o"
    assert main(["sweep", str(sweep), "--out", str(out), "--workers", "1", "--no-progress",
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["stacks"] == []
    (f,) = (out / "runs").glob("*.parquet")
    assert pq.read_schema(f).metadata[b"stack"] == b"none"
