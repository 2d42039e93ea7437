"""netsim.errors.read_text_file: the one reader of the scenario TOML and the map YAML."""

import pytest

from netsim.errors import UsageError, read_text_file


def test_reads_utf8_text_with_its_newlines(tmp_path):
    f = tmp_path / "a.toml"
    f.write_bytes("x = 1\r\ny = \"é\"\r".encode())
    assert read_text_file(f, "scenario", "a UTF-8 TOML file") == "x = 1\r\ny = \"é\"\r"


def test_not_utf8_names_the_file_the_byte_and_what_is_allowed(tmp_path):
    f = tmp_path / "m.yaml"
    f.write_bytes(b"image: m.pgm\n\xc3(")
    with pytest.raises(UsageError) as exc:
        read_text_file(f, "the map YAML", "a ROS map_server .yaml file")
    assert str(exc.value) == (f"{f}: the map YAML is not UTF-8 text (byte 0xc3 at offset 13); "
                              "allowed a ROS map_server .yaml file")


def test_unreadable_names_the_file_and_the_reason(tmp_path):
    with pytest.raises(UsageError) as exc:
        read_text_file(tmp_path / "none.toml", "sweep file", "a UTF-8 TOML file")
    assert str(exc.value).startswith(f"{tmp_path / 'none.toml'}: cannot read sweep file (")
    with pytest.raises(UsageError, match="cannot read scenario"):
        read_text_file(tmp_path, "scenario", "a UTF-8 TOML file")  # a folder


# --- check_limits: the one range check of the engine's and the meters' config dataclasses.

class _Obj:
    def __init__(self, **kw):
        self.__dict__.update(kw)


def test_check_limits_accepts_the_bounds_and_names_the_first_field_outside():
    from netsim.errors import Limit, check_limits

    limits = (Limit(("a", "b"), 0, 8, integer=True), Limit(("c",), 0, float("inf"), lo_open=True))
    check_limits(_Obj(a=0, b=8, c=1e-9), limits)
    with pytest.raises(UsageError) as exc:
        check_limits(_Obj(a=0, b=9, c=-1.0), limits, "x.")
    assert str(exc.value) == "x.b = 9; allowed: an integer in 0..8"
    with pytest.raises(UsageError) as exc:
        check_limits(_Obj(a=0, b=8, c=0), limits)
    assert str(exc.value) == "c = 0; allowed: a number > 0"


@pytest.mark.parametrize("bad", [8.0, "3", None, -1])
def test_check_limits_integer_rows_refuse_other_types(bad):
    from netsim.errors import Limit, check_limits

    with pytest.raises(UsageError, match="allowed: an integer in 0..8"):
        check_limits(_Obj(a=bad), (Limit(("a",), 0, 8, integer=True),))


@pytest.mark.parametrize("bad", [float("nan"), "1", None, 1.5])
def test_check_limits_number_rows_refuse_nan_and_non_numbers(bad):
    from netsim.errors import Limit, check_limits

    with pytest.raises(UsageError, match=r"allowed: a number in \(0, 1\]$"):
        check_limits(_Obj(a=bad), (Limit(("a",), 0, 1, lo_open=True),))


def _config(name):
    from netsim.engine.clock import ComputeCost, RobotTiming
    from netsim.engine.loss import LogDistance
    from netsim.engine.mac import MacConfig
    from netsim.metrics.meters import EnergyConfig
    from netsim.world.world import BodyConfig, SensorConfig

    return {"mac": MacConfig, "energy": EnergyConfig, "loss": LogDistance,
            "timing": RobotTiming, "compute": ComputeCost, "body": BodyConfig,
            "sensor": SensorConfig}[name]


@pytest.mark.parametrize(("config", "kw", "msg"), [
    ("mac", {"cw": 2000}, "cw = 2000; allowed: an integer in 0..1023"),
    ("mac", {"slot_us": 0}, "slot_us = 0; allowed: an integer in 1..100000000"),
    ("energy", {"tx_ma": 6000.0}, "energy.tx_ma = 6000.0; allowed: a number in 0..5000"),
    ("energy", {"clock_hz": 0.0}, "energy.clock_hz = 0.0; allowed: a number > 0"),
    ("loss", {"exponent": 9.0}, "exponent = 9.0; allowed: a number in 1.0..8.0"),
    ("loss", {"d0_m": 0.0}, "d0_m = 0.0; allowed: a number > 0.0"),
    ("loss", {"sigma_db": float("nan")}, "sigma_db = nan; allowed: a number in 0.0..20.0"),
    ("loss", {"wall_db_per_cell": -1.0}, "wall_db_per_cell = -1.0; allowed: a number >= 0.0"),
    ("timing", {"period_us": 999}, "period_us = 999; allowed: an integer in 1000..10000000"),
    ("timing", {"drift_ppm_max": -1.0}, "drift_ppm_max = -1.0; allowed: a number in 0.0..1000.0"),
    ("timing", {"period_us": 1_000, "jitter_us": 1_000},
     "jitter_us = 1000; allowed: an integer in 0..999"),
    ("compute", {"tfc_us": 1.5}, "compute.tfc_us = 1.5; allowed: an integer in 0..10000000"),
    ("body", {"radius_m": 0.0}, "body.radius_m = 0.0; allowed: a number in 0.001..1.0"),
    ("body", {"max_angular_accel_rad_s2": 1e4},
     "body.max_angular_accel_rad_s2 = 10000.0; allowed: a number in 0.0..1000.0"),
    ("sensor", {"beams": 0}, "sensor.beams = 0; allowed: a number in 1..360"),
    ("sensor", {"slip_p": float("nan")}, "sensor.slip_p = nan; allowed: a number in 0.0..1.0"),
    ("sensor", {"gyro_bias_walk_rad_s2": 11.0},
     "sensor.gyro_bias_walk_rad_s2 = 11.0; allowed: a number in 0.0..10.0"),
])
def test_the_configs_say_the_field_and_its_range(config, kw, msg):
    with pytest.raises(UsageError) as exc:
        _config(config)(**kw)
    assert str(exc.value) == msg


def test_the_bounds_themselves_are_allowed():
    _config("loss")(wall_db_per_wall=0.0, wall_db_per_cell=0.0)
    _config("timing")(period_us=1_000, jitter_us=999)
    _config("mac")(min_be=0, max_be=8, cw=1023, slot_us=100_000_000)
    _config("body")(radius_m=0.001, max_speed_m_s=0.0, max_angular_accel_rad_s2=1000.0)
    _config("sensor")(beams=360, max_range_m=0.01, slip_p=1.0, gyro_bias_walk_rad_s2=10.0)


def test_check_arg_names_the_argument():
    from netsim.errors import Limit, check_arg

    check_arg("dt_s", 1.0, Limit(("dt_s",), 1e-6, 1.0))
    with pytest.raises(UsageError) as exc:
        check_arg("dt_s", 0.0, Limit(("dt_s",), 1e-6, 1.0))
    assert str(exc.value) == "dt_s = 0.0; allowed: a number in 1e-06..1.0"
