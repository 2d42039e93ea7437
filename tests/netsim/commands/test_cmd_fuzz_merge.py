"""`netsim fuzz-merge`: laws held/broken with minimal counterexamples, deterministic output."""

import json
import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from netsim.cli import main
from netsim.reports.merge_laws import check_rule, lww_merge, resolve_rule, serial_newer

FIXTURE = Path(__file__).parent / "fixtures" / "bad_lww.py"

EXAMPLES = "30"


def run_json(capsys, *argv):
    code = main(["fuzz-merge", *argv, "--examples", EXAMPLES, "--json"])
    out = capsys.readouterr().out
    assert out.count("\n") == 1
    rep = json.loads(out)
    return code, rep, {r["law"]: r for r in rep["laws"]}


def test_scc_holds_every_law(capsys):
    code, rep, laws = run_json(capsys, "--rule", "scc")
    assert code == 0 and rep["all_hold"] is True
    assert set(laws) == {
        "idempotence",
        "commutativity",
        "associativity",
        "identity",
        "monotonicity",
        "convergence",
        "version_wrap",
    }
    assert all(r["counterexample"] is None for r in laws.values())
    # the verdict says what was searched, never that the law is proven
    assert laws["commutativity"]["verdict"] == (
        "no counterexample in 1296 small examples and 30 hypothesis examples (seed 0)"
    )


def test_mean_breaks_associativity_identity_and_convergence(capsys):
    code, rep, laws = run_json(capsys, "--rule", "mean")
    assert code == 1 and rep["all_hold"] is False
    assert laws["idempotence"]["holds"] and laws["commutativity"]["holds"]
    for law in ("associativity", "identity", "monotonicity", "convergence", "version_wrap"):
        assert not laws[law]["holds"], law
        assert laws[law]["verdict"] == "broken"
    # the smallest witness: one unit of evidence in cell 0
    assert laws["identity"]["counterexample"] == "a = {0: 0x01}"
    assert laws["identity"]["counterexample_data"] == {"law": "identity", "a": "01" + "00" * 63}
    assert laws["monotonicity"]["violation"] == (
        "merge(a, b) = bottom is not >= b: it lowers cell 0's free evidence from 1 to 0"
    )


def test_lww_is_broken_across_the_wrap_and_output_is_deterministic(capsys):
    code, rep, laws = run_json(capsys, "--rule", "lww")
    assert code == 1
    assert laws["idempotence"]["holds"]
    assert not laws["version_wrap"]["holds"]
    assert "across the wrap" in laws["version_wrap"]["violation"]
    assert not laws["associativity"]["holds"] and not laws["commutativity"]["holds"]
    code2, rep2, _ = run_json(capsys, "--rule", "lww")
    assert rep2 == rep


def test_serial_order_is_cyclic():
    assert serial_newer(0, 100) and serial_newer(100, 200) and serial_newer(200, 0)
    assert not serial_newer(0, 128) and not serial_newer(128, 0)  # undefined pair
    a, c = bytes([0]) + bytes(64), bytes([200]) + bytes(64)
    assert lww_merge(a, c) == a  # 200 is "older" than 0: the newer write is lost


def test_user_function_text_output(tmp_path, monkeypatch, capsys):
    (tmp_path / "my_rules.py").write_text(
        "def nibmax(local, remote):\n"
        "    return bytes(max(a & 240, b & 240) | max(a & 15, b & 15)\n"
        "                 for a, b in zip(local, remote))\n"
        "def maxbyte(local, remote):\n"
        "    return bytes(max(a, b) for a, b in zip(local, remote))\n"
        "def boom(local, remote):\n"
        "    if remote[0] == 3:\n"
        "        raise RuntimeError('three')\n"
        "    return nibmax(local, remote)\n"
        "def short(local, remote):\n"
        "    return local[:10]\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    sys.modules.pop("my_rules", None)
    # a user's own nibble-wise max is the SCC join: every law holds
    assert main(["fuzz-merge", "--rule", "my_rules:nibmax", "--examples", "30"]) == 0
    assert "no law broken in the examples tried (a search, not a proof)" in capsys.readouterr().out
    # byte-wise max is a join of bytes, but not of the two counters: 0x10 beats 0x02 and
    # lowers the free count, so the rank-version goes down
    assert main(["fuzz-merge", "--rule", "my_rules:maxbyte", "--examples", "30"]) == 1
    out = capsys.readouterr().out
    assert "version_wrap   BROKEN" in out and "lowered the rank" in out
    assert "monotonicity   BROKEN" in out
    # a rule that raises breaks laws, it does not crash the checker
    assert main(["fuzz-merge", "--rule", "my_rules:boom", "--examples", "30"]) == 1
    text = capsys.readouterr().out
    assert "BROKEN" in text and "RuntimeError: three" in text
    assert main(["fuzz-merge", "--rule", "my_rules:short", "--examples", "10"]) == 1
    assert "expected 64 bytes" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("rule", "message"),
    [
        ("nope", "--rule: got 'nope'; allowed mean, scc, lww or PACKAGE.MODULE:FUNCTION"),
        ("no_such_module_x:f", "--rule: cannot import module 'no_such_module_x' from "
         "PYTHONPATH or the current folder"),
        ("os:no_such_function", "--rule: 'os' has no function 'no_such_function'"),
    ],
)
def test_bad_rule_exits_2(capsys, rule, message):
    assert main(["fuzz-merge", "--rule", rule]) == 2
    assert message in capsys.readouterr().err


