"""Sweeps: file validation, ids, atomic per-run files, resumption after a real kill -9."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from netsim.cli import main
from netsim.errors import UsageError
from netsim.runs.sweep import finished_ids, load_sweep, points, read_rows

REPO = Path(__file__).resolve().parents[3]

# A runner that is slow enough to be killed mid-sweep, and deterministic.
SLOW_RUNNER = '''
import time

def slow(cfg):
    time.sleep(0.4)
    return {"value": cfg.robots * 1000 + cfg.run.seed, "robots_seen": cfg.robots}
'''


def sweep_file(tmp_path: Path, body: str, name: str = "sw.toml") -> Path:
    p = tmp_path / name
    p.write_text(body)
    return p


def test_points_are_the_product_in_a_fixed_order_with_stable_ids(tmp_path):
    p = sweep_file(tmp_path, """
[sweep]
scenario = "randomized_clutter"
seeds = [3, 1]
runner = "budget"
[sweep.grid]
"swarm.robots" = [4, 8]
"radio.range_m" = [0.3, 0.6, 0.9]
""")
    pts = points(load_sweep(p))
    assert len(pts) == 2 * 3 * 2
    assert len({q.run_id for q in pts}) == len(pts)
    # keys in sorted order, seeds in the file's order
    assert [dict(q.params) | {"seed": q.seed} for q in pts[:3]] == [
        {"radio.range_m": 0.3, "swarm.robots": 4, "seed": 3},
        {"radio.range_m": 0.3, "swarm.robots": 4, "seed": 1},
        {"radio.range_m": 0.3, "swarm.robots": 8, "seed": 3},
    ]
    assert [q.run_id for q in points(load_sweep(p))] == [q.run_id for q in pts]
    assert pts[0].config.robots == 4 and pts[0].config.run.seed == 3


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ("[sweep]\nseeds = 0\n", r"sw\.toml: sweep\.seeds: got 0; allowed 1\.\."),
        ("[sweep]\nseed = 2\n", r"sw\.toml: unknown key sweep\.seed; allowed keys"),
        ("[sweep]\nrunner = 'magic'\n", r"sweep\.runner: got 'magic'; allowed simulation"),
        ("[sweep.grid]\n'swarm.robots' = 3\n",
         r"sweep\.grid\.swarm\.robots: got 3; allowed a non-empty list"),
        ("[sweep.grid]\n'swarm.robotz' = [3]\n", r"sw\.toml: unknown parameter 'swarm\.robotz'"),
        ("[sweep.grid]\n'swarm.robots' = [0, 3]\n",
         r"sw\.toml: swarm\.robots: got 0; allowed an integer"),
        ("[other]\nx = 1\n", r"unknown section \[other\]"),
    ],
)
def test_bad_sweep_files_stop_before_running(tmp_path, body, message):
    with pytest.raises(UsageError, match=message):
        points(load_sweep(sweep_file(tmp_path, body)))


def test_bad_sweep_exits_2_on_the_command_line(tmp_path, capsys):
    p = sweep_file(tmp_path, "[sweep.grid]\n'swarm.robots' = [0]\n")
    assert main(["sweep", str(p), "--out", str(tmp_path / "o"), "--json"]) == 2
    assert "swarm.robots: got 0" in capsys.readouterr().err
    assert not (tmp_path / "o" / "runs").exists() or not list((tmp_path / "o" / "runs").iterdir())


def test_sweep_runs_resumes_and_aggregates(tmp_path, capsys):
    p = sweep_file(tmp_path, """
