"""`netsim fuzz-merge`: laws held/broken with minimal counterexamples, deterministic output."""

import json
import sys

import pytest

from netsim.cli import main
from netsim.reports.merge_laws import lww_merge, serial_newer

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
        "convergence",
        "version_wrap",
    }
    assert all(r["counterexample"] is None for r in laws.values())


def test_mean_breaks_associativity_identity_and_convergence(capsys):
    code, rep, laws = run_json(capsys, "--rule", "mean")
    assert code == 1 and rep["all_hold"] is False
    assert laws["idempotence"]["holds"] and laws["commutativity"]["holds"]
    for law in ("associativity", "identity", "convergence", "version_wrap"):
        assert not laws[law]["holds"], law
    # shrunk to the smallest witness: a single non-bottom value
    assert laws["identity"]["counterexample"] == "a = all 0x01"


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
    assert "all laws hold" in capsys.readouterr().out
    # byte-wise max is a join of bytes, but not of the two counters: 0x10 beats 0x02 and
    # lowers the free count, so the rank-version goes down
    assert main(["fuzz-merge", "--rule", "my_rules:maxbyte", "--examples", "30"]) == 1
    out = capsys.readouterr().out
    assert "version_wrap   BROKEN" in out and "lowered the rank" in out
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
        ("no_such_module_x:f", "--rule: cannot import module 'no_such_module_x'"),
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
