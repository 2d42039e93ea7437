"""The thin agent that feeds one robot's sans-IO Python stack from the world, on the engine.

`RobotAgent` implements the engine's agent protocol (`on_tick(now_us) -> frames`,
`on_frame(frame, now_us, rssi_dbm)`) around a `netsim_protocol.robot.Robot`, which owns the
on-board loop (calibration, BA-EKF, sensing and masking, node, controller, neighbour table).
The agent does only what reads or writes the world: it reads the robot's own wheel odometry,
gyro and IR returns from the world's sensor models (`SensorBoundary`), asks the pose oracle
of a study, writes the robot's (v, omega) command into the shared command array the world
applies at its next physics step, calls the masking observer hook and counts the cycles the
energy meter charges. Nothing here computes a metric.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from netsim_protocol.ekf import FixedEkf
from netsim_protocol.node import decode_received_cached
from netsim_protocol.robot import Gyro, Odometry, Robot, RobotConfig, Scan
from netsim_protocol.tfc import NeighbourTable, Tfc

from netsim.agents.boundary import BASE_TICK_CYCLES, MAPPER_CYCLES_PER_BEAM, SensorBoundary
from netsim.world.world import World


class RobotAgent(SensorBoundary):
    """Robot `robot_id`'s stack (`Robot`) fed from the world.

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
        calibration_ticks: ticks the robot holds still while its gyro bias is averaged.
        pose_oracle: optional `(robot_id) -> Q16.16 (x_cm, y_cm, theta_crad)` the robot
            senses, sends and steers by instead of its estimate (a study's oracle).

    Raises:
        LocalProtocolError: a configuration `Robot` refuses (naming the field).
    """

    # node, ekf, tfc, table: the Robot's parts, fixed for its life, as plain attributes (the
    # firmware agent has the same names over its C views), so observers read either alike.
    __slots__ = ("robot", "node", "ekf", "tfc", "table")

    def __init__(self, robot_id: int, world: World, node: Any, ekf: FixedEkf, tfc: Tfc,
                 commands: np.ndarray, beam_angles_rad: list[float], beam_angles_q: list[int],
                 envelope_cm: int = 5,
                 on_masked: Callable[[int, np.ndarray, np.ndarray], None] | None = None,
                 scan: Callable[[int], tuple[np.ndarray, np.ndarray]] | None = None,
                 calibration_ticks: int = 20,
                 pose_oracle: Callable[[int], tuple[int, int, int]] | None = None) -> None:
        super().__init__(robot_id, world, commands, beam_angles_rad, beam_angles_q, envelope_cm,
                         on_masked, scan, calibration_ticks, pose_oracle)
        config = RobotConfig(tuple(beam_angles_rad), tuple(beam_angles_q), self.max_mm,
                             envelope_cm, calibration_ticks)
        self.robot = Robot(robot_id, node, ekf, tfc, config)
        self.node: Any = self.robot.node
        self.ekf: Any = self.robot.ekf
        self.tfc: Tfc = self.robot.tfc
        self.table: NeighbourTable = self.robot.table

    @property
    def last_beams(self) -> tuple[Any, ...]:
        """The beams the last tick mapped."""
        return self.robot.beams

    def on_tick(self, now_us: int) -> list[bytes]:
        """Read the sensors, run the robot's tick, apply its command; return its frame(s)."""
        i = self.robot_id
        dl, dr, gyro, dt_s, _ranges, hits, ranges_l, hits_l = self.read_raw(now_us)
        oracle = self.pose_oracle
        robot = self.robot
        before = robot.ekf.cycles_used
        frames, command = robot.on_tick(now_us // 1000, Odometry(dl, dr), Gyro(gyro, dt_s),
                                        Scan(ranges_l, hits_l),
                                        None if oracle is None else oracle(i))
        if self.on_masked is not None:
            self.on_masked(i, np.array(robot.masked, dtype=bool), hits)
        self.last_pose = robot.header_pose
        self.commands[i] = command
        # The energy model's CPU cycles: the filter's own cost model, the mapper per beam and
        # the rest of the tick (measured here, as for the C robot's agent).
        self.cycles += (robot.ekf.cycles_used - before
                        + MAPPER_CYCLES_PER_BEAM * len(robot.beams) + BASE_TICK_CYCLES)
        self.tick += 1
        return frames

    def on_frame(self, frame: bytes, now_us: int, rssi_dbm: float) -> None:
        """Hand a received frame to the robot (merge; an accepted header pose is noted).

        The medium hands one broadcast's bytes to each of its receivers in turn: the decode
        is memoised on them, so it runs once per frame and every receiver gets the same
        decoded frame (decision 1012); the robot's result is on_packet's.
        """
        self.robot.on_received(decode_received_cached(frame), now_us // 1000)
