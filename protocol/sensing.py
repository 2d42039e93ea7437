"""On-robot sensing: IR ranges + pose estimate -> ``Beam``s in fine cells, and neighbour masking.

Everything is integer so that C reproduces it exactly. Inputs are what the robot has:
IR ranges in whole millimetres (what its ADC driver reports) with hit flags, the BA-EKF's
Q16.16 pose (x_cm, y_cm, theta_crad; see netsim_protocol.ekf), beam directions in Q16.16
centiradians, and the latest neighbour positions heard in packet headers (whole cm).

Beam geometry: the beam starts at the robot's fine cell ``floor(x / fine_cm)`` and ends at
``floor((x + r cos(phi)) / fine_cm)``, r in cm (ranges are from the robot centre), phi the
heading plus the beam angle, with the Q16.16 trig of netsim_protocol.fixed. A kept hit ends
``HIT_DEPTH_CM_Q`` (half a fine cell) deeper, ``r + fine_cm / 2``, inside the obstacle. A
beam that did not hit ends at max range with ``hit=False`` (ATOP then carves all of it and
adds no endpoint).

Neighbour masking (the paper's "inter-robot mapping" guard): a hit whose endpoint lies
within ``envelope_cm`` of a neighbour's reported position is a robot, not a wall. Its return
is discarded: the beam keeps the free space in front of the neighbour, truncated to
``r - envelope_cm`` and marked not hit, or is dropped entirely when that is under one fine
cell. Masking uses neighbours' positions only (their headings do not change a disc).
"""

from __future__ import annotations

from bisect import bisect_left, bisect_right
from collections.abc import Sequence
from dataclasses import dataclass

from netsim_protocol import fixed as fx
from netsim_protocol._generated import GEOMETRY_CELL_SIZE_M, GEOMETRY_FINE_FACTOR
from netsim_protocol.atop import Beam
from netsim_protocol.errors import LocalProtocolError

# Fine cell side in Q16.16 cm (1 cm at the default geometry).
FINE_CM_Q = fx.from_float(GEOMETRY_CELL_SIZE_M * 100.0 / GEOMETRY_FINE_FACTOR)
_HUNDRED = fx.from_int(100)
_TEN = fx.from_int(10)


def beam_angles_crad_q(beams: int) -> list[int]:
    """Evenly spaced beam directions (beam 0 ahead, counter-clockwise), Q16.16 centiradians."""
    if not isinstance(beams, int) or not 1 <= beams <= 360:
        raise LocalProtocolError(f"beams must be an int in 1..360, got {beams!r}")
    full = fx.mul(fx.TWO_PI, _HUNDRED)
    return [fx.div(fx.mul(full, fx.from_int(k)), fx.from_int(beams)) for k in range(beams)]


# A kept return is mapped half a fine cell behind the measured surface: the surface is the
# face of the cell that holds the obstacle, and an endpoint placed exactly on it falls into
# the free cell in front as often as not (range noise, faces on cell boundaries). Masking
# tests the measured point itself. FINE_CM_Q is even, so this is exact.
HIT_DEPTH_CM_Q = FINE_CM_Q // 2


def _fine(v_cm_q: int) -> int:
    if FINE_CM_Q == fx.ONE:
        # div(v, ONE) is v itself, saturated to int32 (the magnitude rounds to itself).
        return fx.sat(v_cm_q) >> fx.FRAC_BITS
    return fx.div(v_cm_q, FINE_CM_Q) >> fx.FRAC_BITS


@dataclass(frozen=True, slots=True)
class Sensed:
    """One tick's beams for the mapper plus, per input beam, whether it was masked."""

    beams: tuple[Beam, ...]
    masked: tuple[bool, ...]


