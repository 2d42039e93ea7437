"""The arena canvas draws each shape over its bounding box's cells only (decision 1008).

`_Canvas` evaluates a shape's predicate over the window of cells its bounding box can reach;
``whole=True`` evaluates it over every cell of the raster (the form before 1008). Both must
give the same `occ`, cell for cell, for any sequence of shapes: here random rects, discs,
rings, segments and cleared rects, with coordinates on cell lines, on cell centres, anywhere,
and partly or wholly outside the raster, on rasters of several resolutions.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from netsim.world import arena as A

RESOLUTIONS_M = (0.01, 0.02, 0.003, 0.05)


def _coord(draw: st.DrawFn, res: float, extent_m: float) -> float:
    """A coordinate on a cell line, on a cell centre, just off either, or anywhere."""
    kind = draw(st.sampled_from(["line", "centre", "near", "any"]))
    k = draw(st.integers(-4, int(round(extent_m / res)) + 4))
    if kind == "line":
        return k * res
    if kind == "centre":
        return (k + 0.5) * res
    if kind == "near":
        return float(np.nextafter(k * res, draw(st.sampled_from([-np.inf, np.inf]))))
    return draw(st.floats(-0.2 * extent_m, 1.2 * extent_m, allow_nan=False))


def _length(draw: st.DrawFn, res: float) -> float:
    """A radius or width: zero, negative, sub-cell, whole or half cells, or anywhere."""
    kind = draw(st.sampled_from(["cells", "half", "tiny", "any", "negative"]))
    if kind == "cells":
        return draw(st.integers(0, 12)) * res
    if kind == "half":
        return (draw(st.integers(0, 12)) + 0.5) * res
    if kind == "tiny":
        return draw(st.floats(0.0, res))
    if kind == "negative":
        return -draw(st.floats(0.0, 8 * res))
    return draw(st.floats(0.0, 20 * res))


@st.composite
def drawings(draw: st.DrawFn) -> tuple[float, float, float, list[tuple]]:
    res = draw(st.sampled_from(RESOLUTIONS_M))
    w = draw(st.integers(2, 40)) * res
    h = draw(st.integers(2, 40)) * res
    shapes: list[tuple] = []
    for _ in range(draw(st.integers(1, 12))):
        kind = draw(st.sampled_from(["rect", "disc", "ring", "segment", "clear_rect"]))
        extent = max(w, h)
        if kind in ("rect", "clear_rect"):
            args = tuple(_coord(draw, res, extent) for _ in range(4))
        elif kind == "disc":
            args = (_coord(draw, res, w), _coord(draw, res, h), _length(draw, res))
        elif kind == "ring":
            args = (_coord(draw, res, w), _coord(draw, res, h), _length(draw, res),
                    _length(draw, res))
        else:
            args = (_coord(draw, res, w), _coord(draw, res, h), _coord(draw, res, w),
                    _coord(draw, res, h), _length(draw, res))
        shapes.append((kind, args))
    return w, h, res, shapes


def _paint(w: float, h: float, res: float, shapes: list[tuple], whole: bool) -> np.ndarray:
    canvas = A._Canvas(w, h, res, whole=whole)
    canvas.border(res)
    for kind, args in shapes:
        getattr(canvas, kind)(*args)
    return canvas.occ


@settings(max_examples=250, deadline=None)
@given(drawings())
def test_windowed_canvas_equals_whole_raster(case: tuple[float, float, float, list[tuple]]
                                             ) -> None:
    w, h, res, shapes = case
    want = _paint(w, h, res, shapes, whole=True)
    got = _paint(w, h, res, shapes, whole=False)
    assert got.shape == want.shape
    assert np.array_equal(got, want), np.argwhere(got != want)[:10].tolist()


def test_span_covers_a_shape_on_cell_lines() -> None:
    # A rect from cell line 3 to cell line 5 holds the centres of cells 3 and 4; its window
    # must hold them (and may hold a margin), and clips to the raster.
    i0, i1 = A._span(3 * 0.01, 5 * 0.01, 0.01, 100)
    assert i0 <= 3 and i1 >= 5
    assert A._span(-1.0, -0.5, 0.01, 100) == (0, 0)
    assert A._span(2.0, 3.0, 0.01, 100) == (100, 100)
    assert A._span(float("-inf"), 0.0, 0.01, 100) == (0, 100)


def test_windowed_builders_equal_whole_raster(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    # The builders end to end (clutter, and the fixed rooms with their shapes on cell
    # lines; the lab hall at 2 cm, its stage drawn on the whole meshgrid): the same raster
    # with either canvas.
    def build() -> list[np.ndarray]:
        return [A.randomized_clutter_arena(7, 1.2, 0.9, obstacles=10, thin_obstacles=9).occupancy,
                A.tabletop_arena().occupancy, A.lab_hall_arena(0.02).occupancy,
                A.open_arena(0.5, 0.4).occupancy]

    got = build()
    init = A._Canvas.__init__

    def whole_init(self, width_m, height_m, res, *, whole=False):  # type: ignore[no-untyped-def]
        init(self, width_m, height_m, res, whole=True)

    monkeypatch.setattr(A._Canvas, "__init__", whole_init)
    want = build()
    for g, w in zip(got, want, strict=True):
        assert np.array_equal(g, w)
