import math

import pytest
from hypothesis import given
from hypothesis import strategies as st
from netsim_protocol import fixed as fx
from netsim_protocol.atop import Beam
from netsim_protocol.errors import LocalProtocolError
from netsim_protocol.sensing import beam_angles_crad_q, heading_256, sense


def q(v: float) -> int:
    return fx.from_float(v)


def test_beams_in_fine_cells():
    angles = beam_angles_crad_q(4)
    out = sense(q(50.5), q(40.2), q(0.0), [100, 200, 50, 300], [True, True, False, True],
                angles, 300)
    b = out.beams
    # A return is mapped HIT_DEPTH (half a 1 cm fine cell) behind the measured surface.
    assert b[0] == Beam(50, 40, 61, 40, True)  # 10 cm ahead: 50.5 + 10 + 0.5
    assert b[1] == Beam(50, 40, 50, 60, True)  # 20 cm to the left: 40.2 + 20 + 0.5
    assert b[2] == Beam(50, 40, 20, 40, False)  # no return: ends at max range, 30 cm behind
    assert b[3].y1 == 9 and b[3].hit  # 40.2 - 30 - 0.5
    assert out.masked == (False, False, False, False)


@given(st.floats(0, 2 * math.pi), st.integers(1, 300))
def test_endpoint_matches_float_geometry_within_a_cell(theta, r_mm):
    x, y = 100.0, 100.0
    out = sense(q(x), q(y), q(theta * 100), [r_mm], [True], [0], 300)
    ex = x + (r_mm / 10 + 0.5) * math.cos(theta)
    ey = y + (r_mm / 10 + 0.5) * math.sin(theta)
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


def _sense_reference(x, y, th, ranges_mm, hits, angles, max_mm, neighbours, env):
    # The beam geometry of the module docstring written with netsim_protocol.fixed's functions and
    # its polynomial trig: sense() inlines these (table trig, the from_int shift).
    def fine(v):
        return fx.div(v, fx.from_float(1.0)) >> fx.FRAC_BITS

    beams, masked = [], []
    for r_mm, hit, a in zip(ranges_mm, hits, angles, strict=True):
        if not hit:
            r_mm = max_mm
        phi = fx.div(fx.add(th, a), fx.from_int(100))
        c, s = fx.cos_polynomial(phi), fx.sin_polynomial(phi)
        r_cm = fx.div(fx.from_int(r_mm), fx.from_int(10))
        ex, ey = fx.add(x, fx.mul(r_cm, c)), fx.add(y, fx.mul(r_cm, s))
        on = hit and any((fx.to_int_round(ex) - nx) ** 2 + (fx.to_int_round(ey) - ny) ** 2
                         <= env * env for nx, ny in neighbours)
        masked.append(on)
        if on:
            keep = fx.sub(r_cm, fx.from_int(env))
            if keep < fx.from_float(1.0):
                continue
            ex, ey = fx.add(x, fx.mul(keep, c)), fx.add(y, fx.mul(keep, s))
            hit = False
        elif hit:
            deep = fx.add(r_cm, fx.from_float(0.5))  # half a fine cell behind the surface
            ex, ey = fx.add(x, fx.mul(deep, c)), fx.add(y, fx.mul(deep, s))
        beams.append(Beam(fine(x), fine(y), fine(ex), fine(ey), hit))
    return tuple(beams), tuple(masked)


@given(st.integers(0, 30000 * 65536), st.integers(0, 30000 * 65536),
       st.integers(-(2**31), 2**31 - 1),
       st.lists(st.tuples(st.integers(0, 300), st.booleans()), min_size=1, max_size=12),
       st.lists(st.tuples(st.integers(-50, 400), st.integers(-50, 400)), max_size=4),
       st.integers(0, 20))
