"""netsim.engine.detmath_np: every element equals the scalar detmath function, bit for bit."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from netsim_protocol import detmath as dm

from netsim.engine import detmath_np as dnp

TINY = 5e-324
EDGES = [0.0, -0.0, TINY, -TINY, 2.2250738585072014e-308, 1e-300, 1e-17, 0.5, 1.0, -1.0,
         0.7071067811865476, 0.7071067811865475, 1.4142135623730951, math.pi / 4, math.pi / 2,
         math.pi, -math.pi, 2 * math.pi, 100.0, 709.78, 710.0, 710.1, -745.0, -745.2, -746.0,
         -746.1, -708.5, 1e4, -1e4, 1048576.0, -1048576.0, 1048576.0000000002, 1e6, 1e300,
         1.7976931348623157e308, math.inf, -math.inf, math.nan]


def bits(a) -> np.ndarray:
    return np.asarray(a, dtype=np.float64).view(np.uint64)


def same_bits(vec, ref) -> None:
    vec = np.asarray(vec, dtype=np.float64)
    ref = np.asarray(ref, dtype=np.float64)
    assert vec.shape == ref.shape
    # NaN payloads are not part of the contract: any NaN equals any NaN.
    both_nan = np.isnan(vec) & np.isnan(ref)
    bad = ~both_nan & (bits(vec) != bits(ref))
    assert not bad.any(), list(zip(vec[bad][:5].tolist(), ref[bad][:5].tolist(), strict=True))


UNARY = {"sin": (dnp.sin, dm.sin), "cos": (dnp.cos, dm.cos), "log": (dnp.log, dm.log),
         "log10": (dnp.log10, dm.log10), "exp": (dnp.exp, dm.exp)}
BINARY = {"atan2": (dnp.atan2, dm.atan2), "hypot": (dnp.hypot, dm.hypot)}

floats = st.floats(allow_nan=True, allow_infinity=True, width=64)
arrays = hnp.arrays(np.float64, st.integers(0, 40), elements=floats)
moderate = hnp.arrays(np.float64, st.integers(0, 40),
                      elements=st.floats(-1e6, 1e6, allow_nan=False))


def _check_unary(name: str, x: np.ndarray) -> None:
    vec, scalar = UNARY[name]
    same_bits(vec(x), [scalar(float(v)) for v in x.tolist()])


@pytest.mark.parametrize("name", sorted(UNARY))
def test_unary_edges(name):
    _check_unary(name, np.array(EDGES))


@pytest.mark.parametrize("name", sorted(UNARY))
@given(x=arrays)
def test_unary_any_double(name, x):
    _check_unary(name, x)


@pytest.mark.parametrize("name", sorted(UNARY))
@given(x=moderate)
def test_unary_simulation_range(name, x):
    _check_unary(name, x)


def test_sincos_is_sin_and_cos():
    x = np.concatenate([np.array(EDGES), np.linspace(-50, 50, 2001)])
    s, c = dnp.sincos(x)
    same_bits(s, [dm.sincos(v)[0] for v in x.tolist()])
    same_bits(c, [dm.sincos(v)[1] for v in x.tolist()])


def test_dense_grids():
    # Every quadrant, reduction step and log/exp table boundary on a fine grid.
    grid = np.linspace(-30.0, 30.0, 60_001)
    for name in ("sin", "cos", "exp"):
        _check_unary(name, grid)
    pos = np.geomspace(1e-12, 1e12, 20_001)
    _check_unary("log", pos)
    _check_unary("log10", pos)


def _check_binary(name: str, y: np.ndarray, x: np.ndarray) -> None:
    vec, scalar = BINARY[name]
    same_bits(vec(y, x), [scalar(a, b) for a, b in zip(y.tolist(), x.tolist(), strict=True)])


@pytest.mark.parametrize("name", sorted(BINARY))
def test_binary_edges(name):
    e = np.array(EDGES)
    y, x = np.meshgrid(e, e)
    _check_binary(name, y.ravel(), x.ravel())


@pytest.mark.parametrize("name", sorted(BINARY))
@given(data=st.data())
def test_binary_any_doubles(name, data):
    n = data.draw(st.integers(0, 40))
    y = data.draw(hnp.arrays(np.float64, n, elements=floats))
    x = data.draw(hnp.arrays(np.float64, n, elements=floats))
    if name == "hypot":  # detmath.hypot is documented for |x|, |y| < 1e150 (no scaling)
        y, x = np.clip(np.nan_to_num(y), -1e150, 1e150), np.clip(np.nan_to_num(x), -1e150, 1e150)
    _check_binary(name, y, x)


def test_atan2_on_a_circle_of_directions():
    a = np.linspace(-math.pi, math.pi, 10_001)
    y, x = 0.3 * np.sin(a), 0.3 * np.cos(a)  # inputs only: any values will do
    _check_binary("atan2", y, x)


def test_broadcasting_and_scalars():
    same_bits(dnp.atan2(np.array([1.0, -1.0]), 2.0), [dm.atan2(1.0, 2.0), dm.atan2(-1.0, 2.0)])
    same_bits(dnp.exp(0.25), dm.exp(0.25))
    assert dnp.log(np.zeros((2, 3))).shape == (2, 3)