[sweep]
runner = "channel"
seeds = 2
[sweep.grid]
mac = ["aloha", "csma"]
load = [0.5]
nodes = [10]
duration_s = [1.0]
[sweep.figure]
x = ["load"]
y = "throughput"
""")
    out = tmp_path / "out"
    assert main(["sweep", str(p), "--out", str(out), "--workers", "2", "--no-progress",
                 "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert (rep["runs_total"], rep["runs_ran"], rep["runs_skipped"]) == (4, 4, 0)
    assert {"table.csv", "figure.png"} <= set(rep["files"])
    table = pd.read_csv(out / "table.csv")
    assert list(table["mac"]) == ["aloha", "csma"] and list(table["throughput_count"]) == [2, 2]
    rows = read_rows(out / "runs")
    assert len(rows) == 4 and rows["run_id"].is_unique
    # the same sweep again: nothing runs, the rows are unchanged
    assert main(["sweep", str(p), "--out", str(out), "--no-progress", "--json"]) == 0
    rep2 = json.loads(capsys.readouterr().out)
    assert (rep2["runs_ran"], rep2["runs_skipped"]) == (0, 4)
    pd.testing.assert_frame_equal(read_rows(out / "runs"), rows)


def test_resumes_without_lost_or_duplicated_rows_after_kill_9(tmp_path):
    (tmp_path / "slow_runner_mod.py").write_text(SLOW_RUNNER)
    p = sweep_file(tmp_path, """
[sweep]
scenario = "randomized_clutter"
runner = "slow_runner_mod:slow"
seeds = 4
[sweep.grid]
"swarm.robots" = [2, 3, 4]
""")
    out = tmp_path / "out"
    runs = out / "runs"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), str(tmp_path)])}
    cmd = [sys.executable, "-m", "netsim.cli", "sweep", str(p), "--out", str(out),
           "--workers", "2", "--no-progress", "--json"]
    proc = subprocess.Popen(cmd, env=env, cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, start_new_session=True)
    try:
        deadline = time.monotonic() + 120  # generous: a loaded CI machine is slow to start
        while time.monotonic() < deadline and proc.poll() is None:
            if runs.is_dir() and len(finished_ids(runs)) >= 3:
                break
            time.sleep(0.05)
        assert proc.poll() is None, proc.communicate()
        # kill -9 the sweep and its Dask workers, mid-run
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == -signal.SIGKILL
    done_before = finished_ids(runs)
    assert 3 <= len(done_before) < 12
    for f in runs.glob("*.parquet"):  # every visible file is complete
        assert len(pd.read_parquet(f)) == 1
    resumed = subprocess.run(cmd, env=env, cwd=tmp_path, capture_output=True, text=True,
                             timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    rep = json.loads(resumed.stdout)
    assert rep["runs_total"] == 12 and rep["runs_skipped"] == len(done_before)
    assert rep["runs_ran"] == 12 - len(done_before)
    rows = read_rows(runs)
    assert len(rows) == 12 and rows["run_id"].is_unique
    got = sorted(zip(rows["swarm.robots"], rows["seed"], rows["value"], strict=True))
    assert got == sorted((n, s, n * 1000 + s) for n in (2, 3, 4) for s in range(4))
    assert not list(runs.glob(".*.tmp"))


def test_existing_scheduler_and_unreachable_one(tmp_path, capsys):
    from distributed import LocalCluster

    p = sweep_file(tmp_path, """
[sweep]
runner = "budget"
scenario = "lab_hall_40"
[sweep.grid]
"swarm.rate_hz" = [10.0, 20.0]
[sweep.figure]
x = ["swarm.rate_hz"]
y = "utilisation_max"
""")
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address=":0") as cluster:
        code = main(["sweep", str(p), "--out", str(tmp_path / "o"), "--scheduler",
                     cluster.scheduler_address, "--no-progress", "--json"])
    assert code == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["runs_ran"] == 2
    rows = read_rows(tmp_path / "o" / "runs").sort_values("swarm.rate_hz")
    # the analytic budget: utilisation is linear in the rate (40 robots, 1796 us per frame)
    assert list(rows["utilisation_max"].round(4)) == [0.7184, 1.4368]
    assert main(["sweep", str(p), "--out", str(tmp_path / "o2"), "--scheduler",
                 "tcp://127.0.0.1:9", "--no-progress"]) == 2
    assert "--scheduler: cannot reach 'tcp://127.0.0.1:9'" in capsys.readouterr().err


# A runner whose rows differ the way a real sweep's do: a metric missing (None) in some runs, a
# reason column only where it is missing, an unknown column null in one run and text in another.
GAPPY_RUNNER = '''
def gappy(cfg):
    n = cfg.robots
    row = {"consensus_time_s": None if n == 2 else 1.5, "note_x": None if n == 2 else "ok"}
    if n == 2:
        row["consensus_reason"] = "never"
    return row
'''


def _read_whole_folder(runs: Path) -> tuple[pd.DataFrame, int]:
    import pyarrow.dataset as ds
    import pyarrow.parquet as pq

    schemas = {str(pq.read_schema(f).remove_metadata()) for f in runs.glob("*.parquet")}
    assert len(schemas) == 1, schemas  # one Arrow schema for every part file
    return pd.read_parquet(runs), ds.dataset(runs).to_table().num_rows


def test_parts_with_missing_values_read_as_one_dataset(tmp_path, monkeypatch, capsys):
    (tmp_path / "gappy_mod.py").write_text(GAPPY_RUNNER)
    monkeypatch.syspath_prepend(str(tmp_path))
    p = sweep_file(tmp_path, """
