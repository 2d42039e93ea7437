"""The contact test of the predict (decision 1000): a near hit on a beam facing the travel.

The world refuses a step into an obstacle and the wheels then report the commanded travel
(netsim.world.world): with ``contact_range_mm`` > 0 a hit nearer than it, on a beam within 90
degrees of the travel's direction, keeps the position and puts the reported travel's square
into its variance along the heading. Off (0), every statement is the one before.
"""

from __future__ import annotations

import math

import pytest
from netsim_protocol.ekf import EkfConfig, FixedEkf, FloatEkf
from netsim_protocol.errors import LocalProtocolError

ANGLES = [2 * math.pi * k / 8 for k in range(8)]  # 0, 45, 90, ... degrees


def _scan(beam: int | None, range_cm: float = 3.0, hit: bool = True):
    ranges, hits = [30.0] * 8, [False] * 8
    if beam is not None:
        ranges[beam], hits[beam] = range_cm, hit
    return ranges, hits


def _tick(cls, cfg, d_cm, beam, range_cm=3.0, hit=True):
    e = cls(cfg, 10.0, 20.0, 0.4)
    ranges, hits = _scan(beam, range_cm, hit)
    e.step(d_cm, d_cm, 0.002, ranges, hits, ANGLES, None)
    return e


@pytest.mark.parametrize("cls", [FixedEkf, FloatEkf])
def test_off_is_the_filter_before(cls):
    off = _tick(cls, EkfConfig(), 0.4, 0)
    also = _tick(cls, EkfConfig(contact_range_mm=0), 0.4, 0)
    far = _tick(cls, EkfConfig(contact_range_mm=45), 0.4, None)
    assert off.pose() == also.pose() == far.pose()
    assert off.covariance() == also.covariance() == far.covariance()
    assert off.contact_ticks == far.contact_ticks == 0


@pytest.mark.parametrize("cls", [FixedEkf, FloatEkf])
def test_blocked_keeps_the_position_and_widens_it_along_the_heading(cls):
    cfg = EkfConfig(contact_range_mm=45)
    free = _tick(cls, EkfConfig(), 0.4, 0)
    held = _tick(cls, cfg, 0.4, 1)  # the 45-degree beam reads 3 cm: facing the travel
    assert held.contact_ticks == 1
    x, y, th = held.pose()
    assert (x, y) == pytest.approx((10.0, 20.0), abs=1e-4)
    assert th == pytest.approx(free.pose()[2], abs=1e-9)  # the gyro still turns it
    p, q = held.covariance(), free.covariance()
    # the added variance is 0.4^2 along the heading (cos, sin of the mid heading ~0.401)
    c, s = math.cos(0.401), math.sin(0.401)
    assert p[0][0] - q[0][0] == pytest.approx(0.16 * c * c, abs=2e-4)
    assert p[1][1] - q[1][1] == pytest.approx(0.16 * s * s, abs=2e-4)
    assert p[2][2] == q[2][2]


@pytest.mark.parametrize("cls", [FixedEkf, FloatEkf])
@pytest.mark.parametrize(("d_cm", "beam", "range_cm", "hit", "blocked"), [
    (0.4, 0, 4.4, True, True),     # straight ahead, just inside 45 mm
    (0.4, 0, 4.6, True, False),    # just outside
    (0.4, 0, 3.0, False, False),   # not a hit (a dropout reads max range anyway)
    (0.4, 4, 3.0, True, False),    # behind a robot driving forward
    (-0.4, 4, 3.0, True, True),    # behind a robot backing up
    (-0.4, 0, 3.0, True, False),   # ahead of a robot backing up
    (0.4, 2, 3.0, True, False),    # exactly 90 degrees: faces neither direction
    (-0.4, 2, 3.0, True, False),
    (0.4, 7, 3.0, True, True),     # -45 degrees
    (0.0, 0, 3.0, True, False),    # no travel: nothing to refuse
])
def test_which_beams_face_the_travel(cls, d_cm, beam, range_cm, hit, blocked):
    e = _tick(cls, EkfConfig(contact_range_mm=45), d_cm, beam, range_cm, hit)
    assert e.contact_ticks == int(blocked)


def test_fixed_follows_the_float_reference():
    cfg = EkfConfig(contact_range_mm=45)
    f, g = FixedEkf(cfg, 10.0, 20.0, 0.4), FloatEkf(cfg, 10.0, 20.0, 0.4)
    for k in range(60):
        ranges, hits = _scan(k % 8, 2.0 + 0.05 * k)
        for e in (f, g):
            e.step(0.3, 0.35, 0.01, ranges, hits, ANGLES, None)
    assert f.contact_ticks == g.contact_ticks > 0
    assert f.pose() == pytest.approx(g.pose(), abs=2e-3)
    for a, b in zip(f.covariance(), g.covariance(), strict=True):
        assert a == pytest.approx(b, abs=2e-3)


@pytest.mark.parametrize("bad", [-1, 256, 4.5, True, "45"])
def test_contact_range_is_a_byte(bad):
    with pytest.raises(LocalProtocolError, match="contact_range_mm"):
        EkfConfig(contact_range_mm=bad)


def test_a_parsed_number_is_stored_as_an_int():
    cfg = EkfConfig(contact_range_mm=45.0)
    assert cfg.contact_range_mm == 45 and type(cfg.contact_range_mm) is int
