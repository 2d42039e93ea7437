"""`netsim channel` radio and MAC names: aliases, the PHY a MAC implies, the exit-2 mismatch."""

import json

import pytest

from netsim.cli import main


def channel_json(capsys, *argv):
    code = main(["channel", *argv, "--load", "0.3", "--nodes", "5", "--duration", "0.5",
                 "--json"])
    return code, json.loads(capsys.readouterr().out) if code == 0 else None


def test_csma_ca_154_without_radio_runs_on_the_802154_phy(capsys):
    code, res = channel_json(capsys, "--mac", "csma-ca-154")
    assert code == 0
    assert res["radio"] == "ieee802154"
    assert res["frame_time_us"] == 192 + (11 + 110) * 32  # 4064 us, not ESP-NOW's 1416


@pytest.mark.parametrize(
    ("argv", "radio", "frame_us"),
    [
        (["--mac", "aloha", "--radio", "802.15.4"], "ieee802154", 4064),
        (["--mac", "aloha", "--radio", "ieee802154"], "ieee802154", 4064),
        (["--mac", "aloha", "--radio", "ble-ext"], "ble-ext-adv", 40 + (18 + 110) * 8),
        (["--mac", "csma", "--radio", "ble-ext-adv"], "ble-ext-adv", 40 + (18 + 110) * 8),
        (["--mac", "espnow"], "espnow-v1", 192 + (43 + 110) * 8),
        (["--mac", "espnow", "--radio", "espnow-v2"], "espnow-v2", 192 + (43 + 110) * 8),
    ],
)
def test_old_and_new_spellings_give_the_canonical_name(capsys, argv, radio, frame_us):
    code, res = channel_json(capsys, *argv)
    assert code == 0 and res["radio"] == radio and res["frame_time_us"] == frame_us


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--mac", "csma-ca-154", "--radio", "espnow-v1"],
         "--mac 'csma-ca-154' does not run on --radio 'espnow-v1' (it runs on ieee802154); "
         "allowed on espnow-v1: aloha, slotted-aloha, csma, espnow"),
        (["--mac", "espnow", "--radio", "802.15.4"],
         "--mac 'espnow' does not run on --radio 'ieee802154' (it runs on espnow-v1/espnow-v2)"
         "; allowed on ieee802154: aloha, slotted-aloha, csma, csma-ca-154"),
    ],
)
def test_a_mac_foreign_to_the_radio_exits_2_with_one_line(capsys, argv, message):
    assert main(["channel", *argv, "--load", "0.3"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and "Traceback" not in err


def test_help_lists_the_registry(capsys):
    with pytest.raises(SystemExit):
        main(["channel", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "ieee802154 (= 802.15.4)" in out and "ble-ext-adv (= ble-ext)" in out
    assert "csma-ca-154 [ieee802154 only]" in out


def test_sweep_grids_take_either_spelling_and_store_the_canonical_name(tmp_path):
    from netsim.errors import UsageError
    from netsim.runs.sweep import load_sweep, points

    chan = tmp_path / "chan.toml"
    chan.write_text("[sweep]\nrunner = 'channel'\n[sweep.grid]\n"
                    "mac = ['csma-ca-154']\nradio = ['802.15.4', 'ieee802154']\n")
    with pytest.raises(UsageError, match=r"chan\.toml: sweep\.grid: \{'mac': 'csma-ca-154', "
                       r"'radio': '802\.15\.4'\} and .* are the same run"):  # one radio twice
        points(load_sweep(chan))
    chan.write_text("[sweep]\nrunner = 'channel'\n[sweep.grid]\nmac = ['csma-ca-154', 'aloha']\n")
    radios = {p.config.mac: p.config.radio for p in points(load_sweep(chan))}
    assert radios == {"csma-ca-154": "ieee802154", "aloha": "espnow-v1"}  # the implied PHY
    scen = tmp_path / "scen.toml"
    scen.write_text("[sweep]\nrunner = 'budget'\nscenario = 'lab_hall_40'\n[sweep.grid]\n"
                    "'radio.profile' = ['802.15.4', 'ble-ext']\n")
    got = [(p.config.radio.profile, p.config.radio.mac_kind) for p in points(load_sweep(scen))]
    assert got == [("ieee802154", "csma-ca-154"), ("ble-ext-adv", "aloha")]
