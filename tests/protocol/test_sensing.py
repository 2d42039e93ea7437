import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from protocol import fixed as fx
from protocol.atop import Beam
from protocol.errors import LocalProtocolError
from protocol.sensing import beam_angles_crad_q, heading_256, sense


def q(v: float) -> int:
    return fx.from_float(v)


def test_beams_in_fine_cells():
    angles = beam_angles_crad_q(4)
    out = sense(q(50.5), q(40.2), q(0.0), [100, 200, 50, 300], [True, True, False, True],
                angles, 300)
    b = out.beams
    assert b[0] == Beam(50, 40, 60, 40, True)  # 10 cm ahead
    assert b[1] == Beam(50, 40, 50, 60, True)  # 20 cm to the left
    assert b[2] == Beam(50, 40, 20, 40, False)  # no return: ends at max range, 30 cm behind
    assert b[3].y1 == 10 and b[3].hit
    assert out.masked == (False, False, False, False)


@given(st.floats(0, 2 * math.pi), st.integers(1, 300))
def test_endpoint_matches_float_geometry_within_a_cell(theta, r_mm):
    x, y = 100.0, 100.0
    out = sense(q(x), q(y), q(theta * 100), [r_mm], [True], [0], 300)
    ex = x + r_mm / 10 * math.cos(theta)
    ey = y + r_mm / 10 * math.sin(theta)
    b = out.beams[0]
    assert abs(b.x1 - math.floor(ex)) <= 1 and abs(b.y1 - math.floor(ey)) <= 1


def test_neighbour_mask_truncates_the_return():
    angles = beam_angles_crad_q(2)
    # Beam 0 hits at (70, 50): a neighbour reported at (72, 50) -> masked, truncated.
    out = sense(q(50.0), q(50.0), 0, [200, 200], [True, True], angles, 300,
                neighbours_cm=[(72, 50)], envelope_cm=5)
    assert out.masked == (True, False)
    assert out.beams[0] == Beam(50, 50, 65, 50, False)
    assert out.beams[1].hit
    # A neighbour closer than the envelope: the beam is dropped entirely.
    out = sense(q(50.0), q(50.0), 0, [40, 200], [True, True], angles, 300,
                neighbours_cm=[(54, 50)], envelope_cm=5)
    assert out.masked == (True, False) and len(out.beams) == 1


def test_heading_256():
    assert heading_256(0) == 0
    assert heading_256(q(math.pi / 2 * 100)) == 64
    assert heading_256(q(-math.pi / 2 * 100)) == 192


def test_bad_inputs_are_local_errors():
    with pytest.raises(LocalProtocolError, match="ranges_mm\\[0\\]"):
        sense(0, 0, 0, [400], [True], [0], 300)
    with pytest.raises(LocalProtocolError, match="one entry per beam"):
        sense(0, 0, 0, [1, 2], [True], [0], 300)
    with pytest.raises(LocalProtocolError, match="beams"):
        beam_angles_crad_q(0)
