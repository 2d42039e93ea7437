"""Bad input a new user meets: files that are not text, stacks without a mapper, Ctrl-C.

Each must end in one line on stderr naming the file, field or argument, exit code 2 (130 for
Ctrl-C), and never a traceback.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from netsim.cli import main
from netsim.runs.sweep import finished_ids

REPO = Path(__file__).resolve().parents[3]
NOT_UTF8 = b"\xff\xfe[scenario]\nname = \"\x80\x81\"\n"
FIRMWARE_PAIRS = "the firmware stack supports mapper atop or bresenham with merge scc"


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


@pytest.mark.parametrize("command", ["run", "budget", "compare"])
def test_scenario_file_that_is_not_utf8_exits_2(tmp_path, capsys, command):
    bad = tmp_path / "binary.toml"
    bad.write_bytes(NOT_UTF8)
    extra = ["--out", str(tmp_path / "o"), "--no-progress"] if command != "budget" else []
    assert main([command, str(bad), *extra]) == 2
    line = one_line(capsys.readouterr().err)
    assert f"{bad}: scenario is not UTF-8 text (byte 0xff at offset 0)" in line
    assert not (tmp_path / "o").exists()  # stopped before anything ran


def test_sweep_file_that_is_not_utf8_exits_2(tmp_path, capsys):
    bad = tmp_path / "binary.toml"
    bad.write_bytes(NOT_UTF8)
    assert main(["sweep", str(bad), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    assert f"{bad}: sweep file is not UTF-8 text" in one_line(capsys.readouterr().err)
    assert not (tmp_path / "o").exists()


def test_sweep_naming_a_scenario_file_that_is_not_utf8_exits_2(tmp_path, capsys):
    (tmp_path / "binary.toml").write_bytes(NOT_UTF8)
    sweep = tmp_path / "sw.toml"
    sweep.write_text('[sweep]\nscenario = "binary.toml"\n')
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    assert "binary.toml: scenario is not UTF-8 text" in one_line(capsys.readouterr().err)


def _map(tmp_path: Path, yaml: bytes, pgm: bytes) -> Path:
    (tmp_path / "m.pgm").write_bytes(pgm)
    path = tmp_path / "map.yaml"
    path.write_bytes(yaml)
    return path


GOOD_YAML = (b"image: m.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\n"
             b"occupied_thresh: 0.65\nfree_thresh: 0.196\nnegate: 0\n")


@pytest.mark.parametrize(
    ("yaml", "pgm", "message"),
    [
        (b"\xff\xfe" + GOOD_YAML, b"P5\n2 2\n255\n\0\0\0\0",
         "map.yaml: the map YAML is not UTF-8 text (byte 0xff at offset 0)"),
        (GOOD_YAML, b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR",
         "m.pgm: not a readable image ("),
        (GOOD_YAML, b"P5\n\xff\xfe 2\n255\n\0\0\0\0",
         "m.pgm: PGM width/height/maxval are not integers"),
        (GOOD_YAML, b"P5\n4 4\n255\n\0\0\0", "m.pgm: PGM raster has 3 bytes, needs 16"),
    ],
)
def test_map_files_that_do_not_decode_exit_2(tmp_path, capsys, yaml, pgm, message):
    ros_map = _map(tmp_path, yaml, pgm)
    assert main(["run", "real_map", "--map", str(ros_map), "--out", str(tmp_path / "o"),
                 "--no-progress"]) == 2
    assert message in one_line(capsys.readouterr().err)
    assert not (tmp_path / "o").exists()  # the map is read before --out is made


@pytest.mark.parametrize(
    ("yaml", "message"),
    [
        (GOOD_YAML.replace(b"resolution: 0.05\n", b""), "map.yaml: missing key(s) resolution"),
        (GOOD_YAML.replace(b"negate: 0", b"negate: maybe"), "map.yaml: negate = 'maybe'"),
        (GOOD_YAML.replace(b"0.0, 0.0, 0.0", b"0.0, 0.0, north"), "map.yaml: origin = "),
        (GOOD_YAML + b"mode: [raw]\n", "map.yaml: mode = ['raw']"),
        (GOOD_YAML + b"origin_frame: {a: [\n", "map.yaml:8: not valid YAML"),
        (GOOD_YAML.replace(b"m.pgm", b"/nowhere/office.png"),
         "map.yaml: image /nowhere/office.png: cannot read the map image"),
    ],
)
@pytest.mark.parametrize("command", ["run", "compare"])
def test_bad_map_keys_exit_2_naming_file_and_key_before_writing(tmp_path, capsys, yaml, message,
                                                                 command):
    ros_map = _map(tmp_path, yaml, b"P5\n2 1\n255\n\0\xfe")
    out = tmp_path / "o"
    assert main([command, "real_map", "--map", str(ros_map), "--out", str(out),
                 "--no-progress"]) == 2
    assert message in one_line(capsys.readouterr().err)
    assert not out.exists()


BAD_MAPS = [
    (GOOD_YAML.replace(b"resolution: 0.05\n", b""), "map.yaml: missing key(s) resolution"),
    (GOOD_YAML.replace(b"negate: 0", b"negate: maybe"), "map.yaml: negate = 'maybe'"),
    (GOOD_YAML.replace(b"m.pgm", b"/nowhere/office.png"),
     "map.yaml: image /nowhere/office.png: cannot read the map image"),
]


@pytest.mark.parametrize(("yaml", "message"), BAD_MAPS)
def test_a_sweep_reads_its_maps_before_writing(tmp_path, capsys, yaml, message):
    ros_map = _map(tmp_path, yaml, b"P5\n2 1\n255\n\0\xfe")
    sweep = tmp_path / "sw.toml"
    sweep.write_text('[sweep]\nscenario = "real_map"\nseeds = 1\n')
    out = tmp_path / "o"
    assert main(["sweep", str(sweep), "--set", f"arena.map={ros_map}", "--out", str(out),
                 "--no-progress"]) == 2
    assert message in one_line(capsys.readouterr().err)
    assert not out.exists()  # no runs/ folder: nothing ran on a worker


def test_a_sweep_over_maps_reads_every_map_before_writing(tmp_path, capsys):
    good = _map(tmp_path, GOOD_YAML, b"P5\n2 1\n255\n\0\xfe")
    bad = tmp_path / "bad.yaml"
    bad.write_bytes(GOOD_YAML.replace(b"negate: 0", b"negate: maybe"))
    (tmp_path / "s.toml").write_text(f'[arena]\nkind = "map"\nmap = "{good}"\n')
    sweep = tmp_path / "sw.toml"
    sweep.write_text(f'[sweep]\nscenario = "s.toml"\nseeds = [0, 1]\n[sweep.grid]\n'
                     f'"arena.map" = ["{good}", "{bad}"]\n')
    out = tmp_path / "o"
    assert main(["sweep", str(sweep), "--out", str(out), "--no-progress"]) == 2
    assert f"{bad}: negate = 'maybe'" in one_line(capsys.readouterr().err)
    assert not out.exists()


@pytest.mark.parametrize(("yaml", "message"), BAD_MAPS)
def test_forged_reads_its_map_before_writing(tmp_path, capsys, yaml, message):
    ros_map = _map(tmp_path, yaml, b"P5\n2 1\n255\n\0\xfe")
    scenario = tmp_path / "s.toml"
    scenario.write_text(f'[arena]\nkind = "map"\nmap = "{ros_map}"\n[swarm]\nrobots = 2\n')
    out = tmp_path / "o.json"
    assert main(["forged", str(scenario), "--out", str(out)]) == 2
    assert message in one_line(capsys.readouterr().err)
    assert not out.exists()


def test_forged_refuses_an_out_file_it_cannot_write_before_the_run(tmp_path, capsys):
    out = tmp_path / "no_such_folder" / "o.json"
    assert main(["forged", "--duration", "600", "--out", str(out)]) == 2  # refused at once
    assert f"--out: cannot write {out}: no such folder" in one_line(capsys.readouterr().err)
    assert main(["forged", "--duration", "600", "--out", str(tmp_path)]) == 2
    assert f"--out: cannot write {tmp_path}: it is a folder" in one_line(capsys.readouterr().err)


def test_a_bad_map_loader_in_a_scenario_exits_2(tmp_path, capsys):
    scenario = tmp_path / "s.toml"
    scenario.write_text('[arena]\nkind = "map"\nmap = "m.yaml"\nmap_loader = "ros2"\n')
    assert main(["run", str(scenario), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    line = one_line(capsys.readouterr().err)
    assert f"{scenario}: arena.map_loader: got 'ros2'" in line and "'map_server'" in line
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    "flags", [["--mapper", "logodds"], ["--merge", "mean"],
              ["--mapper", "logodds", "--merge", "mean"]])
def test_firmware_stack_with_a_python_only_baseline_exits_2_before_running(
        tmp_path, capsys, flags):
    out = tmp_path / "o"
    assert main(["run", "--stack", "firmware", *flags, "--out", str(out), "--no-progress"]) == 2
    line = one_line(capsys.readouterr().err)
    assert "stack: impl 'firmware' with mapper" in line and FIRMWARE_PAIRS in line
    assert not out.exists()


def test_firmware_stack_with_logodds_in_a_scenario_file_exits_2(tmp_path, capsys):
    scenario = tmp_path / "fw.toml"
    scenario.write_text('[stack]\nimpl = "firmware"\nmapper = "logodds"\n')
    assert main(["budget", str(scenario)]) == 2
    line = one_line(capsys.readouterr().err)
    assert line.startswith(f"netsim budget: error: {scenario}: stack:") and FIRMWARE_PAIRS in line


def test_firmware_pairs_in_a_sweep_grid_stop_before_running(tmp_path, capsys):
    sweep = tmp_path / "sw.toml"
    sweep.write_text('[sweep]\nscenario = "randomized_clutter"\n[sweep.grid]\n'
                     '"stack.impl" = ["python", "firmware"]\n"stack.merge" = ["scc", "mean"]\n')
    out = tmp_path / "o"
    assert main(["sweep", str(sweep), "--out", str(out), "--no-progress"]) == 2
    assert FIRMWARE_PAIRS in one_line(capsys.readouterr().err)
    assert not out.exists()


def test_supported_firmware_pairs_still_run(tmp_path, capsys):
    assert main(["run", "--stack", "firmware", "--mapper", "bresenham", "--robots", "2",
                 "--duration", "1", "--out", str(tmp_path), "--no-progress", "--no-gif",
                 "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert (rep["summary"]["stack"], rep["summary"]["mapper"]) == ("firmware", "bresenham")


def test_run_help_names_the_firmware_pairs(capsys):
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    help_text = " ".join(capsys.readouterr().out.split())  # argparse wraps lines
    assert FIRMWARE_PAIRS in help_text


def test_version(capsys):
    from netsim import __version__

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out == f"netsim {__version__}\n"


# --- Ctrl-C: a real SIGINT to a real process -----------------------------------------------

WAIT_S = 120  # generous bounds: a loaded machine is slow to start; nothing is timed


@pytest.fixture(autouse=True)
def _sigint_not_ignored():
    """Let the child see SIGINT even where pytest itself was started with it ignored.

    A shell starts a background job with SIGINT ignored, the child would inherit that and
    Python would then install no KeyboardInterrupt handler. A caught signal is reset to its
    default on exec, so catching it here for the test's duration is enough.
    """
    before = signal.getsignal(signal.SIGINT)
    if before == signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    if before == signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def _env(tmp_path: Path) -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), str(tmp_path)])}


def _wait_for(proc: subprocess.Popen, ready) -> None:
    deadline = time.monotonic() + WAIT_S
    while time.monotonic() < deadline and proc.poll() is None and not ready():
        time.sleep(0.05)
    assert proc.poll() is None, proc.communicate()
    assert ready(), "the command did not start in time"


def _interrupt(proc: subprocess.Popen, group: bool) -> tuple[str, str]:
    try:
        if group:  # what a terminal's Ctrl-C does: the whole process group, workers too
            os.killpg(proc.pid, signal.SIGINT)
        else:
            proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=WAIT_S)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=30)
    return out, err


def test_ctrl_c_in_run_exits_130_with_one_line(tmp_path):
    out = tmp_path / "o"
    cmd = [sys.executable, "-m", "netsim.cli", "run", "--duration", "3600", "--out", str(out),
           "--no-progress"]
    proc = subprocess.Popen(cmd, env=_env(tmp_path), cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    _wait_for(proc, out.is_dir)  # api.run makes the folder just before the simulation
    stdout, stderr = _interrupt(proc, group=False)
    assert proc.returncode == 130, stderr
    line = one_line(stderr)
    assert line.startswith("netsim run: interrupted before the run finished;")
    assert stdout == ""


# Sleeps instead of computing, so that the sweep is mid-way however loaded the machine is.
SLOW_RUNNER = '''
import time

def slow(cfg):
    time.sleep(1.0)
    return {"value": cfg.run.seed}
'''


@pytest.mark.parametrize("group", [False, True], ids=["process", "process-group"])
def test_ctrl_c_in_sweep_says_what_is_saved_and_resumes(tmp_path, group):
    (tmp_path / "slow_runner_mod.py").write_text(SLOW_RUNNER)
    sweep = tmp_path / "sw.toml"
    sweep.write_text('[sweep]\nscenario = "randomized_clutter"\n'
                     'runner = "slow_runner_mod:slow"\nseeds = 40\n')
    out = tmp_path / "o"
    runs = out / "runs"
    cmd = [sys.executable, "-m", "netsim.cli", "sweep", str(sweep), "--out", str(out),
           "--workers", "2", "--no-progress", "--json"]
    proc = subprocess.Popen(cmd, env=_env(tmp_path), cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    _wait_for(proc, lambda: runs.is_dir() and len(finished_ids(runs)) >= 2)
    stdout, stderr = _interrupt(proc, group)
    assert proc.returncode == 130, stderr
    line = one_line(stderr)
    saved = len(finished_ids(runs))
    assert 2 <= saved < 40
    assert line == (f"netsim sweep: interrupted: {saved} of 40 runs saved in {runs}; run the "
                    "same command again to resume (saved runs are skipped)")
    assert stdout == "" and not list(runs.glob(".*.tmp"))
