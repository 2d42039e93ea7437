"""The C filter's contact test (decision 1000) is FixedEkf's, bit for bit, case by case.

tests/firmware/test_robot_differential.py draws contact_range_mm with every other field over
random scans; this pins the edge cases (the threshold, a beam at exactly 90 degrees, the
travel's sign, no travel) and that the test does fire in C: the position is kept.
"""

from __future__ import annotations

import math

import pytest
from netsim_protocol import fixed as fx
from netsim_protocol.ekf import EkfConfig, FixedEkf

from netsim.cstack import node as fw

pytestmark = pytest.mark.skipif(not fw.available(), reason="firmware binding not built")

if fw.available():
    from netsim._firmware import ffi, lib

    from netsim.cstack.robot import ekf_config_q

ANGLES = [2 * math.pi * k / 8 for k in range(8)]


@pytest.mark.parametrize(("d_cm", "beam", "range_cm", "blocked"), [
    (0.4, 0, 4.4, True), (0.4, 0, 4.6, False), (0.4, 0, 4.5, False), (0.4, 4, 3.0, False),
    (-0.4, 4, 3.0, True), (-0.4, 0, 3.0, False), (0.4, 2, 3.0, False), (-0.4, 6, 3.0, False),
    (0.4, 7, 3.0, True), (-0.4, 3, 3.0, True), (0.0, 0, 3.0, False),
])
@pytest.mark.parametrize("mm", [45, 0])
def test_c_contact_is_fixed_ekf(d_cm, beam, range_cm, blocked, mm):
    py = FixedEkf(EkfConfig(contact_range_mm=mm), 10.0, 20.0, 0.4)
    ce = ffi.new("ns_ekf_t *")
    assert lib.ns_ekf_init(ce, ekf_config_q(py.config), py.x, py.y, py.th, py.P[0][0],
                           py.P[2][2]) == lib.NS_OK
    ranges, hits = [30.0] * 8, [False] * 8
    ranges[beam], hits[beam] = range_cm, True
    x0, y0 = py.x, py.y
    py.step(d_cm, d_cm, 0.002, ranges, hits, ANGLES, None)
    applied = ffi.new("uint32_t *")
    err = lib.ns_ekf_step(ce, fx.from_float(d_cm), fx.from_float(d_cm), fx.from_float(0.2),
                          ffi.new("int32_t[]", [fx.from_float(r) for r in ranges]),
                          ffi.new("uint8_t[]", [int(h) for h in hits]),
                          ffi.new("int32_t[]", [fx.from_float(a * 100) for a in ANGLES]),
                          8, ffi.NULL, applied)
    assert err == lib.NS_OK
    assert py.contact_ticks == int(blocked and mm > 0)
    assert (ce.x_q, ce.y_q, ce.th_q) == (py.x, py.y, py.th)
    assert [[ce.p[i][j] for j in range(3)] for i in range(3)] == py.P
    assert ((ce.x_q, ce.y_q) == (x0, y0)) == (blocked and mm > 0 or d_cm == 0.0)
