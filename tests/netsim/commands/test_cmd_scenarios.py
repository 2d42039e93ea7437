"""`netsim scenarios` and `--help` of every command of this package."""

import json

import pytest

from netsim.cli import main


def test_scenarios_lists_builtins_with_descriptions(capsys):
    assert main(["scenarios", "--json"]) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1
    items = {s["name"]: s["description"] for s in json.loads(out)["scenarios"]}
    for name in ("randomized_clutter", "tabletop_19", "lab_hall_40", "real_map", "stress",
                 "contacts_ring", "contacts_line", "contacts_matching",
                 "contacts_healing_partition"):
        assert items[name] and "\n" not in items[name]
    assert main(["scenarios"]) == 0
    text = capsys.readouterr().out.splitlines()
    assert len(text) == len(items) and text[0].split()[0] == sorted(items)[0]


def test_schema_listing(capsys):
    assert main(["scenarios", "--schema", "--json"]) == 0
    schema = json.loads(capsys.readouterr().out)["schema"]
    assert any(line.startswith("swarm.robots = 8: an integer with 1 <= value <= 255")
               for line in schema)


@pytest.mark.parametrize(
    "command", ["scenarios", "budget", "fuzz-merge", "run", "sweep", "compare"]
)
def test_every_command_has_help(capsys, command):
    with pytest.raises(SystemExit) as exc:
        main([command, "--help"])
    assert exc.value.code == 0
    assert "usage: netsim " + command in capsys.readouterr().out
