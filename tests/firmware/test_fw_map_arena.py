"""Maps sized at run time (decision 0885): each FirmwareNode holds exactly its map's arena,
and maps beyond the old 16,384-tile binding limit, up to the wire's 65,535 tiles, run on the
C core bit for bit like the Python stack."""

from __future__ import annotations

import random

import pytest
from netsim_protocol.atop import Beam
from netsim_protocol.node import Node, NodeConfig
from netsim_protocol.records import Pose

from netsim.cstack import node as fw

pytestmark = pytest.mark.skipif(not fw.available(), reason="firmware binding not built")


def test_each_node_holds_the_arena_its_map_needs():
    from netsim._firmware import ffi, lib

    assert lib.NS_CFG_MAX_TILES == 65535
    sizes = {}
    for tx, ty in ((1, 1), (25, 25), (128, 128), (255, 257)):
        node = fw.FirmwareNode(NodeConfig(robot_id=1, tiles_x=tx, tiles_y=ty))
        sizes[tx * ty] = ffi.sizeof(node._arena)
        assert sizes[tx * ty] == lib.ns_node_arena_bytes(tx, ty)
    # About 82 B a tile plus rounding: a 625-tile map no longer pays for 16,384 tiles; the
    # binding's changed set adds 2 B a tile for its list and a bit (decision 0910), the digest's
    # tile-hash cache 8 B a tile, a bit per 16 tiles and its reader's word (decision 0992).
    assert sizes[625] == 51056 + 1256 + 80 + 5024
    assert 91 * 65535 < sizes[65535] < 93 * 65535
    assert ffi.sizeof("ns_node_t") < 100_000  # the per-tile arrays are not in the struct


@pytest.mark.parametrize(("tx", "ty"), [(255, 257), (300, 100)])
def test_a_map_beyond_the_old_binding_limit_runs_bit_for_bit(tx, ty):
    """Beams near the far corner (tile ids above 16,383, up to the last tile) on both stacks."""
    rng = random.Random(tx * ty)
    config = NodeConfig(robot_id=4, tiles_x=tx, tiles_y=ty, budget_bytes=300)
    py, c = Node(config), fw.FirmwareNode(config)
    w, h = tx * 16, ty * 16
    pose = Pose(100, 200, 7)
    for k in range(40):
        beams = []
        for _ in range(16):
            x0 = rng.randrange(w - 200, w + 4)
            y0 = rng.randrange(h // 2 if k % 2 else h - 200, h + 4)
            beams.append(Beam(x0, y0, x0 + rng.randrange(-40, 40), y0 + rng.randrange(-40, 40),
                              rng.random() < 0.8))
        a = py.on_tick(k * 50, pose, beams)
        b = c.on_tick(k * 50, pose, beams)
        assert a == b, f"tick {k}: frames differ"
        for frame in a:  # each merges the other's frame (a no-op in content, counted)
            py.on_packet(frame, k * 50 + 25)
            c.on_packet(frame, k * 50 + 25)
    assert c.coarse_bytes() == bytes(py.grid.coarse)
    assert c.grid == py.grid
    assert c.rejected == py.rejected
    assert max(py.grid.refined) > 16383  # ids the old binding could not hold
