"""The firmware node's whole coarse view read without the fine export (decision 1006).

`coarse_bytes()` and `classify()` read every tile's coarse block through
`ns_node_coarse_views`; `grid` still goes through `ns_bind_export`. Both must show the same
map: refined tiles (stored fine, coarse = down(fine)) and coarse-only tiles, between takes
of the changed set (which share the nodes' id buffer) and on two map sizes in turn (the
buffers are shared by every node and made anew per size).
"""

from __future__ import annotations

import random

import numpy as np
import pytest
from netsim_protocol.atop import Beam
from netsim_protocol.node import NodeConfig
from netsim_protocol.records import Pose

from netsim.cstack import node as fw

pytestmark = pytest.mark.skipif(not fw.available(), reason="firmware binding not built")


def _drive(node: fw.FirmwareNode, rng: random.Random, ticks: int) -> None:
    tx = node.config.tiles_x
    for k in range(ticks):
        beams = []
        for _ in range(16):  # a corner region, mostly hits: its tiles refine
            x0, y0 = rng.randrange(0, 40 if k % 2 else tx * 16), rng.randrange(0, 40)
            beams.append(Beam(x0, y0, x0 + rng.randrange(-40, 40), y0 + rng.randrange(-40, 40),
                              rng.random() < 0.8))
        node.on_tick(k * 50, Pose(20, 20, 0), beams)
        if k % 3 == 0:
            node.take_views()  # overwrites the shared id buffer


def test_whole_view_reads_match_the_export():
    rng = random.Random(1006)
    a = fw.FirmwareNode(NodeConfig(robot_id=1, tiles_x=9, tiles_y=7))
    b = fw.FirmwareNode(NodeConfig(robot_id=2, tiles_x=5, tiles_y=11))
    for _ in range(3):
        for node in (a, b):
            _drive(node, rng, 15)
            grid = node.grid
            assert grid.refined, "the run should refine some tiles"
            assert node.coarse_bytes() == bytes(grid.coarse)
            assert np.array_equal(node.classify(), grid.classify())
            assert node.classify().flags["C_CONTIGUOUS"]
