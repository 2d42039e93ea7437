"""The beam updates that consider the heading instead of estimating it (decision 0982)."""

import dataclasses

import pytest
from netsim_protocol.ekf import CellMap, EkfConfig, FixedEkf, FloatEkf
from netsim_protocol.errors import LocalProtocolError

W = H = 24
ROOM = CellMap(bytes(1 if x in (0, W - 1) or y in (0, H - 1) else 255
                     for y in range(H) for x in range(W)), W, H)
BEAMS = [0.0, 0.7, 1.6, 2.5, 3.1, -2.2, -1.5, -0.6]


def _prepared(cls, cfg):
    f = cls(cfg, 20.0, 18.0, 0.35, sd_xy_cm=1.0, sd_theta_rad=0.03)
    for _ in range(5):
        f.predict(0.2, 0.25, 0.002)
    return f


def _first_usable(f):
    for ang in BEAMS:
        exp = f.expected(ang, ROOM, W, H)
        if exp is not None and f._real(exp.h[2]) != 0.0:
            return exp
    raise AssertionError("no usable beam with a heading term")


@pytest.mark.parametrize("follow", [0.0, 1.0 / 16])
def test_the_update_is_the_schmidt_update_with_a_zero_heading_gain(follow):
    # From one state, the held update gives the full update's position and position
    # covariance and its heading cross-covariance, and leaves the heading and its variance.
    full = _prepared(FloatEkf, EkfConfig(map_follow=follow))
    held = _prepared(FloatEkf, EkfConfig(map_follow=follow, heading_consider=1))
    exp = _first_usable(full)
    th0, p22 = held.th, held.P[2][2]
    z = full._real(exp.range_cm) + 1.0  # inside the gate
    assert full.update_one(z, exp) and held.update_one(z, exp)
    assert full.th != th0  # the full update moves the heading: the test can fail
    assert held.th == th0 and held.P[2][2] == p22
    for i in range(2):
        for j in range(3):
            assert held.P[i][j] == pytest.approx(full.P[i][j], rel=1e-12, abs=1e-12)
            assert held.P[j][i] == held.P[i][j]  # symmetric
    assert (held.x, held.y) == pytest.approx((full.x, full.y), rel=1e-12)


@pytest.mark.parametrize("cls", [FixedEkf, FloatEkf])
@pytest.mark.parametrize("follow", [0.0, 1.0 / 16])
def test_the_heading_follows_the_gyro_alone(cls, follow):
    cfg = EkfConfig(map_follow=follow, heading_consider=1)
    f = cls(cfg, 20.0, 18.0, 0.3)
    g = cls(EkfConfig(map_follow=follow, k_max=0), 20.0, 18.0, 0.3)
    ranges = [9.0, 11.0, 14.0, 12.0, 8.0, 10.0, 13.0, 9.5]
    for _ in range(120):
        f.step(0.2, 0.22, 0.003, ranges, [True] * 8, BEAMS, ROOM, W, H)
        g.step(0.2, 0.22, 0.003, ranges, [True] * 8, BEAMS, ROOM, W, H)
    assert f.updates_applied > 20
    assert f.th == g.th  # the same predicts, no update touched it
    assert f.P[2][2] == g.P[2][2]
    assert (f.x, f.y) != (g.x, g.y)  # but the positions were corrected


def test_the_fixed_filter_tracks_the_float_reference():
    cfg = EkfConfig(heading_consider=1)
    fi, fl = FixedEkf(cfg, 20.0, 18.0, 0.3), FloatEkf(cfg, 20.0, 18.0, 0.3)
    ranges = [9.0, 11.0, 14.0, 12.0, 8.0, 10.0, 13.0, 9.5]
    for _ in range(200):
        fi.step(0.2, 0.22, 0.003, ranges, [True] * 8, BEAMS, ROOM, W, H)
        fl.step(0.2, 0.22, 0.003, ranges, [True] * 8, BEAMS, ROOM, W, H)
    assert fi.updates_applied == fl.updates_applied > 0
    assert fi.pose() == pytest.approx(fl.pose(), abs=0.02)
    for a, b in zip(fi.covariance(), fl.covariance(), strict=True):
        assert a == pytest.approx(b, abs=0.01)


@pytest.mark.parametrize("bad", [2, -1, 0.5, True])
def test_the_flag_is_0_or_1(bad):
    with pytest.raises(LocalProtocolError, match="heading_consider"):
        EkfConfig(heading_consider=bad)


def test_a_parsed_number_becomes_the_int():
    cfg = dataclasses.replace(EkfConfig(), heading_consider=1.0)
    assert cfg.heading_consider == 1 and type(cfg.heading_consider) is int
