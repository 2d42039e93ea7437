"""Merging cells a map already holds: the C merge skips such rows of eight cells whole (decision
0992's word test in firmware/src/ns_merge.c); the Python reference joins cell by cell. Frames
are merged, then merged again with every carried cell lowered nibble-wise (a join that changes
nothing) and with a few cells raised (a row where one cell changes among held ones): both
stacks must end with the same lattice state and send the same bytes, and the held-cells pass
must change nothing.
"""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st
from netsim_protocol.codec import encode_packet
from netsim_protocol.node import Node, NodeConfig
from netsim_protocol.records import Packet, Pose, TileRecord
from test_differential import packets  # the differential tests' strategy

from netsim.cstack import node as fw

pytestmark = pytest.mark.skipif(not fw.available(), reason="firmware binding not built")


def lowered(rec: TileRecord, draw) -> TileRecord:
    """rec with each carried cell's two counters lowered to at most what they were."""
    cells = bytes((min(c >> 4, draw(st.integers(0, 15))) << 4) | min(c & 15,
                                                                    draw(st.integers(0, 15)))
                  for c in rec.cells)
    return TileRecord(rec.tile_id, rec.version, rec.fine, rec.quadrant, rec.refined, rec.mask,
                      cells)


def raised(rec: TileRecord, draw) -> TileRecord:
    """rec with one carried cell's free counter raised by one (saturating), version kept valid."""
    k = draw(st.integers(0, len(rec.cells) - 1))
    cells = bytearray(rec.cells)
    cells[k] = (cells[k] & 0xF0) | min(15, (cells[k] & 15) + 1)
    rank = sum((c >> 4) + (c & 15) for c in cells)
    return TileRecord(rec.tile_id, max(rec.version, rank), rec.fine, rec.quadrant, rec.refined,
                      rec.mask, bytes(cells))


def feed(py: Node, c: fw.FirmwareNode, pkt: Packet) -> None:
    frame = encode_packet(pkt)
    py.on_packet(frame, 0)
    c.on_packet(frame, 0)


@given(st.lists(packets(max_records=4), min_size=1, max_size=4), st.data())
def test_held_and_raised_cells_merge_identically(pkts, data):
    config = NodeConfig(robot_id=9, tiles_x=7, tiles_y=6)
    py, c = Node(config), fw.FirmwareNode(config)
    for p in pkts:
        feed(py, c, p)
    assert c.grid == py.grid
    before = c.grid
    for p in pkts:
        feed(py, c, Packet(p.sender_id, p.seq, p.pose,
                           tuple(lowered(r, data.draw) for r in p.records), digest=p.digest))
    assert c.grid == py.grid
    assert c.grid == before  # cells held already: nothing changed
    for p in pkts:
        feed(py, c, Packet(p.sender_id, p.seq, p.pose,
                           tuple(raised(r, data.draw) for r in p.records), digest=p.digest))
    assert c.grid == py.grid
    assert c.rejected == py.rejected
    for k in range(3):
        assert py.on_tick(k, Pose(0, 0, 0), []) == c.on_tick(k, Pose(0, 0, 0), [])
