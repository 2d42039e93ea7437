"""Radio propagation and capture chosen from a scenario: defaults, translation, bad input."""

import json

import numpy as np
import pytest

from netsim.cli import main
from netsim.engine import ArrayGeometry
from netsim.engine.links import GeometricLinks
from netsim.engine.loss import LogDistance, UnitDisk
from netsim.errors import UsageError
from netsim.runs.engine_run import engine_config, propagation_model, run_simulation
from netsim.runs.swarm import build_swarm
from netsim.scenario import RadioConfig, load_scenario


def test_the_default_radio_is_the_unit_disk_without_capture_as_before():
    cfg = load_scenario(None)
    ec = engine_config(cfg, cfg.robots)
    assert ec.loss == UnitDisk(range_m=cfg.radio.range_m)
    assert ec.capture_db is None


def test_log_distance_and_sinr_capture_reach_the_engine():
    sets = [(f"radio.{k}", v, f"--set radio.{k}") for k, v in (
        ("propagation", "log_distance"), ("tx_power_dbm", -10), ("ref_loss_db", 41.0),
        ("path_loss_exponent", 2.5), ("shadowing_sigma_db", 2.0), ("wall_loss_db", 6.0),
        ("sensitivity_dbm", -90.0), ("capture", "sinr"), ("capture_db", 6.0))]
    cfg = load_scenario(None, sets=sets)
    ec = engine_config(cfg, cfg.robots)
    assert ec.loss == LogDistance(
        tx_power_dbm=-10.0, pl_d0_db=41.0, d0_m=1.0, exponent=2.5, sigma_db=2.0,
        per50_dbm=-90.0, per_width_db=1.0, floor_dbm=-100.0, cs_threshold_dbm=-90.0,
        wall_db_per_cell=0.0, wall_db_per_wall=6.0)
    assert ec.capture_db == 6.0 and ec.sensitivity_dbm == -90.0
    assert isinstance(propagation_model(RadioConfig()), UnitDisk)


def test_a_log_distance_run_with_capture_is_seeded():
    base = [("radio.propagation", "log_distance", "--set"), ("radio.capture", "sinr", "--set"),
            ("radio.tx_power_dbm", -40.0, "--set"), ("radio.path_loss_exponent", 4.0, "--set"),
            ("run.duration_s", 2.0, "--set")]
    a = run_simulation(load_scenario(None, sets=base))
    b = run_simulation(load_scenario(None, sets=base))
    assert a.receptions.equals(b.receptions) and len(a.receptions) > 100
    assert a.packets.equals(b.packets)
    assert a.receptions.rssi_dbm.nunique() > 10  # path loss, not the disk's one slope


def test_the_arena_raster_walls_attenuate_a_scenario_link():
    # Two stations on either side of a wall of the default room's own raster: the link
    # loses wall_loss_db per wall the arena puts on the line of sight, no more.
    cfg = load_scenario(None, sets=[("radio.propagation", "log_distance", "--set"),
                                    ("radio.shadowing_sigma_db", 0.0, "--set"),
                                    ("radio.wall_loss_db", 7.0, "--set")])
    walls = build_swarm(cfg).world.walls
    occ = walls.walls
    res = walls.resolution_m
    ox, oy = walls.origin_m
    # A row with a wall cell between two free cells 10 cells apart: the segment between
    # their centres crosses at least one wall.
    found = None
    for iy in range(occ.shape[0]):
        for ix in range(10, occ.shape[1] - 10):
            if occ[iy, ix] and not occ[iy, ix - 10] and not occ[iy, ix + 10]:
                found = (iy, ix)
                break
        if found:
            break
    assert found is not None
    iy, ix = found
    pos = np.array([[ox + (ix - 9.5) * res, oy + (iy + 0.5) * res],
                    [ox + (ix + 10.5) * res, oy + (iy + 0.5) * res]])
    n_walls = int(walls.walls_crossed(pos[0], pos[1:2])[0])
    assert n_walls >= 1
    model = propagation_model(cfg.radio)
    with_walls = GeometricLinks(model, ArrayGeometry(pos, walls), np.random.default_rng(0))
    open_air = GeometricLinks(model, ArrayGeometry(pos), np.random.default_rng(0))
    got = with_walls.links(0, 0).rssi_list[0]
    free = open_air.links(0, 0).rssi_list[0]
    assert free - got == pytest.approx(7.0 * n_walls, abs=0.25)  # quarter-dB reports


@pytest.mark.parametrize("key, value", [
    ("radio.propagation", "free_space"), ("radio.capture", "strongest"),
    ("radio.capture_db", "-1"), ("radio.path_loss_exponent", "0.5"),
    ("radio.sensitivity_dbm", "10"), ("radio.wall_loss_db", "-3"),
    ("radio.shadowing_sigma_db", "nan"),
])
def test_bad_radio_values_are_exit_2_naming_the_key(key, value, capsys, tmp_path):
    out = tmp_path / "out"
    assert main(["run", "--set", f"{key}={value}", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert key in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_a_bad_radio_key_in_a_file_names_the_file_and_the_key(capsys, tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('[radio]\npropagation = "log_distance"\ncapture = "first"\n')
    assert main(["run", str(f)]) == 2
    err = capsys.readouterr().err
    assert str(f) in err and "radio.capture" in err and "'sinr'" in err
    f.write_text('[radio]\npath_loss = 3.0\n')
    assert main(["run", str(f)]) == 2
    assert "radio.path_loss" in capsys.readouterr().err


def test_radio_config_built_in_code_is_checked_too():
    with pytest.raises(UsageError, match="radio.capture_db"):
        RadioConfig(capture_db=100.0)


def test_the_schema_lists_the_radio_keys(capsys):
    assert main(["scenarios", "--schema", "--json"]) == 0
    schema = json.loads(capsys.readouterr().out)["schema"]
    for prefix in ("radio.propagation = 'disk': one of 'disk', 'log_distance'",
                   "radio.capture = 'none': one of 'none', 'sinr'",
                   "radio.wall_loss_db = 3.0", "radio.sensitivity_dbm = -94.0"):
        assert any(line.startswith(prefix) for line in schema), prefix
