"""netsim_protocol.robot.Robot driven without any world: synthetic odometry, gyro and scans in,
frames and commands out; frames between robots handed over by hand.

Covers the calibration phase (the hold and the bias removal), the header pose (estimate or
override), mapping the beams into the node, the neighbour table (accepted frames only, own
frames ignored, ageing) and masking by it, merging a peer's frame, and bad input.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pytest
from netsim_protocol import fixed as fx
from netsim_protocol.auth import AuthConfig, SecureNode, seal_frame
from netsim_protocol.codec import decode_packet, encode_packet
from netsim_protocol.crc import crc16
from netsim_protocol.ekf import CRAD_PER_RAD, EkfConfig, FixedEkf
from netsim_protocol.errors import LocalProtocolError
from netsim_protocol.node import Node, NodeConfig
from netsim_protocol.records import Packet, Pose, TileRecord
from netsim_protocol.robot import Gyro, Odometry, Robot, RobotConfig, Scan
from netsim_protocol.sensing import beam_angles_crad_q, heading_256
from netsim_protocol.tfc import NeighbourTable, Tfc, TfcConfig

BEAMS = 8
ANGLES = tuple(2 * math.pi * k / BEAMS for k in range(BEAMS))
ANGLES_Q = tuple(beam_angles_crad_q(BEAMS))
FULL = (1 << 64) - 1
TICK_S = 0.05
STILL = Odometry(0.0, 0.0)
NO_RETURN = Scan([0.3] * BEAMS, [False] * BEAMS)


def make_robot(robot_id: int = 0, x_cm: float = 32.0, y_cm: float = 32.0,
               calibration_ticks: int = 0, node: object | None = None,
               nbr_max_age_ms: int = 2000) -> Robot:
    """A robot in a 64 cm x 64 cm map (4 x 4 tiles), heading 0, with a 30 cm IR range."""
    node = node if node is not None else Node(NodeConfig(robot_id, 4, 4))
    ekf = FixedEkf(EkfConfig(max_range_cm=30.0), x_cm, y_cm, 0.0)
    config = RobotConfig(ANGLES, ANGLES_Q, 300, calibration_ticks=calibration_ticks,
                         nbr_max_age_ms=nbr_max_age_ms)
    return Robot(robot_id, node, ekf, Tfc(TfcConfig()), config)


def ring(range_m: float) -> Scan:
    """Every beam returns at the same range: the robot stands in a ring of obstacles."""
    return Scan([range_m] * BEAMS, [True] * BEAMS)


def _frame(sender: int, x: int, y: int, heading: int, tile: int = 0) -> bytes:
    rec = TileRecord(tile, 64, False, 0, False, FULL, bytes([0x01]) * 64)
    return encode_packet(Packet(sender, 7, Pose(x, y, heading), (rec,)))


def _recrc(body: bytes) -> bytes:
    return body + crc16(body).to_bytes(2, "little")


# ---- the calibration phase -------------------------------------------------------------------
def _heading_after(calibration_ticks: int, ticks: int, bias_rad: float) -> tuple[int, list]:
    robot = make_robot(calibration_ticks=calibration_ticks)
    commands = []
    for k in range(ticks):
        _, cmd = robot.on_tick(50 * k, STILL, Gyro(bias_rad, TICK_S), NO_RETURN)
        commands.append(cmd)
    return robot.ekf.pose_q16()[2], commands


def test_calibration_holds_still_then_removes_the_gyro_bias():
    bias = 0.01  # rad per 50 ms tick of a robot that does not turn: 0.2 rad/s
    th_q, commands = _heading_after(calibration_ticks=5, ticks=15, bias_rad=bias)
    assert commands[:5] == [(0.0, 0.0)] * 5  # holding still while the bias is averaged
    assert any(c != (0.0, 0.0) for c in commands[5:])  # then the controller drives
    # The filter saw no rotation while calibrating and the bias removed afterwards.
    assert abs(fx.to_float(th_q)) < 1e-3
    # Without the calibration the same readings turn the estimate by the bias every tick.
    raw_q, raw_commands = _heading_after(calibration_ticks=0, ticks=15, bias_rad=bias)
    assert fx.to_float(raw_q) == pytest.approx(15 * bias * CRAD_PER_RAD, abs=0.05)
    assert raw_commands[0] != (0.0, 0.0)  # the hold above is the calibration's, not the TFC's


def test_calibration_runs_the_filter_and_controller_meanwhile():
    robot = make_robot(calibration_ticks=3)
    robot.on_tick(0, STILL, Gyro(0.0, TICK_S), ring(0.2))
    assert robot.calibrating and robot.tick == 1
    assert robot.tfc.searches == 1  # the controller planned although the command is (0, 0)
    assert (robot.v_m_s, robot.omega_rad_s) == (0.0, 0.0)
    for k in range(1, 3):
        robot.on_tick(50 * k, STILL, Gyro(0.0, TICK_S), ring(0.2))
    assert not robot.calibrating
    assert robot.ekf_applied > 0  # beams against its own map were applied by the third tick


# ---- the header pose -------------------------------------------------------------------------
def test_the_frame_header_carries_the_estimate_the_robot_mapped_with():
    robot = make_robot(x_cm=30.6, y_cm=20.2)
    frames, _ = robot.on_tick(0, Odometry(0.01, 0.01), Gyro(0.0, TICK_S), NO_RETURN)
    assert len(frames) == 1
    xq, yq, thq = robot.ekf.pose_q16()
    assert robot.pose_q == (xq, yq, thq)
    want = Pose(fx.to_int_round(xq), fx.to_int_round(yq), heading_256(thq))
    assert robot.header_pose == want == decode_packet(frames[0]).pose
    assert want.x_cm == 32  # 30.6 cm + 1 cm of travel ahead (heading 0)


def test_a_pose_override_is_sensed_sent_and_steered_by_while_the_filter_runs():
    robot = make_robot()
    override = (fx.from_float(10.4), fx.from_float(50.6), fx.from_float(157.0))
    before = robot.ekf.cycles_used
    frames, _ = robot.on_tick(0, STILL, Gyro(0.0, TICK_S), ring(0.1), override)
    assert robot.ekf.cycles_used > before  # the estimate still ran
    assert robot.ekf.pose_q16()[:2] == (fx.from_float(32.0), fx.from_float(32.0))
    assert robot.pose_q == override
    assert decode_packet(frames[0]).pose == Pose(10, 51, heading_256(override[2]))
    # Beam 0 starts at the override's position and points along its heading (+y): 10 cm up.
    b = robot.beams[0]
    assert (b.x1 - b.x0, b.y1 - b.y0 > 0) == (0, True)


def test_the_header_pose_saturates_to_int16():
    robot = make_robot()
    robot.on_tick(0, STILL, Gyro(0.0, TICK_S), NO_RETURN, (fx.INT32_MIN, fx.INT32_MAX, 0))
    assert (robot.header_pose.x_cm, robot.header_pose.y_cm) == (-32768, 32767)


# ---- mapping -------------------------------------------------------------------------------
def test_hits_are_mapped_into_the_node():
    robot = make_robot()
    assert not robot.node.classify().any()
    robot.on_tick(0, STILL, Gyro(0.0, TICK_S), ring(0.2))
    cls = robot.node.classify()
    # Beam 0 points along +x from (32, 32) cm: free cells on the way, the hit at 52 cm.
    assert cls[16, 26] == 1
    assert (cls[16, 17:25] == -1).all()
    assert len(robot.beams) == BEAMS and all(b.hit for b in robot.beams)
    assert robot.masked == (False,) * BEAMS


def test_a_peer_frame_is_merged():
    a, b = make_robot(0), make_robot(1)
    frames, _ = a.on_tick(0, STILL, Gyro(0.0, TICK_S), ring(0.2))
    assert b.on_packet(frames[0], 10)
    got, want = b.node.classify(), a.node.classify()
    known = got != 0
    assert known.sum() > 0 and np.array_equal(got[known], want[known])
    assert b.table.positions_cm(10) == [(0, 32, 32)]


# ---- the neighbour table and masking -------------------------------------------------------
def test_the_table_holds_the_header_pose_of_each_accepted_frame_only():
    good = _frame(3, -120, 450, 200)
    out_of_map = _frame(4, 10, 20, 30, tile=99)  # decodes; the node rejects the tile id
    bad_crc = bytearray(_frame(5, 1, 2, 3))
    bad_crc[-1] ^= 0xFF
    flagged = bytearray(_frame(6, 7, 8, 9)[:-2])
    flagged[0] |= 0x01  # AUTH flag without a trailer: valid CRC, the decoder refuses it
    sealed = seal_frame(_frame(2, 40, 50, 60), bytes(16), 1)
    own = _frame(0, 5, 5, 5)
    frames = [good, out_of_map, bytes(bad_crc), _recrc(bytes(flagged)), sealed, own, b"\x10"]
    robot = make_robot(0)
    reference = NeighbourTable(0)
    accepted = []
    for k, f in enumerate(frames):
        now_ms = 1000 + 10 * k
        before = robot.node.frames_applied
        accepted.append(robot.on_packet(f, now_ms))
        assert accepted[-1] == (robot.node.frames_applied > before)
        if accepted[-1]:  # only accepted frames name a neighbour
            reference.note_frame(f, now_ms)
    assert accepted == [True, False, False, False, False, True, False]  # good, own
    assert robot.table.positions_cm(1100) == reference.positions_cm(1100)
    assert robot.table._latest == reference._latest == {3: (-120, 450, 200, 1000)}
    assert robot.node.rejected["range"] == 1


def test_an_accepted_frame_updates_the_pose_of_a_known_neighbour():
    robot = make_robot(1)
    robot.on_packet(_frame(3, 1, 2, 3), 5000)
    robot.on_packet(_frame(3, -4, 5, 6), 6000)
    assert robot.table._latest == {3: (-4, 5, 6, 6000)}
    assert robot.table.positions_cm(6000) == [(3, -4, 5)]


def test_an_accepted_sealed_frame_names_its_sender_from_the_raw_header():
    # A SecureNode accepts sealed frames, which do not decode as plain ones: on_packet falls
    # back to parsing the header.
    key = bytes(range(16))
    node = SecureNode(Node(NodeConfig(0, 4, 4)), AuthConfig(key, (0, 2)))
    robot = make_robot(0, node=node)
    sealed = seal_frame(_frame(2, 40, 50, 60), key, 1)
    assert robot.on_packet(sealed, 2000)
    assert node.frames_applied == 1
    assert robot.table._latest == {2: (40, 50, 60, 2000)}


def _masking(robot: Robot, now_ms: int) -> tuple[bool, ...]:
    robot.on_tick(now_ms, STILL, Gyro(0.0, TICK_S), ring(0.2))
    return robot.masked


def test_a_heard_neighbour_masks_the_returns_on_it_until_its_entry_ages():
    a = make_robot(0, nbr_max_age_ms=500)
    b = make_robot(1, x_cm=52.0, y_cm=32.0)  # on a's beam 0, 20 cm ahead
    frames, _ = b.on_tick(0, STILL, Gyro(0.0, TICK_S), NO_RETURN)
    bad = bytearray(frames[0])
    bad[3] ^= 0x40  # a corrupted copy: refused, names nobody
    assert not a.on_packet(bytes(bad), 0)
    assert _masking(a, 0) == (False,) * BEAMS
    assert a.on_packet(frames[0], 0)
    masked = _masking(a, 50)
    assert masked[0] and not any(masked[1:])
    assert a.n_neighbours == 1
    # The masked return is cut short of the neighbour's envelope and mapped as free.
    assert not a.beams[0].hit and a.beams[0].x1 - a.beams[0].x0 < 20 * 10 - 40
    assert _masking(a, 500) == masked  # 500 ms old: still fresh
    assert _masking(a, 501) == (False,) * BEAMS and a.n_neighbours == 0


# ---- bad input -----------------------------------------------------------------------------
def test_a_scan_of_the_wrong_length_is_refused_before_anything_changes():
    robot = make_robot()
    with pytest.raises(LocalProtocolError, match="scan holds 7 ranges and 8 hits for 8 beams"):
        robot.on_tick(0, STILL, Gyro(0.0, TICK_S), Scan([0.1] * 7, [True] * 8))
    assert robot.tick == 0 and robot.ekf.cycles_used == 0 and robot.calibration.time_s == 0


def test_a_bad_gyro_interval_is_refused_while_calibrating():
    robot = make_robot(calibration_ticks=2)
    with pytest.raises(LocalProtocolError, match="dt_s"):
        robot.on_tick(0, STILL, Gyro(0.0, 0.0), NO_RETURN)


@pytest.mark.parametrize("field,value", [
    ("max_range_mm", 0), ("max_range_mm", 32768), ("envelope_cm", -1), ("envelope_cm", 1001),
    ("calibration_ticks", -1), ("nbr_max_age_ms", 0), ("nbr_max_age_ms", 2.5)])
def test_config_fields_out_of_range_are_named(field: str, value: object):
    kwargs: dict = {"max_range_mm": 300, field: value}
    with pytest.raises(LocalProtocolError, match=f"RobotConfig.{field} "):
        RobotConfig(ANGLES, ANGLES_Q, **kwargs)


@pytest.mark.parametrize("angles,angles_q", [((), ()), (ANGLES, ANGLES_Q[:-1])])
def test_config_needs_one_angle_of_each_kind_per_beam(angles: Sequence[float],
                                                        angles_q: Sequence[int]):
    with pytest.raises(LocalProtocolError, match="beam_angles_rad and beam_angles_crad_q"):
        RobotConfig(tuple(angles), tuple(angles_q), 300)


def test_robot_needs_its_parts():
    config = RobotConfig(ANGLES, ANGLES_Q, 300)
    node, ekf, tfc = Node(NodeConfig(0, 4, 4)), FixedEkf(EkfConfig(), 1, 1, 0), Tfc()
    for args, name in (((None, ekf, tfc), "node"), ((node, None, tfc), "ekf"),
                       ((node, ekf, None), "tfc")):
        with pytest.raises(LocalProtocolError, match=f"{name} is required"):
            Robot(0, *args, config)  # type: ignore[arg-type]
    with pytest.raises(LocalProtocolError, match="config must be a RobotConfig"):
        Robot(0, node, ekf, tfc, {"max_range_mm": 300})  # type: ignore[arg-type]


def test_same_inputs_give_the_same_frames_and_commands():
    def run() -> list:
        a, b = make_robot(0, calibration_ticks=2), make_robot(1, x_cm=45.0, calibration_ticks=2)
        out = []
        for k in range(12):
            gyro = Gyro(0.003 * (k % 3), TICK_S)
            fa, ca = a.on_tick(50 * k, Odometry(0.002, 0.003), gyro, ring(0.1 + 0.01 * k))
            fb, cb = b.on_tick(50 * k + 7, STILL, gyro, NO_RETURN)
            b.on_packet(fa[0], 50 * k + 1)
            a.on_packet(fb[0], 50 * k + 8)
            out.append((fa, ca, fb, cb))
        return out
    assert run() == run()
