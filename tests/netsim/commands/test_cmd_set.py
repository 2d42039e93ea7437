"""`--set section.key=value`: every scenario key from the command line, in command-line order."""

import json
import re

import pytest

from netsim.cli import build_parser, main
from netsim.commands._overrides import overrides_of
from netsim.reports.summary_text import DELIVERED_NOTE, format_summary
from netsim.runs.sweep import load_sweep, points
from netsim.scenario import load_scenario


def budget_robots(capsys, *argv):
    assert main(["budget", *argv, "--json"]) in (0, 1)
    return json.loads(capsys.readouterr().out)["robots"]


def test_set_and_shorthands_apply_in_command_line_order(capsys):
    assert budget_robots(capsys, "--set", "swarm.robots=40") == 40
    assert budget_robots(capsys, "--set", "swarm.robots=40", "--robots", "3") == 3
    assert budget_robots(capsys, "--robots", "3", "--set", "swarm.robots=40") == 40


def test_values_are_typed_and_validated_like_the_file():
    cfg = load_scenario(None, sets=[
        ("radio.loss_p", "0.25", "--set radio.loss_p"),
        ("contacts.schedule", "ring", "--set contacts.schedule"),
        ("run.settle_s", "10", "--set run.settle_s"),
        ("stack.impl", '"firmware"', "--set stack.impl"),
    ])
    assert cfg.radio.loss_p == 0.25 and cfg.contacts.schedule == "ring"
    assert cfg.run.settle_s == 10.0 and cfg.stack.impl == "firmware"
    cfg = load_scenario(None, sets=[("run.settle_s", "none", "--set run.settle_s")])
    assert cfg.run.settle_s is None


@pytest.mark.parametrize(
    ("arg", "message"),
    [
        ("swarm.robotz=4", "--set swarm.robotz: unknown key 'swarm.robotz'; allowed keys in "
                           "[swarm]: robots, rate_hz, speed_mps, diameter_m"),
        ("swarn.robots=4", "--set swarn.robots: unknown section 'swarn'; allowed sections: "),
        ("swarm.robots=abc", "--set swarm.robots: got 'abc' (string); allowed an integer with "
                             "1 <= value <= "),
        ("contacts.schedule=rnig", "--set contacts.schedule: got 'rnig'; allowed one of "
                                   "'radio', 'ring'"),
        ("radio.loss_p=1.5", "--set radio.loss_p: got 1.5; allowed"),
        ("robots", "--set: got 'robots'; allowed section.key=value"),
    ],
)
@pytest.mark.parametrize("command", ["budget", "run", "compare"])
def test_bad_set_exits_2_naming_the_key(tmp_path, capsys, arg, message, command):
    extra = [] if command == "budget" else ["--out", str(tmp_path), "--no-progress"]
    try:
        rc = main([command, "--set", arg, *extra])
    except SystemExit as exc:  # a malformed --set is argparse's usage error
        rc = exc.code
    assert rc == 2
    assert message in capsys.readouterr().err
    assert not list(tmp_path.iterdir())  # nothing ran


def test_sweep_set_changes_the_base_scenario_and_the_run_ids(tmp_path):
    p = tmp_path / "sw.toml"
    p.write_text('[sweep]\nscenario = "randomized_clutter"\nrunner = "budget"\n'
                 '[sweep.grid]\n"swarm.robots" = [2, 3]\n')
    spec = load_sweep(p)
    plain = points(spec)
    lossy = points(spec, [("radio.loss_p", "0.3", "--set radio.loss_p")])
    assert [pt.config.radio.loss_p for pt in lossy] == [0.3, 0.3]
    assert [pt.config.robots for pt in lossy] == [2, 3]  # the grid still wins over --set
    assert {pt.run_id for pt in plain}.isdisjoint(pt.run_id for pt in lossy)


def test_run_summary_table_is_rounded_and_says_what_is_missing(tmp_path, capsys):
    assert main(["run", "--set", "swarm.robots=2", "--set", "run.duration_s=1", "--out",
                 str(tmp_path), "--no-progress", "--no-gif"]) == 0
    out = capsys.readouterr().out
    assert "None" not in out
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["robots"] == 2 and summary["sim_s"] == 1.0
    line = next(ln for ln in out.splitlines() if "(iou)" in ln)
    assert line.split()[-1] == f"{summary['iou']:.3f}"


def test_quiet_and_verbose_run_output(tmp_path, capsys):
    argv = ["run", "--robots", "2", "--duration", "1", "--out", str(tmp_path), "--no-gif"]
    assert main([*argv, "-q"]) == 0
    quiet = capsys.readouterr().out.splitlines()
    assert len(quiet) == 1 and quiet[0].startswith("wrote summary.json")
    assert main([*argv, "-v"]) == 0
    verbose = capsys.readouterr().out
    assert "every other figure:" in verbose and "    updates_seen: " in verbose
    assert "None" not in verbose


def test_summary_text_units_missing_values_and_deliveries():
    s = {"robots": 3, "sim_s": 2.0, "wall_s": 0.123456, "real_time_factor": 16.2,
         "iou": 0.123456789, "consensus_time_s": None,
         "consensus_reason": "never: 5 cells still differ", "packet_bytes_p50": None,
         "packets_sent": 10, "packets_delivered": 20, "measured_B_s": None}
    text = format_summary(s, "x")
    assert "consensus time (consensus_time_s)" in text
    assert "none: never: 5 cells still differ" in text
    assert "none: no packet sent" in text
    assert "none: no window in which the contacts connect every robot" in text
    assert "0.123\n" in text and "None" not in text
    assert DELIVERED_NOTE in text
    rows = [re.match(r"^  .*?\(\w+\)\s{2,}(?=\S)", ln) for ln in text.splitlines()[1:]
            if not ln.startswith("  note")]
    assert len(rows) == 6 and all(rows)
    assert len({m.end() for m in rows if m}) == 1  # one value column


@pytest.mark.parametrize("command", ["run", "compare", "budget"])
def test_map_loader_is_the_shorthand_of_its_key_in_command_line_order(command, tmp_path):
    ros_map = tmp_path / "m.yaml"  # only checked to be a file here: the loader reads it later
    ros_map.write_text("image: m.pgm\n")

    def loader(*argv):
        args = build_parser().parse_args([command, "real_map", "--map", str(ros_map), *argv])
        return load_scenario("real_map", sets=overrides_of(args)).arena.map_loader

    assert loader() == "nav2"  # the schema's default
    assert loader("--map-loader", "map_server") == "map_server"
    assert loader("--map-loader", "map_server", "--set", "arena.map_loader=nav2") == "nav2"
    assert loader("--set", "arena.map_loader=nav2", "--map-loader", "map_server") == "map_server"


def test_an_unknown_map_loader_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["run", "real_map", "--map-loader", "ros2"])
    assert exc.value.code == 2
    assert "--map-loader: invalid choice: 'ros2'" in capsys.readouterr().err
