"""benchmarks/bench_iou_gap.py --drive-from: a replay follows the recorded run exactly (0998)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[3]


def _bench():
    spec = importlib.util.spec_from_file_location("bench_iou_gap",
                                                  ROOT / "benchmarks" / "bench_iou_gap.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_a_replay_of_a_run_reproduces_its_trajectories_and_maps(tmp_path):
    bench = _bench()
    common = ["--scenario", str(ROOT / "scenarios" / "tabletop_19.toml"), "--robots", "3",
              "--duration", "2", "--variant", "today"]
    src, rep = tmp_path / "src", tmp_path / "rep"
    assert bench.main(common + ["--stream", str(src)]) == 0
    assert bench.main(common + ["--stream", str(rep), "--drive-from", str(src)]) == 0
    np.testing.assert_array_equal(np.load(rep / "trajectory_seed1.npy"),
                                  np.load(src / "trajectory_seed1.npy"))
    # the same build driven by its own commands maps exactly what it mapped
    np.testing.assert_array_equal(np.load(rep / "maps_today_seed1_t2.npz")["maps"],
                                  np.load(src / "maps_today_seed1_t2.npz")["maps"])
    # a seed the source never ran is refused with its reason ...
    with pytest.raises(SystemExit, match="commands_seed2.bin is missing"):
        bench.main(common + ["--stream", str(tmp_path / "other"), "--drive-from", str(src),
                             "--first-seed", "2"])
    # ... and so is a replay whose trajectories are not the recorded ones: here the robots are
    # driven by zero commands (so the replay does read the file) against the moving run's
    # trajectories; never silently compared
    still = tmp_path / "still"
    still.mkdir()
    size = (src / "commands_seed1.bin").stat().st_size
    (still / "commands_seed1.bin").write_bytes(bytes(size))
    (still / "trajectory_seed1.npy").write_bytes((src / "trajectory_seed1.npy").read_bytes())
    with pytest.raises(SystemExit, match="trajectories differ"):
        bench.main(common + ["--stream", str(tmp_path / "other"), "--drive-from", str(still)])


def test_the_variants_table_gives_one_row_per_run_with_the_thin_split(tmp_path, capsys):
    bench = _bench()
    common = ["--scenario", str(ROOT / "scenarios" / "tabletop_19.toml"), "--robots", "3",
              "--duration", "2"]
    src, rep = tmp_path / "src", tmp_path / "rep"
    assert bench.main(common + ["--stream", str(src), "--variant", "today"]) == 0
    assert bench.main(common + ["--stream", str(rep), "--variant", "today",
                                "--drive-from", str(src)]) == 0
    capsys.readouterr()
    assert bench.main(common + ["--seeds", "2", "--variants",
                                f"main={src},replay={rep},none={tmp_path / 'none'}"]) == 0
    rows = [r for r in capsys.readouterr().out.splitlines() if r.startswith("| ")]
    assert rows[0].startswith("| seed | variant | frozen IoU | TFRR | outer TFRR | interior")
    by = {tuple(c.strip() for c in r.split("|")[1:3]): r for r in rows[1:]}
    assert set(by) == {(s, v) for s in ("1", "2") for v in ("main", "replay", "none")}
    assert "not run" in by[("2", "main")] and "not run" in by[("1", "none")]
    # the replay maps what the source mapped: the same figures, and no thin cell lost
    cells = [by[("1", v)].split("|") for v in ("main", "replay")]
    assert cells[0][3:8] == cells[1][3:8]
    assert cells[1][9].strip() == "0 / 0"
    with pytest.raises(SystemExit, match="NAME=DIR"):
        bench.main(common + ["--variants", str(src)])
