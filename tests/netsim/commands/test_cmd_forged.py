"""`netsim forged`: the forged-robot study on the command line (the study itself:
tests/netsim/runs/test_forged.py). One simulated second per run.
"""

import json

import pytest

from netsim.cli import main

SCENARIO = "scenarios/forged_robot.toml"


def test_the_forged_command_prints_the_summary_and_names_bad_input(capsys, tmp_path):
    out = tmp_path / "run.json"
    assert main(["forged", SCENARIO, "--auth", "on", "--duration", "1", "--out", str(out),
                 "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed == json.loads(out.read_text())
    assert printed["blackout_final_max"] == 0.0 and printed["auth_trailer_bytes"] == 14
    assert printed["stack"] == "python" and printed["attack_frames_sent"]["saturate"] > 0
    assert main(["forged", SCENARIO, "--forgers", "7", "--duration", "1"]) == 2
    assert "netsim forged: error:" in capsys.readouterr().err
    assert main(["forged", SCENARIO, "--insider"]) == 2
    assert "insider needs auth" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:  # argparse's own exit for a malformed list
        main(["forged", SCENARIO, "--forgers", "0,x"])
    assert exc.value.code == 2 and "comma-separated robot ids" in capsys.readouterr().err


def test_the_text_summary_names_every_figure(capsys):
    assert main(["forged", "--forgers", "", "--duration", "0.5"]) == 0
    out = capsys.readouterr().out
    for key in ("attack_frames_sent", "blackout_final_max", "iou", "netsim_version"):
        assert f"\n{key}: " in "\n" + out
