"""The compiled wall count (nc_walls.c, decision 0989) against the numpy reference, bit for bit.

`WallRaster.cells_crossed_rows` counts in C by default when `netsim._medium` is built; the
numpy code stays the reference (`compiled=False`). Segments are drawn on the raster's own
cell lines and corners as well as anywhere, so floor's boundary cases and the box test's
one-cell margin are exercised, with points inside and outside the raster.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from netsim.engine import geometry
from netsim.engine.geometry import WallRaster
from netsim.errors import UsageError

pytestmark = pytest.mark.skipif(geometry._walls_lib is None,
                                reason="netsim._medium is not built with the wall count")

RES = (0.02, 0.05, 0.1)


@st.composite
def cases(draw):
    rows, cols = draw(st.integers(1, 12)), draw(st.integers(1, 12))
    res = draw(st.sampled_from(RES))
    origin = (draw(st.sampled_from((0.0, -0.3, 0.1))), draw(st.sampled_from((0.0, 0.2, -0.05))))
    walls = np.array(draw(st.lists(st.booleans(), min_size=rows * cols,
                                   max_size=rows * cols)), dtype=bool).reshape(rows, cols)
    # Coordinates on the cell lines (whole cells from the origin), on half cells, or anywhere.
    on_line = st.integers(-2, 14).map(lambda k: k * res)
    anywhere = st.floats(-0.3, 14 * res, allow_nan=False)
    coord = st.one_of(on_line, on_line.map(lambda v: v + res / 2), anywhere)
    n = draw(st.integers(1, 12))
    p0 = np.array([[draw(coord) + origin[0], draw(coord) + origin[1]] for _ in range(n)])
    pts = np.array([[draw(coord) + origin[0], draw(coord) + origin[1]] for _ in range(n)])
    d = np.hypot(pts[:, 0] - p0[:, 0], pts[:, 1] - p0[:, 1])
    samples = WallRaster.samples_for(d, res) + np.array(
        [draw(st.integers(0, 3)) for _ in range(n)])
    return WallRaster(walls, res, origin), p0, pts, samples


@settings(max_examples=300, deadline=None)
@given(cases())
def test_compiled_wall_count_equals_numpy(case):
    raster, p0, pts, samples = case
    want = raster.cells_crossed_rows(p0, pts, samples, compiled=False)
    got = raster.cells_crossed_rows(p0, pts, samples, compiled=True)
    assert got.dtype == want.dtype
    assert got.tolist() == want.tolist()


def test_compiled_wall_count_counts_walls():
    # A wall column across the middle: a segment across it counts its cells, one beside it 0.
    walls = np.zeros((10, 10), dtype=bool)
    walls[:, 5] = True
    raster = WallRaster(walls, 0.1)
    p0 = np.array([[0.05, 0.55], [0.05, 0.05]])
    pts = np.array([[0.95, 0.55], [0.45, 0.95]])
    samples = WallRaster.samples_for(np.array([0.9, 0.9]), 0.1)
    assert raster.cells_crossed_rows(p0, pts, samples, compiled=True).tolist() == [1, 0]


def test_forcing_the_compiled_count_without_it_is_a_usage_error(monkeypatch):
    monkeypatch.setattr(geometry, "_walls_lib", None)
    raster = WallRaster(np.zeros((2, 2), dtype=bool), 0.1)
    with pytest.raises(UsageError, match="netsim._medium"):
        raster.cells_crossed_rows(np.zeros((1, 2)), np.ones((1, 2)), np.array([3]),
                                  compiled=True)
