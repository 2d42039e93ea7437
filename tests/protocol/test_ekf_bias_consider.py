"""The gyro-bias consider parameter and the slips' mean (decisions 0956, 0957)."""

import math

import pytest
from netsim_protocol import fixed as fx
from netsim_protocol.ekf import BIAS_TICKS, SENSOR_NOISE, CellMap, EkfConfig, FixedEkf, FloatEkf

W = H = 24
ROOM = CellMap(bytes(1 if x in (0, W - 1) or y in (0, H - 1) else 255
                     for y in range(H) for x in range(W)), W, H)
BIAS = EkfConfig(gyro_bias_var_crad2=0.84, gyro_bias_walk_crad2=0.0, map_follow=0.0)


@pytest.mark.parametrize("follow", [0.0, 1.0 / 16])
def test_a_constant_bias_grows_the_heading_variance_quadratically(follow):
    # No updates: the heading error is the drift of a constant bias, k g e_b after k ticks
    # (g = 1 / BIAS_TICKS), plus the white gyro noise: var = P0 + k q + g^2 Pbb k^2.
    cfg = EkfConfig(gyro_bias_var_crad2=0.84, map_follow=follow)
    f = FloatEkf(cfg, 24.0, 20.0, 0.3)
    p0 = f.covariance()[2][2]
    k = 2048
    for _ in range(k):
        f.predict(0.0, 0.0, 0.0)
    g = 1.0 / BIAS_TICKS
    want = p0 + k * cfg.gyro_var_crad2 + g * g * 0.84 * k * k
    assert f.covariance()[2][2] == pytest.approx(want, rel=1e-9)
    assert f.U[2] == pytest.approx(k * g * 0.84, rel=1e-9)  # cov(heading error, bias)
    # Without the parameter the heading variance grows only linearly.
    s = FloatEkf(EkfConfig(map_follow=follow), 24.0, 20.0, 0.3)
    for _ in range(k):
        s.predict(0.0, 0.0, 0.0)
    assert s.covariance()[2][2] == pytest.approx(p0 + k * cfg.gyro_var_crad2, rel=1e-9)


def test_the_fixed_filter_tracks_the_float_reference_with_the_bias():
    fl, fi = FloatEkf(BIAS, 24.0, 20.0, 0.3), FixedEkf(BIAS, 24.0, 20.0, 0.3)
    for _ in range(1500):
        fl.predict(0.2, 0.3, 0.001)
        fi.predict(0.2, 0.3, 0.001)
    pl, pi = fl.covariance(), fi.covariance()
    assert pi[2][2] == pytest.approx(pl[2][2], rel=0.01)
    assert pi[0][2] == pytest.approx(pl[0][2], rel=0.02)
    assert fx.to_float(fi.U[2]) == pytest.approx(fl.U[2], rel=0.01)


@pytest.mark.parametrize("cls", [FixedEkf, FloatEkf])
def test_an_update_moves_the_bias_cross_covariance_not_the_bias_variance(cls):
    f = cls(BIAS, 24.0, 20.0, 0.3, sd_xy_cm=2.0)
    for _ in range(400):
        f.predict(0.0, 0.0, 0.0)
    u_before, pbb_before = list(f.U), f.Pbb
    # the usable beam with the longest lever on the heading
    exps = [e for k in range(16) if (e := f.expected(2 * math.pi * k / 16, ROOM, W, H))]
    exp = max(exps, key=lambda e: abs(fx.to_float(e.h[2]) if cls is FixedEkf else e.h[2]))
    r = fx.to_float(exp.range_cm) if cls is FixedEkf else exp.range_cm
    assert f.update_one(r + 0.5, exp)
    assert f.U != u_before and f.Pbb == pbb_before


@pytest.mark.parametrize("cls", [FixedEkf, FloatEkf])
def test_the_slips_mean_shortens_the_travel(cls):
    plain = cls(EkfConfig(), 24.0, 20.0, 0.0)
    slip = cls(EkfConfig(odom_bias_frac=0.003), 24.0, 20.0, 0.0)
    for f in (plain, slip):
        for _ in range(1000):
            f.predict(0.4, 0.4, 0.0)
    travel = plain.pose()[0] - 24.0
    assert travel == pytest.approx(400.0, rel=1e-3)
    assert slip.pose()[0] - 24.0 == pytest.approx(travel / 1.003, rel=2e-4)


def test_sensor_noise_is_the_world_default_sensors():
    from netsim.world.world import SensorConfig

    s = SensorConfig()
    wheel = math.sqrt(s.odom_noise_frac ** 2 + s.slip_p * (1 - s.slip_p) * s.slip_frac ** 2)
    assert SENSOR_NOISE["odom_frac"] == pytest.approx(wheel, rel=0.01)
    assert SENSOR_NOISE["odom_bias_frac"] == pytest.approx(s.slip_p * s.slip_frac)
    cell_cm = 2.0
    assert SENSOR_NOISE["range_var_cm2"] == pytest.approx(
        (s.range_noise_sd_m * 100) ** 2 + cell_cm * cell_cm / 12, rel=0.01)
    tick_s, calibration_ticks = 0.05, 20
    white = (s.gyro_noise_sd_rad_s * tick_s * 100) ** 2
    assert SENSOR_NOISE["gyro_var_crad2"] == pytest.approx(white, rel=0.01)
    span_crad_per_rad_s = BIAS_TICKS * tick_s * 100
    bias = (s.gyro_noise_sd_rad_s ** 2 / calibration_ticks) * span_crad_per_rad_s ** 2
    assert SENSOR_NOISE["gyro_bias_var_crad2"] == pytest.approx(bias, rel=0.01)
    walk = s.gyro_bias_walk_rad_s2 ** 2 * tick_s * span_crad_per_rad_s ** 2
    assert SENSOR_NOISE["gyro_bias_walk_crad2"] == pytest.approx(walk, rel=0.02)
