"""Differential tests for the C mapper's run-by-run carving (decision 0302, second round).

ns_atop.c carves a beam tile by tile: it counts the line's cells instead of comparing with
the end, keeps in-tile coordinates, looks a tile up once per run and settles its bookkeeping
once per run. These runs stress what that depends on, against the Python reference: long
beams (up to 150 coarse cells, so many tile crossings in every octant), beams that start or
end far off the map (negative coordinates included), single-cell and axis-parallel beams, and
walls hit again and again so that tiles get refined and the carve crosses stored tiles.
"""

from __future__ import annotations

import random

import pytest
from hypothesis import given
from hypothesis import strategies as st
from netsim_protocol.atop import Beam
from netsim_protocol.node import Node, NodeConfig
from netsim_protocol.records import Pose

from netsim.cstack import node as fw

pytestmark = pytest.mark.skipif(
    not fw.available(),
    reason="firmware binding netsim._firmware not built (pip install -e . or "
    "python firmware/binding/build_ffi.py)")


def run_both(config: NodeConfig, ticks: list[list[Beam]]) -> Node:
    py, c = Node(config), fw.FirmwareNode(config)
    pose = Pose(0, 0, 0)
    for k, beams in enumerate(ticks):
        assert py.on_tick(k * 50, pose, beams) == c.on_tick(k * 50, pose, beams), f"tick {k}"
    assert c.grid == py.grid
    assert (c.classify() == py.classify()).all()
    return py


@st.composite
def long_beams(draw, w_fine: int, h_fine: int, ticks: int):
    out = []
    for _ in range(ticks):
        beams = []
        for _ in range(draw(st.integers(0, 16))):
            x0 = draw(st.integers(-200, w_fine + 200))
            y0 = draw(st.integers(-200, h_fine + 200))
            shape = draw(st.sampled_from(["any", "axis", "diagonal", "point"]))
            dx = draw(st.integers(-300, 300))
            dy = draw(st.integers(-300, 300))
            if shape == "axis":
                dy = 0 if draw(st.booleans()) else dy
                dx = 0 if dy != 0 else dx
            elif shape == "diagonal":
                dy = dx if draw(st.booleans()) else -dx
            elif shape == "point":
                dx, dy = draw(st.integers(-1, 1)), draw(st.integers(-1, 1))
            beams.append(Beam(x0, y0, x0 + dx, y0 + dy, draw(st.booleans())))
        out.append(beams)
    return out


@given(st.data(), st.sampled_from(["atop", "bresenham"]))
def test_long_and_off_map_beams_identical(data, mapper):
    tx, ty = data.draw(st.integers(1, 7)), data.draw(st.integers(1, 6))
    config = NodeConfig(robot_id=4, tiles_x=tx, tiles_y=ty, mapper=mapper)
    run_both(config, data.draw(long_beams(tx * 16, ty * 16, data.draw(st.integers(1, 12)))))


@pytest.mark.parametrize("mapper", ["atop", "bresenham"])
def test_long_beams_across_stored_tiles(mapper):
    """Beams from all round a 7 x 6 map to walls on its columns: R fills (16 stored tiles and
    more), and later beams carve through stored, coarse and off-map tiles in one line."""
    rng = random.Random(11)
    config = NodeConfig(robot_id=5, tiles_x=7, tiles_y=6, mapper=mapper)
    walls = [20, 45, 70, 95]
    ticks = []
    for _ in range(120):
        beams = []
        for _ in range(16):
            x0, y0 = rng.randrange(-40, 152), rng.randrange(-40, 136)
            wx = rng.choice(walls)
            beams.append(Beam(x0, y0, wx + rng.randrange(0, 3), y0 + rng.randrange(-120, 120),
                              rng.random() < 0.85))
        ticks.append(beams)
    py = run_both(config, ticks)
    if mapper == "atop":
        assert len(py.grid.refined) > 16  # stored tiles were carved, and some evicted
