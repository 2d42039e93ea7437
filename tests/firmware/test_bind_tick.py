"""The binding's fused tick (ns_bind_tick, decision 1010): its float boundary is Python's.

`ns_bind_tick` converts the wheel travel and gyro with the same IEEE operations as
`netsim_protocol.fixed.from_float` (through the helper `ns_bind_q16` tested here), reads the
world's accumulators when given them, and refuses a NaN before anything changes. The whole-run
differential (test_robot_differential.py) holds the tick itself to the Python stack.
"""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from netsim_protocol import fixed as fx
from netsim_protocol.errors import LocalProtocolError

from netsim.cstack.binding import available, ffi, lib

pytestmark = pytest.mark.skipif(not available(), reason="firmware binding not built")


def _q16(values: list[float]) -> list[int]:
    out = ffi.new("int32_t[]", max(1, len(values)))
    assert lib.ns_bind_q16(ffi.new("double[]", values), len(values), out) == lib.NS_OK
    return list(out[0:len(values)])


# Ties (k + 0.5) / 65536, both signs, the saturation edges, zeros and infinities.
EDGES = [0.0, -0.0, 0.5 / 65536, -0.5 / 65536, 1.5 / 65536, -2.5 / 65536, 32767.99999,
         32768.0, -32768.0, 32768.00001, -32768.00001, (2**31 - 0.5) / 65536,
         -(2**31 - 0.5) / 65536, (2**31 + 0.25) / 65536, 1e300, -1e300, math.inf, -math.inf,
         5e-324, -5e-324, 0.1 * 100, 0.07 * 100, -0.0123 * 100]


def test_q16_edges_equal_from_float():
    assert _q16(EDGES) == [fx.from_float(v) for v in EDGES]


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(allow_nan=False), min_size=1, max_size=40))
def test_q16_equals_from_float(values):
    assert _q16(values) == [fx.from_float(v) for v in values]


@settings(max_examples=200, deadline=None)
@given(st.integers(-(2**33), 2**33), st.sampled_from([0.5, 0.25, 0.0, 0.75]))
def test_q16_ties_and_products_equal_from_float(k, frac):
    """Values on and near the rounding ties, and the tick's own products (x * 100)."""
    v = (k + frac) / 65536
    near = struct.unpack("<d", struct.pack("<q", struct.unpack("<q", struct.pack("<d", v))[0]
                                           + 1))[0] if v > 0 else v
    vals = [v, -v, near, v * 100, v / 100 * 100]
    assert _q16(vals) == [fx.from_float(x) for x in vals]


def test_q16_refuses_nan():
    out = ffi.new("int32_t[]", 2)
    assert lib.ns_bind_q16(ffi.new("double[]", [1.0, math.nan]), 2, out) == lib.NS_ERR_ARG
    with pytest.raises(LocalProtocolError):
        fx.from_float(math.nan)


def test_bind_tick_refuses_nan_before_reading_the_accumulators():
    """A NaN in the world's accumulators: NS_ERR_ARG, nothing zeroed, the robot untouched."""
    robot = ffi.new("ns_robot_t *")  # never ticked: the NaN is refused before the robot is
    odo = np.array([[0.01, math.nan]])
    gyro = np.array([0.002])
    io = ffi.new("ns_bind_tick_io_t *")
    cmd = ffi.new("double[2]")
    io.cmd_out = cmd
    io.odo_acc, io.gyro_acc = ffi.from_buffer("double[]", odo), ffi.from_buffer("double[]", gyro)
    null6 = (ffi.NULL,) * 6
    assert lib.ns_bind_tick(robot, io, 0, 0.0, 0.0, 0.0, 1, 0.0, 0.05, *null6) == lib.NS_ERR_ARG
    assert odo[0, 0] == 0.01 and math.isnan(odo[0, 1]) and gyro[0] == 0.002
    # the same NaN given as a value
    assert lib.ns_bind_tick(robot, io, 0, 0.0, math.nan, 0.0, 0, 0.0, 0.05,
                            *null6) == lib.NS_ERR_ARG
    assert lib.ns_bind_tick(ffi.NULL, io, 0, 0.0, 0.0, 0.0, 0, 0.0, 0.0,
                            *null6) == lib.NS_ERR_ARG
    assert lib.ns_bind_tick(robot, ffi.NULL, 0, 0.0, 0.0, 0.0, 0, 0.0, 0.0,
                            *null6) == lib.NS_ERR_ARG
    # accumulators asked for but not bound: the caller's mistake
    io.gyro_acc = ffi.NULL
    assert lib.ns_bind_tick(robot, io, 0, 0.0, 0.0, 0.0, 1, 0.0, 0.0, *null6) == lib.NS_ERR_ARG
    io.cmd_out = ffi.NULL
    assert lib.ns_bind_tick(robot, io, 0, 0.0, 0.0, 0.0, 0, 0.0, 0.0, *null6) == lib.NS_ERR_ARG


def test_run_agents_take_the_bound_path(monkeypatch):
    """In a run the agents read the world's accumulators and write the shared commands."""
    from netsim.agents.firmware import FirmwareRobotAgent
    from netsim.runs.swarm import build_swarm
    from netsim.scenario import load_scenario, with_overrides

    cfg = with_overrides(load_scenario(None, robots=3, duration=1.0, seed=3), stack="firmware")
    swarm = build_swarm(cfg)
    agents = [a for a in swarm.agents if type(a) is FirmwareRobotAgent]
    assert len(agents) == 3
    odo_acc, gyro_acc = swarm.world.motion_accumulators()
    for a in agents:
        assert a._odo is not None and a._odo[0] is odo_acc
        assert not a._cmd_local
    # the bound path in use: a tick after the calibration zeroes this robot's accumulators
    a = agents[1]
    for k in range(a.calibration_ticks + 1):
        a.on_tick(50_000 * (k + 1))
    def no_read(self, now_us):
        raise AssertionError("the bound path reads no motion through Python")
    monkeypatch.setattr(FirmwareRobotAgent, "read_motion", no_read)
    odo_acc[:] = 0.02
    gyro_acc[:] = 0.001
    a.on_tick(50_000 * (a.calibration_ticks + 2))
    assert odo_acc[1].tolist() == [0.0, 0.0] and gyro_acc[1] == 0.0
    assert odo_acc[0].tolist() == [0.02, 0.02]
