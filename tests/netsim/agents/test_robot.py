"""RobotAgent.on_frame: the neighbour table holds the header pose of each accepted frame.

on_frame takes the pose from the (memoised) decoded packet instead of parsing the header
again; this holds it to what parsing the raw header of the frames the node accepted gives.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from netsim_protocol.auth import seal_frame
from netsim_protocol.codec import encode_packet
from netsim_protocol.crc import crc16
from netsim_protocol.node import Node, NodeConfig
from netsim_protocol.records import Packet, Pose, TileRecord
from netsim_protocol.tfc import NeighbourTable

from netsim.agents.robot import RobotAgent

FULL = (1 << 64) - 1


def _agent(robot_id: int = 0) -> RobotAgent:
    # on_frame touches only the node and the neighbour table: a stand-in world will do.
    world = SimpleNamespace(sensor=SimpleNamespace(max_range_m=0.3), scan=None)
    node = Node(NodeConfig(robot_id, 2, 2))
    return RobotAgent(robot_id, world, node, None, None, np.zeros((4, 2)), [], [])  # type: ignore[arg-type]


def _frame(sender: int, x: int, y: int, heading: int, tile: int = 0) -> bytes:
    rec = TileRecord(tile, 64, False, 0, False, FULL, bytes([0x01]) * 64)
    return encode_packet(Packet(sender, 7, Pose(x, y, heading), (rec,)))


def _recrc(body: bytes) -> bytes:
    return body + crc16(body).to_bytes(2, "little")


def test_neighbour_table_matches_header_parsing_for_good_and_bad_frames() -> None:
    good = _frame(3, -120, 450, 200)
    out_of_map = _frame(4, 10, 20, 30, tile=9)  # decodes; the node rejects the tile id
    bad_crc = bytearray(_frame(5, 1, 2, 3))
    bad_crc[-1] ^= 0xFF
    flagged = bytearray(_frame(6, 7, 8, 9)[:-2])
    flagged[0] |= 0x01  # AUTH flag without a trailer: valid CRC, the decoder refuses it
    sealed = seal_frame(_frame(2, 40, 50, 60), bytes(16), 1)
    own = _frame(0, 5, 5, 5)
    frames = [good, out_of_map, bytes(bad_crc), _recrc(bytes(flagged)), sealed, own, b"\x10"]
    agent = _agent(0)
    reference = NeighbourTable(0)
    for k, f in enumerate(frames):
        now_ms = 1000 + 10 * k
        before = agent.node.frames_applied
        agent.on_frame(f, now_ms * 1000, -50.0)
        if agent.node.frames_applied > before:  # only accepted frames name a neighbour
            reference.note_frame(f, now_ms)
    assert agent.table.positions_cm(1100) == reference.positions_cm(1100)
    assert agent.table._latest == reference._latest == {3: (-120, 450, 200, 1000)}
    assert agent.node.rejected["range"] == 1 and agent.node.frames_applied == 2  # good, own


def test_an_accepted_frame_updates_the_pose_of_a_known_neighbour() -> None:
    agent = _agent(1)
    agent.on_frame(_frame(3, 1, 2, 3), 5_000_000, -50.0)
    agent.on_frame(_frame(3, -4, 5, 6), 6_000_000, -50.0)
    assert agent.table._latest == {3: (-4, 5, 6, 6000)}
    assert agent.table.positions_cm(6000) == [(3, -4, 5)]


def test_an_accepted_sealed_frame_names_its_sender_from_the_raw_header() -> None:
    # A SecureNode accepts sealed frames, which do not decode as plain ones: on_frame falls
    # back to parsing the header, exactly as before.
    from netsim_protocol.auth import AuthConfig, SecureNode

    key = bytes(range(16))
    world = SimpleNamespace(sensor=SimpleNamespace(max_range_m=0.3), scan=None)
    node = SecureNode(Node(NodeConfig(0, 2, 2)), AuthConfig(key, (0, 2)))
    agent = RobotAgent(0, world, node, None, None, np.zeros((4, 2)), [], [])  # type: ignore[arg-type]
    sealed = seal_frame(_frame(2, 40, 50, 60), key, 1)
    agent.on_frame(sealed, 2_000_000, -50.0)
    reference = NeighbourTable(0)
    reference.note_frame(sealed, 2000)
    assert node.frames_applied == 1
    assert agent.table._latest == reference._latest == {2: (40, 50, 60, 2000)}