def test_sense_equals_its_reference_form(x, y, th, beams, neighbours, env):
    x, y = x % (300 * 65536), y % (300 * 65536)  # near the neighbours often enough
    angles = beam_angles_crad_q(len(beams))
    ranges = [r for r, _ in beams]
    hits = [h for _, h in beams]
    out = sense(x, y, th, ranges, hits, angles, 300, neighbours, env)
    assert (out.beams, out.masked) == _sense_reference(x, y, th, ranges, hits, angles, 300,
                                                       neighbours, env)


@given(st.data())
def test_sense_equals_its_reference_form_at_the_envelope_edge(data):
    # Neighbours placed at the rounded endpoint of some beam plus an offset of about the
    # envelope radius, so the <= of the disc test and the one-cell truncation are both hit.
    n = data.draw(st.integers(1, 8))
    x = data.draw(st.integers(20 * 65536, 200 * 65536))
    y = data.draw(st.integers(20 * 65536, 200 * 65536))
    th = data.draw(st.integers(-(2**31), 2**31 - 1))
    env = data.draw(st.integers(0, 8))
    ranges = data.draw(st.lists(st.integers(0, 300), min_size=n, max_size=n))
    hits = data.draw(st.lists(st.booleans(), min_size=n, max_size=n))
    angles = beam_angles_crad_q(n)
    neighbours = []
    for _ in range(data.draw(st.integers(1, 3))):
        k = data.draw(st.integers(0, n - 1))
        phi = fx.div(fx.add(th, angles[k]), fx.from_int(100))
        r_cm = fx.div(fx.from_int(ranges[k]), fx.from_int(10))
        ex = fx.to_int_round(fx.add(x, fx.mul(r_cm, fx.cos_polynomial(phi))))
        ey = fx.to_int_round(fx.add(y, fx.mul(r_cm, fx.sin_polynomial(phi))))
        ox = data.draw(st.integers(-env - 1, env + 1))
        oy = data.draw(st.sampled_from([0, env, -env, env + 1]))
        neighbours.append((ex + ox, ey + oy))
    out = sense(x, y, th, ranges, hits, angles, 300, neighbours, env)
    assert (out.beams, out.masked) == _sense_reference(x, y, th, ranges, hits, angles, 300,
                                                       neighbours, env)


@given(st.integers(-(2**40), 2**40))
def test_fine_cell_of_any_int_is_the_division(v):
    from netsim_protocol.sensing import FINE_CM_Q, _fine

    assert _fine(v) == fx.div(v, FINE_CM_Q) >> fx.FRAC_BITS


def test_sense_rounds_exact_ties_of_the_endpoint_products_like_fixed_mul():
    # r_cm * cos and r_cm * sin landing exactly on half an LSB (either sign): the inlined
    # multiply must round them away from zero as fx.mul does. Found by scanning, then checked
    # against the reference form.
    ties = {}  # (cos or sin, negative) -> (r_mm, phi)
    for r_mm in range(1, 301):
        r_cm = fx.div(fx.from_int(r_mm), fx.from_int(10))
        for phi in range(-fx.PI, fx.PI + 1, 3):
            for name, trig in (("sin", fx.sin_polynomial(phi)), ("cos", fx.cos_polynomial(phi))):
                if (r_cm * trig) % 65536 == 32768:
                    ties.setdefault((name, trig < 0), (r_mm, phi))
        if len(ties) == 4:
            break
    assert len(ties) == 4  # both products, both signs
    for r_mm, phi in ties.values():
        # Start where the exact endpoint is a whole cm, so a product rounded one LSB the
        # wrong way moves the beam's end to the next fine cell.
        # (one LSB below it for rounding the other way).
        r_cm = fx.div(fx.from_int(r_mm), fx.from_int(10))
        for below in (0, 1):
            x = (100 << 16) - below - fx.mul(r_cm, fx.cos_polynomial(phi))
            y = (100 << 16) - below - fx.mul(r_cm, fx.sin_polynomial(phi))
            args = (x, y, phi * 100, [r_mm], [True], [0], 300, [], 5)
            out = sense(*args)
            assert (out.beams, out.masked) == _sense_reference(*args)