def test_bad_examples_exits_2(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["fuzz-merge", "--examples", "0"])
    assert exc.value.code == 2


def _netsim_without_cwd_on_path(tmp_path: Path, *argv: str) -> subprocess.CompletedProcess[str]:
    # as the `netsim` console script runs: -P keeps the current folder off sys.path
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "PYTHONDONTWRITEBYTECODE", "HYPOTHESIS_STORAGE_DIRECTORY")}
    return subprocess.run(
        [sys.executable, "-P", "-c", "import sys; from netsim.cli import main; "
         "sys.exit(main(sys.argv[1:]))", *argv],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300, check=False,
    )


def test_rule_from_the_current_folder_leaves_no_files_and_replays(tmp_path, capsys):
    shutil.copy(FIXTURE, tmp_path / "bad_lww.py")
    proc = _netsim_without_cwd_on_path(
        tmp_path, "fuzz-merge", "--rule", "bad_lww:merge", "--examples", "20", "--json")
    assert proc.returncode == 1, proc.stderr
    rep = json.loads(proc.stdout)
    laws = {r["law"]: r for r in rep["laws"]}
    comm = laws["commutativity"]
    assert comm["counterexample"] == "a = {0: 0x01}, b = {1: 0x01}"
    assert comm["counterexample_data"] == {
        "law": "commutativity", "a": "01" + "00" * 63, "b": "0001" + "00" * 62}
    assert sorted(os.listdir(tmp_path)) == ["bad_lww.py"]  # no .hypothesis/, no __pycache__
    # the printed replay command checks that very example again: the law breaks on it
    argv = shlex.split(comm["replay"])
    assert argv[:4] == ["netsim", "fuzz-merge", "--rule", "bad_lww:merge"]
    proc = _netsim_without_cwd_on_path(tmp_path, *argv[1:], "--json")
    assert proc.returncode == 1, proc.stderr
    replay = json.loads(proc.stdout)
    assert replay["broken"] and replay["violation"] == comm["violation"]
    # a replay on an example where the law holds exits 0
    ok = json.dumps({"law": "commutativity", "a": "00" * 64, "b": "00" * 64})
    assert main(["fuzz-merge", "--rule", "scc", "--replay", ok]) == 0
    assert "the law holds on this example" in capsys.readouterr().out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_broken_tie_break_is_caught_at_the_default_settings(seed, monkeypatch):
    # issue 16: this rule passed `--examples 50` and the default with `--seed 1`
    rule = resolve_rule(f"{_fixture_module(monkeypatch)}:merge")
    rep = check_rule(rule, seed=seed)
    laws = {r["law"]: r for r in rep["laws"]}
    assert rep["all_hold"] is False
    for law in ("commutativity", "monotonicity", "convergence"):
        assert laws[law]["verdict"] == "broken", law
        assert laws[law]["found_by"] == "small examples"
    # the same minimal witness whatever the seed
    assert laws["commutativity"]["counterexample"] == "a = {0: 0x01}, b = {1: 0x01}"


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_hypothesis_counterexample_minimised_to_the_same_witness_for_every_seed(seed, monkeypatch):
    # out of the small examples' reach, so hypothesis finds it and the final pass minimises
    rule = resolve_rule(f"{_fixture_module(monkeypatch)}:late")
    rep = check_rule(rule, seed=seed, laws=("monotonicity", "commutativity"))
    laws = {r["law"]: r for r in rep["laws"]}
    assert laws["monotonicity"]["found_by"] == f"hypothesis (seed {seed}), then minimised"
    assert laws["monotonicity"]["counterexample"] == "a = {5: 0x30}, b = {0: 0x01}"
    assert laws["commutativity"]["counterexample"] == "a = {0: 0x01}, b = {5: 0x30}"


def test_dropping_free_evidence_is_a_monotonicity_failure(monkeypatch):
    rule = resolve_rule(f"{_fixture_module(monkeypatch)}:forget_free")
    laws = {r["law"]: r for r in check_rule(rule, examples=10)["laws"]}
    assert laws["monotonicity"]["violation"] == (
        "merge(a, b) = bottom is not >= b: it lowers cell 0's free evidence from 1 to 0"
    )


def _fixture_module(monkeypatch) -> str:
    monkeypatch.syspath_prepend(str(FIXTURE.parent))
    return "bad_lww"


@pytest.mark.parametrize(
    ("replay", "message"),
    [
        ("{", "--replay: not JSON"),
        ('{"law": "nope"}', "--replay: got {'law': 'nope'}; allowed a JSON object with"),
        ('{"law": "identity", "a": "zz"}', "--replay: field 'a': got 'zz'; allowed 64 bytes"),
        ('{"law": "identity", "a": "00"}', "--replay: field 'a': got 1 bytes; allowed 64"),
    ],
)
def test_bad_replay_exits_2(capsys, replay, message):
    assert main(["fuzz-merge", "--replay", replay]) == 2
    assert message in capsys.readouterr().err
