"""One robot's on-board loop: IR + odometry -> BA-EKF -> ATOP/PDE/SCC -> TFC, on the engine.

`RobotAgent` implements the engine's agent protocol (`on_tick(now_us) -> frames`,
`on_frame(frame, now_us, rssi_dbm)`). It reads only what the robot could read: its own wheel
odometry, gyro and IR returns from the world's sensor models, and the frames the radio medium
hands it. Its outputs are frames and a (v, omega) command, which the world applies at its next
physics step. Nothing here computes a metric.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from netsim_protocol import fixed as fx
from netsim_protocol.codec import decode_packet_cached
from netsim_protocol.ekf import CellMap, FixedEkf
from netsim_protocol.errors import RemoteProtocolError
from netsim_protocol.records import Pose
from netsim_protocol.sensing import heading_256, sense
from netsim_protocol.tfc import NeighbourTable, Tfc

from netsim.agents.boundary import BASE_TICK_CYCLES, MAPPER_CYCLES_PER_BEAM, SensorBoundary
from netsim.world.world import World


def _i16(v: int) -> int:
    return max(-32768, min(32767, v))


class RobotAgent(SensorBoundary):
    """Robot `robot_id`'s stack: its node (Python or firmware), estimator, controller.

    Args:
        robot_id: index into the world.
        world: the ground truth the robot's sensors read.
        node: a `netsim_protocol.node.Node` or a `netsim.cstack.node.FirmwareNode`.
        ekf: the robot's BA-EKF, started at its deployment pose.
        tfc: the robot's controller.
        commands: the shared (N, 2) command array the world applies.
        beam_angles_rad: IR beam directions relative to the heading.
        beam_angles_q: the same, in the fixed-point units `netsim_protocol.sensing` takes.
        envelope_cm: neighbour-masking envelope radius.
        on_masked: optional observer hook `(robot_id, masked, hits)`; never steers the robot.
        scan: where the IR returns come from, `scan(robot_id) -> (ranges_m, hits)`; default
            the world's own per-robot scan. The full run passes the scans the physics step
            took for every robot at once (vectorised), so a reading is up to one physics
            step old: 25 ms on average, 2 mm at the robots' speed, a tenth of a cell.
    """

    __slots__ = ("node", "ekf", "tfc", "table", "last_beams")

    def __init__(self, robot_id: int, world: World, node: Any, ekf: FixedEkf, tfc: Tfc,
                 commands: np.ndarray, beam_angles_rad: list[float], beam_angles_q: list[int],
                 envelope_cm: int = 5,
                 on_masked: Callable[[int, np.ndarray, np.ndarray], None] | None = None,
                 scan: Callable[[int], tuple[np.ndarray, np.ndarray]] | None = None,
                 calibration_ticks: int = 20,
                 pose_oracle: Callable[[int], tuple[int, int, int]] | None = None) -> None:
        super().__init__(robot_id, world, commands, beam_angles_rad, beam_angles_q, envelope_cm,
                         on_masked, scan, calibration_ticks, pose_oracle)
        self.node = node
        self.ekf = ekf
        self.tfc = tfc
        self.table = NeighbourTable(robot_id)
        self.last_beams: tuple[Any, ...] = ()

    def on_tick(self, now_us: int) -> list[bytes]:
        """Sense, estimate, map, encode and plan; return the frame(s) to broadcast."""
        i = self.robot_id
        now_ms = now_us // 1000
        dl, dr, gyro, calibrating, ranges, hits, ranges_l, hits_l = self.read_sensors(now_us)
        # The merged map as it stands now (everything merged since the last tick included):
        # the EKF's expected ranges and the controller's frontiers are read from it.
        cls = self.node.classify()
        h_cells, w_cells = cls.shape

        # int8 cells as bytes: FixedEkf marches them directly (a Python index per cell, not a
        # numpy one); any other filter calls the CellMap as its lookup.
        lookup = CellMap(cls.tobytes(), w_cells, h_cells)
        est = self.ekf
        before = est.cycles_used
        est.step(dl * 100, dr * 100, gyro, [r * 100 for r in ranges_l], hits_l, self.angles,
                 lookup, w_cells, h_cells)
        xq, yq, thq = est.pose_q16() if self.pose_oracle is None else self.pose_oracle(i)
        heard = self.table.positions_cm(now_ms)
        r_mm = [min(self.max_mm, int(round(r * 1000))) for r in ranges_l]
        sensed = sense(xq, yq, thq, r_mm, hits_l, self.angles_q, self.max_mm,
                       [(x, y) for _, x, y in heard], self.envelope_cm)
        if self.on_masked is not None:
            self.on_masked(i, np.array(sensed.masked, dtype=bool), hits)
        pose = Pose(_i16(fx.to_int_round(xq)), _i16(fx.to_int_round(yq)), heading_256(thq))
        frames: list[bytes] = self.node.on_tick(now_ms, pose, sensed.beams)
        self.last_beams = sensed.beams
        self.last_pose = pose
        # The controller steers by the same pose the robot mapped with (heading in centiradians).
        x_cm, y_cm, th = fx.to_float(xq), fx.to_float(yq), fx.to_float(thq) / 100
        self.commands[i] = self.tfc.command(
            self.tick, (x_cm / 100, y_cm / 100, th), cls, ranges_l, hits_l, self.angles,
            [(x / 100, y / 100) for _, x, y in heard])
        if calibrating:
            self.commands[i] = 0.0
        self.cycles += (est.cycles_used - before + MAPPER_CYCLES_PER_BEAM * len(sensed.beams)
                        + BASE_TICK_CYCLES)
        self.tick += 1
        return frames

    def on_frame(self, frame: bytes, now_us: int, rssi_dbm: float) -> None:
        """Merge a received frame and note the sender's pose from its header."""
        now_ms = now_us // 1000
        node = self.node
        before = node.frames_applied
        node.on_packet(frame, now_ms)
        if node.frames_applied == before:
            # Rejected (bad CRC, bad tag, replay, out of range...): a frame the stack refused
            # must not plant a phantom neighbour in collision avoidance or masking either.
            return
        try:
            # The node has just decoded these bytes (memoised: this is a cache hit for the
            # Python node). A frame that decodes passed the CRC and holds the very header
            # note_frame would parse, so its pose is taken without parsing and checking again.
            packet = decode_packet_cached(bytes(frame))
        except RemoteProtocolError:
            self.table.note_frame(frame, now_ms)  # e.g. sealed (auth) frames: header only
            return
        p = packet.pose
        self.table.note(packet.sender_id, p.x_cm, p.y_cm, p.heading, now_ms)