[sweep]
scenario = "randomized_clutter"
runner = "gappy_mod:gappy"
seeds = 2
[sweep.grid]
"swarm.robots" = [2, 3]
""")
    out = tmp_path / "out"
    assert main(["sweep", str(p), "--out", str(out), "--workers", "1", "--json"]) == 0
    captured = capsys.readouterr()
    assert "run/s" not in captured.err  # stderr is no terminal here: no progress bar
    df, n = _read_whole_folder(out / "runs")
    assert n == 4 and len(df) == 4
    by_robots = df.groupby("swarm.robots")
    assert by_robots["consensus_time_s"].count().to_dict() == {2: 0, 3: 2}
    assert str(df["consensus_time_s"].dtype) == "float64"
    assert set(df.loc[df["swarm.robots"] == 2, "consensus_reason"]) == {"never"}
    assert df.loc[df["swarm.robots"] == 3, "consensus_reason"].isna().all()
    assert set(df.loc[df["swarm.robots"] == 3, "note_x"]) == {"ok"}


def test_simulation_sweep_with_a_metric_missing_in_some_runs_reads_as_one_dataset(tmp_path):
    # one robot agrees with itself at once, two robots do not in 1 s: state_consensus_time_s
    # is 0.0 in one part and missing in the other, and consensus_reason exists in one only
    p = sweep_file(tmp_path, """
[sweep]
scenario = "randomized_clutter"
seeds = 1
[sweep.grid]
"swarm.robots" = [1, 2]
"run.duration_s" = [1.0]
""")
    out = tmp_path / "out"
    assert main(["sweep", str(p), "--out", str(out), "--workers", "1", "--no-progress",
                 "--json"]) == 0
    df, n = _read_whole_folder(out / "runs")
    assert n == 2
    got = dict(zip(df["swarm.robots"], df["state_consensus_time_s"], strict=True))
    assert got[1] == 0.0 and pd.isna(got[2])


@pytest.mark.parametrize(
    ("runner_lines", "y", "message"),
    [
        ('runner = "channel"\n[sweep.grid]\nmac = ["aloha"]\n', "throughputt",
         r"sweep\.figure\.y: 'throughputt' is not a column of a channel run.*did you mean "
         r"throughput"),
        ('runner = "budget"\nscenario = "lab_hall_40"\n[sweep.grid]\n"swarm.rate_hz" = [10.0]\n',
         "utilisation_mx",
         r"sweep\.figure\.y: 'utilisation_mx' is not a column of a budget run.*did you mean "
         r"utilisation_max"),
    ],
)
def test_figure_key_typos_of_channel_and_budget_runners_stop_before_running(
        tmp_path, capsys, runner_lines, y, message):
    p = sweep_file(tmp_path, f"[sweep]\n{runner_lines}[sweep.figure]\ny = \"{y}\"\n")
    with pytest.raises(UsageError, match=message):
        points(load_sweep(p))
    out = tmp_path / "o"
    assert main(["sweep", str(p), "--out", str(out), "--no-progress"]) == 2
    assert "is not a column of" in capsys.readouterr().err
    assert not (out / "runs").exists() or not list((out / "runs").iterdir())


def test_channel_result_keys_are_run_channels():
    from netsim.engine.channel import CHANNEL_RESULT_KEYS, ChannelConfig, run_channel

    got = run_channel(ChannelConfig(mac="aloha", load=0.5, nodes=4, duration_s=0.2, seed=0))
    assert tuple(got) == CHANNEL_RESULT_KEYS
