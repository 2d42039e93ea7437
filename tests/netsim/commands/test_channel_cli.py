import json

import pytest

from netsim.cli import main


def test_channel_json_has_the_documented_fields(capsys):
    assert (
        main(
            [
                "channel",
                "--mac",
                "csma",
                "--nodes",
                "10",
                "--load",
                "0.4",
                "--duration",
                "1",
                "--json",
            ]
        )
        == 0
    )
    res = json.loads(capsys.readouterr().out)
    for key in (
        "offered_load",
        "throughput",
        "frame_time_us",
        "frames_sent",
        "frames_ok",
        "collision_fraction",
    ):
        assert key in res
    assert res["frame_time_us"] == 192 + (43 + 110) * 8
    assert 0 < res["throughput"] <= res["measured_offered_load"]


def test_channel_human_summary_is_one_line(capsys):
    assert main(["channel", "--mac", "aloha", "--load", "0.5", "--duration", "1"]) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1 and "S=" in out


@pytest.mark.parametrize(
    ("argv", "name"),
    [
        (["--mac", "aloha", "--load", "-1"], "--load"),
        (["--mac", "nope", "--load", "1"], "--mac"),
        (["--mac", "csma", "--load", "1", "--frame-bytes", "251"], "--frame-bytes"),
        (["--mac", "csma", "--load", "1", "--nodes", "0"], "--nodes"),
        (["--mac", "csma", "--load", "1", "--radio", "lora"], "radio"),
        (["--mac", "csma", "--load", "1", "--sense-delay-us", "-5"], "--sense-delay-us"),
    ],
)
def test_bad_params_exit_2_naming_the_param(capsys, argv, name):
    assert main(["channel", *argv]) == 2
    err = capsys.readouterr().err
    assert name in err and "Traceback" not in err