def sense(x_cm_q: int, y_cm_q: int, theta_crad_q: int, ranges_mm: Sequence[int],
          hits: Sequence[bool], angles_crad_q: Sequence[int], max_range_mm: int,
          neighbours_cm: Sequence[tuple[int, int]] = (), envelope_cm: int = 5) -> Sensed:
    """Convert one IR scan into beams, masking returns that fall on neighbours.

    Args:
        x_cm_q: pose estimate x, Q16.16 cm.
        y_cm_q: pose estimate y, Q16.16 cm.
        theta_crad_q: heading estimate, Q16.16 centiradians.
        ranges_mm: measured range per beam, whole mm, 0..max_range_mm.
        hits: whether each beam returned.
        angles_crad_q: beam directions relative to the heading (``beam_angles_crad_q``).
        max_range_mm: sensor range; a non-hit beam ends here.
        neighbours_cm: neighbours' reported (x_cm, y_cm), in id order.
        envelope_cm: safety envelope radius around a neighbour (body radius + pose error).

    Raises:
        LocalProtocolError: mismatched lengths or a value out of range, naming it.
    """
    n = len(ranges_mm)
    if len(hits) != n or len(angles_crad_q) != n:
        raise LocalProtocolError(f"ranges_mm, hits, angles_crad_q must have one entry per beam, "
                                 f"got {n}, {len(hits)}, {len(angles_crad_q)}")
    if not isinstance(max_range_mm, int) or not 1 <= max_range_mm <= 32767:
        raise LocalProtocolError(f"max_range_mm must be an int in 1..32767, got {max_range_mm!r}")
    if not isinstance(envelope_cm, int) or not 0 <= envelope_cm <= 1000:
        raise LocalProtocolError(f"envelope_cm must be an int in 0..1000, got {envelope_cm!r}")
    x0, y0 = _fine(x_cm_q), _fine(y_cm_q)
    env2 = envelope_cm * envelope_cm
    beams: list[Beam] = []
    masked: list[bool] = []
    add = fx.add
    near: list[tuple[int, int]] = []
    if neighbours_cm:
        # Only neighbours within reach can be within the envelope of an endpoint: an endpoint
        # lies at most max range (r_cm <= max_range_mm / 10 + 1 LSB, |cos|, |sin| <= 1) from
        # the pose, so its rounded cm is within max_cm + 1 of it on each axis and a masking
        # neighbour within envelope_cm of that. The box keeps a cell more; the disc test
        # below stays the definition, and any() does not depend on the order.
        reach_q = (max_range_mm // 10 + envelope_cm + 3) << fx.FRAC_BITS
        near = [(nx, ny) for nx, ny in neighbours_cm
                if abs(nx * fx.ONE - x_cm_q) <= reach_q and abs(ny * fx.ONE - y_cm_q) <= reach_q]
        # Sorted by x, so each endpoint tests only the neighbours within envelope_cm of it
        # along x (two bisections): a neighbour outside that strip fails the disc test
        # anyway, and any() does not depend on the order (decision 0996: speed only).
        near.sort()
    near_x = [nx for nx, _ in near]
    table, two_pi = fx.SIN_TABLE, fx.TWO_PI
    sin_off, cos_off = fx.PI, fx.PI + fx.HALF_PI
    i32_max, i32_min, half = fx.INT32_MAX, fx.INT32_MIN, fx.HALF
    half_100, half_10 = _HUNDRED >> 1, _TEN >> 1
    for k in range(n):
        r_mm = ranges_mm[k]
        if not isinstance(r_mm, int) or not 0 <= r_mm <= max_range_mm:
            raise LocalProtocolError(f"ranges_mm[{k}] must be an int in 0..{max_range_mm}, "
                                     f"got {r_mm!r}")
        hit = bool(hits[k])
        if not hit:
            r_mm = max_range_mm
        # phi = fx.div(fx.add(theta, angle), 100) in radians, written out: the add
        # saturates; dividing by a positive constant rounds the magnitude and never
        # saturates (|phi| < |v|).
        v = theta_crad_q + angles_crad_q[k]
        if v > i32_max:
            v = i32_max
        elif v < i32_min:
            v = i32_min
        phi = ((v << 16) + half_100) // _HUNDRED if v >= 0 else \
            -(((-v << 16) + half_100) // _HUNDRED)
        # fx.cos(phi), fx.sin(phi), read from their table inline.
        c, s = table[(phi + cos_off) % two_pi], table[(phi + sin_off) % two_pi]
        # fx.div(fx.from_int(r_mm), 10): from_int is the shift (0..32767 never saturates)
        # and the quotient of non-negative operands needs no sign.
        r_cm = ((r_mm << 32) + half_10) // _TEN
        on_robot = False
        if hit and near:
            # Masking tests the measured point itself.
            ex, ey = fx.add(x_cm_q, fx.mul(r_cm, c)), fx.add(y_cm_q, fx.mul(r_cm, s))
            ex_cm, ey_cm = fx.to_int_round(ex), fx.to_int_round(ey)
            lo = bisect_left(near_x, ex_cm - envelope_cm)
            hi = bisect_right(near_x, ex_cm + envelope_cm, lo)
            for nx, ny in near[lo:hi]:
                dx, dy = ex_cm - nx, ey_cm - ny
                if dx * dx + dy * dy <= env2:
                    on_robot = True
                    break
        masked.append(on_robot)
        if on_robot:
            keep_cm = fx.sub(r_cm, fx.from_int(envelope_cm))
            if keep_cm < FINE_CM_Q:
                continue
            ex, ey = fx.add(x_cm_q, fx.mul(keep_cm, c)), fx.add(y_cm_q, fx.mul(keep_cm, s))
            hit = False
        else:
            # A kept hit ends half a fine cell inside the obstacle (r_cm <= 3277 cm: no
            # saturation); fx.mul(along, c) cannot saturate (|along * c| < 2^45): inline.
            along = r_cm + HIT_DEPTH_CM_Q if hit else r_cm
            p = along * c
            ex = add(x_cm_q, (p + half) >> 16 if p >= 0 else -((half - p) >> 16))
            p = along * s
            ey = add(y_cm_q, (p + half) >> 16 if p >= 0 else -((half - p) >> 16))
        beams.append(Beam(x0, y0, _fine(ex), _fine(ey), hit))
    return Sensed(tuple(beams), tuple(masked))


def heading_256(theta_crad_q: int) -> int:
    """Header heading (1/256 turn, 0..255) of a Q16.16 centiradian heading, rounded."""
    turn = fx.mul(fx.div(theta_crad_q, fx.mul(fx.TWO_PI, _HUNDRED)), fx.from_int(256))
    return fx.to_int_round(turn) % 256
