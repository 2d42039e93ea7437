"""RobotAgent, the thin agent: it feeds `netsim_protocol.robot.Robot` from the world and applies
what comes back (the command array, the masking hook, the cycle count, the engine's clock in
microseconds). The robot's own behaviour is tests/protocol/test_robot.py's.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
from netsim_protocol.codec import encode_packet
from netsim_protocol.ekf import EkfConfig, FixedEkf
from netsim_protocol.node import Node, NodeConfig
from netsim_protocol.records import Packet, Pose, TileRecord
from netsim_protocol.robot import Gyro, Odometry, Robot, RobotConfig, Scan
from netsim_protocol.sensing import beam_angles_crad_q
from netsim_protocol.tfc import Tfc, TfcConfig

from netsim.agents.boundary import BASE_TICK_CYCLES, MAPPER_CYCLES_PER_BEAM
from netsim.agents.robot import RobotAgent

FULL = (1 << 64) - 1
BEAMS = 4
ANGLES = [2 * math.pi * k / BEAMS for k in range(BEAMS)]


class ScriptedWorld:
    """A stand-in world: the odometry, gyro and scan of every tick from a script."""

    def __init__(self, script: list[tuple[float, float, float, list[float], list[bool]]]):
        self.sensor = SimpleNamespace(max_range_m=0.3)
        self.script = script
        self.k = -1

    def odometry(self, i: int) -> tuple[float, float]:
        self.k += 1
        return self.script[self.k][0], self.script[self.k][1]

    def gyro(self, i: int) -> float:
        return self.script[self.k][2]

    def scan(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        s = self.script[self.k]
        return np.array(s[3]), np.array(s[4])


def _parts(robot_id: int) -> tuple[Node, FixedEkf, Tfc]:
    return (Node(NodeConfig(robot_id, 4, 4)), FixedEkf(EkfConfig(max_range_cm=30.0), 32, 32, 0),
            Tfc(TfcConfig()))


def _script(ticks: int) -> list[tuple[float, float, float, list[float], list[bool]]]:
    return [(0.001 * k, 0.0012 * k, 0.004, [0.1 + 0.01 * k] * BEAMS, [k % 2 == 0] * BEAMS)
            for k in range(ticks)]


def test_the_agent_feeds_the_robot_what_the_world_reads_and_applies_its_command():
    script = _script(6)
    world = ScriptedWorld(script)
    commands = np.full((3, 2), -1.0)
    masked_seen: list[tuple[int, list[bool], list[bool]]] = []
    agent = RobotAgent(2, world, *_parts(2), commands, ANGLES,  # type: ignore[arg-type]
                       beam_angles_crad_q(BEAMS), calibration_ticks=2, scan=world.scan,
                       on_masked=lambda i, m, h: masked_seen.append((i, m.tolist(),
                                                                    h.tolist())))
    twin = Robot(2, *_parts(2), RobotConfig(tuple(ANGLES), tuple(beam_angles_crad_q(BEAMS)),
                                            300, calibration_ticks=2))
    now_us = [0, 50_300, 99_800, 150_000, 201_700, 250_000]
    cycles = 0.0
    for k, t in enumerate(now_us):
        before = twin.ekf.cycles_used
        frames = agent.on_tick(t)
        dt_s = 0.05 if k == 0 else (t - now_us[k - 1]) / 1e6
        dl, dr, g, ranges, hits = script[k]
        want, cmd = twin.on_tick(t // 1000, Odometry(dl, dr), Gyro(g, dt_s), Scan(ranges, hits))
        assert frames == want
        assert tuple(commands[2]) == cmd and (commands[:2] == -1.0).all()
        assert agent.last_pose == twin.header_pose and agent.last_beams == twin.beams
        assert masked_seen[-1] == (2, list(twin.masked), hits)
        cycles += (twin.ekf.cycles_used - before + MAPPER_CYCLES_PER_BEAM * len(twin.beams)
                   + BASE_TICK_CYCLES)
        assert agent.cycles == cycles
    assert agent.tick == agent.robot.tick == 6
    assert agent.ekf.cycles_used == twin.ekf.cycles_used > 0


def test_on_frame_hands_the_frame_over_in_milliseconds():
    world = ScriptedWorld([])
    agent = RobotAgent(0, world, *_parts(0), np.zeros((4, 2)), ANGLES,  # type: ignore[arg-type]
                       beam_angles_crad_q(BEAMS))
    rec = TileRecord(0, 64, False, 0, False, FULL, bytes([0x01]) * 64)
    frame = encode_packet(Packet(3, 7, Pose(-120, 450, 200), (rec,)))
    agent.on_frame(frame, 5_000_999, -50.0)
    assert agent.node.frames_applied == 1
    assert agent.table._latest == {3: (-120, 450, 200, 5000)}
    agent.on_frame(frame[:-1], 6_000_000, -50.0)  # refused: no neighbour, nothing merged
    assert agent.node.frames_applied == 1 and agent.table._latest[3][3] == 5000
