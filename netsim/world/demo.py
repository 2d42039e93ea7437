"""A pure-Python standalone loop: World + the robots' stack at 20 Hz with ideal delivery.

It runs the components end to end before (and independently of) the SimPy engine: each tick
the world moves, every robot (in id order) reads odometry, gyro and IR, runs the BA-EKF
against its own map, turns the scan into beams (masking neighbours heard in headers), runs
its protocol node, and plans its next command with TFC. Frames are then delivered ideally:
every robot within ``radio_range_m`` (true distance) of the sender receives every frame of
this tick, in sender-then-receiver id order, before the next tick. Observers sample the
metrics; nothing they compute reaches a robot.

With ``record=True`` the beams, header poses and deliveries of every tick are kept, so
``replay_mappers`` can run other mappers (atop | logodds | bresenham) on the very same
trajectory and noise and score them side by side.

The map frame is the arena's, shifted so that the arena's lower-left corner is (0, 0); each
robot's estimator starts at its true pose (a known deployment, as in the paper's testbed).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from netsim_protocol import detmath
from netsim_protocol import fixed as fx
from netsim_protocol.atop import Beam
from netsim_protocol.ekf import EkfConfig, FixedEkf
from netsim_protocol.node import Node, NodeConfig
from netsim_protocol.records import Pose
from netsim_protocol.sensing import beam_angles_crad_q
from netsim_protocol.tfc import Tfc, TfcConfig

from netsim.agents.robot import RobotAgent
from netsim.engine.rng import Streams
from netsim.errors import UsageError
from netsim.metrics.maps import MapSeries
from netsim.metrics.meters import (
    EnergyMeter,
    MaskMeter,
    TrafficMeter,
    collisions_per_robot_hour,
    espnow_airtime_us,
)
from netsim.metrics.truth import Truth, build_truth, map_tiles
from netsim.world.arena import Arena
from netsim.world.world import BodyConfig, SensorConfig, World, pairs_within, place_robots

TICK_MS = 50

NodeFactory = Callable[[int, int, int], Any]


def node_factory(mapper: str = "atop", merge: str = "scc", budget_bytes: int = 110,
                 refresh_every_ticks: int = 4) -> NodeFactory:
    """Return a factory ``(robot_id, tiles_x, tiles_y) -> Node`` for the protocol stack."""

    def make(robot_id: int, tiles_x: int, tiles_y: int) -> Node:
        return Node(NodeConfig(robot_id, tiles_x, tiles_y, budget_bytes=budget_bytes,
                               mapper=mapper, merge=merge,
                               refresh_every_ticks=refresh_every_ticks))

    return make


@dataclass
class Recording:
    """What the robots sensed and heard, tick by tick (input of ``replay_mappers``)."""

    beams: list[list[tuple[Beam, ...]]] = field(default_factory=list)
    poses: list[list[Pose]] = field(default_factory=list)
    links: list[list[tuple[int, int]]] = field(default_factory=list)


@dataclass
class StandaloneResult:
    """Everything a standalone run produced: final state, metric series and meters."""

    world: World
    nodes: list[Any]
    ekfs: list[FixedEkf]
    tfcs: list[Tfc]
    truth: Truth
    maps: MapSeries
    traffic: TrafficMeter
    mask: MaskMeter
    energy: EnergyMeter
    duration_s: float
    ticks: int
    pose_error_cm: list[float]
    recording: Recording | None

    def collisions_per_robot_hour(self) -> float:
        """Return collision onsets per robot-hour over the run."""
        return collisions_per_robot_hour(self.world.collision_counts, self.duration_s)


def run_standalone(arena: Arena, n_robots: int, duration_s: float, seed: int,
                   node_factory: NodeFactory, *, radio_range_m: float = 1.0,
                   sample_every_s: float = 1.0, sensor: SensorConfig | None = None,
                   body: BodyConfig | None = None, ekf: EkfConfig | None = None,
                   tfc: TfcConfig | None = None, envelope_cm: int = 5,
                   record: bool = False, poses: np.ndarray | None = None,
                   pose_source: str = "ekf", gyro_calibration_s: float = 1.0
                   ) -> StandaloneResult:
    """Run World + Nodes at 20 Hz with ideal delivery; return metrics and final state.

    Args:
        arena: the ground truth.
        n_robots: robots (1..254), deployed as a cluster around the arena centre.
        duration_s: simulated time (> 0).
        seed: the run's seed; placement and world noise are its `Streams` categories.
        node_factory: ``(robot_id, tiles_x, tiles_y) -> node`` (see ``node_factory``).
        radio_range_m: ideal delivery range (> 0).
        sample_every_s: metric sampling period.
        sensor: IR/odometry/gyro model.
        body: robot body and limits.
        ekf: estimator configuration; default: EkfConfig (tuned for the robot's own ATOP
            map) with the sensor's max range.
        tfc: controller configuration (radio range follows ``radio_range_m``).
        envelope_cm: neighbour-masking envelope radius.
        record: keep beams, poses and deliveries for ``replay_mappers``.
        poses: explicit start poses (N, 3) instead of the cluster placement.
        pose_source: "ekf" (the robot's own estimate) or "truth" (an oracle baseline that
            isolates mapping and exchange from estimation errors).
        gyro_calibration_s: the robots first hold still this long and take the mean gyro
            rate as their bias estimate, subtracted afterwards (0 disables it).

    Raises:
        UsageError: an argument out of range, naming it.
    """
    if not isinstance(n_robots, int) or not 1 <= n_robots <= 254:
        raise UsageError(f"n_robots = {n_robots!r}; allowed: 1 to 254 (u8 sender ids)")
    if not duration_s > 0:
        raise UsageError(f"duration_s = {duration_s}; allowed: > 0")
    if not radio_range_m > 0:
        raise UsageError(f"radio_range_m = {radio_range_m}; allowed: > 0")
    if pose_source not in ("ekf", "truth"):
        raise UsageError(f"pose_source = {pose_source!r}; allowed: ekf, truth")
    oracle = pose_source == "truth"
    if not 0 <= gyro_calibration_s < duration_s:
        raise UsageError(f"gyro_calibration_s = {gyro_calibration_s}; allowed: 0 <= value < "
                         f"duration_s = {duration_s}")
    if not sample_every_s > 0:
        raise UsageError(f"sample_every_s = {sample_every_s}; allowed: > 0")
    sensor = sensor or SensorConfig()
    body = body or BodyConfig()
    ekf_cfg = ekf or EkfConfig(max_range_cm=sensor.max_range_m * 100)
    tfc_cfg = tfc or TfcConfig(radio_range_m=radio_range_m,
                               v_max_m_s=min(0.08, body.max_speed_m_s),
                               safety_stop_m=body.radius_m + 0.02)
    streams = Streams(seed)
    if poses is None:
        poses = place_robots(arena, n_robots, streams, body)
    world = World(arena, poses, streams, body=body, sensor=sensor)
    n = world.n
    tiles_x, tiles_y = map_tiles(arena)
    truth = build_truth(arena, world.positions_m())
    ox, oy = arena.origin_m
    nodes = [node_factory(i, tiles_x, tiles_y) for i in range(n)]
    start = world.poses_m()
    ekfs = [FixedEkf(ekf_cfg, (p[0] - ox) * 100, (p[1] - oy) * 100, p[2]) for p in start]
    tfcs = [Tfc(tfc_cfg) for _ in range(n)]
    angles = [float(a) for a in sensor.beam_angles_rad()]
    angles_q = beam_angles_crad_q(sensor.beams)
    maps = MapSeries()
    traffic = TrafficMeter(n)
    mask = MaskMeter()
    energy = EnergyMeter(n)
    recording = Recording() if record else None
    n_ticks = int(round(duration_s * 1000 / TICK_MS))
    sample_every = max(1, int(round(sample_every_s * 1000 / TICK_MS)))
    dt_s = TICK_MS / 1000
    commands = np.zeros((n, 2))
    n_cal = int(round(gyro_calibration_s * 1000 / TICK_MS))
    pose_error: list[float] = []
    scans: dict[str, np.ndarray] = {}
    true_now = world.poses_m()

    def scan(i: int) -> tuple[np.ndarray, np.ndarray]:
        return scans["ranges"][i], scans["hits"][i]

    def observe_mask(i: int, masked: np.ndarray, hits: np.ndarray) -> None:
        mask.add(masked, hits, world.last_scan_truth[i][1])

    def truth_pose(i: int) -> tuple[int, int, int]:
        # Oracle baseline: the robot is told its true pose (isolates the mapper and the
        # exchange from the estimator); the EKF still runs for its figures.
        tp = true_now[i]
        return (fx.from_float((tp[0] - ox) * 100), fx.from_float((tp[1] - oy) * 100),
                fx.from_float(tp[2] * 100))

    # The same on-board loop as the engine's runs (netsim.agents.robot), driven here in lock-step.
    agents = [RobotAgent(i, world, nodes[i], ekfs[i], tfcs[i], commands, angles, angles_q,
                         envelope_cm, on_masked=observe_mask, scan=scan,
                         calibration_ticks=n_cal,
                         pose_oracle=truth_pose if oracle else None) for i in range(n)]
    for tick in range(n_ticks):
        now_ms = tick * TICK_MS
        world.step(dt_s, commands)
        scans["ranges"], scans["hits"] = world.scan_all()
        true_now = world.poses_m()
        tx_air = np.zeros(n)
        rx_air = np.zeros(n)
        cycles_before = np.array([a.cycles for a in agents])
        outbox: list[list[bytes]] = []
        for a in agents:
            frames = a.on_tick(now_ms * 1000)
            outbox.append(frames)
            for f in frames:
                traffic.sent(a.robot_id, len(f))
                tx_air[a.robot_id] += espnow_airtime_us(len(f))
        cycles = np.array([a.cycles for a in agents]) - cycles_before
        ii, jj = pairs_within(world.positions_m(), radio_range_m)
        links = sorted(list(zip(ii.tolist(), jj.tolist(), strict=True))
                       + list(zip(jj.tolist(), ii.tolist(), strict=True)))
        for sender, receiver in links:
            for f in outbox[sender]:
                agents[receiver].on_frame(f, now_ms * 1000, 0.0)
                traffic.heard(receiver, len(f))
                rx_air[receiver] += espnow_airtime_us(len(f))
        if recording is not None:
            recording.beams.append([a.last_beams for a in agents])
            recording.poses.append([a.last_pose for a in agents])  # type: ignore[misc]
            recording.links.append(links)
        wheel = np.abs(world.velocities()[:, 0]) + np.abs(world.velocities()[:, 1]) * (
            body.wheel_base_m / 2)
        energy.tick(dt_s, cycles, tx_air, rx_air, wheel)
        if (tick + 1) % sample_every == 0 or tick == n_ticks - 1:
            t_s = (tick + 1) * dt_s
            maps.sample(t_s, [node.classify() for node in nodes], truth)
            energy.sample(t_s)
            true = world.poses_m()
            err = [detmath.hypot(e.pose()[0] - (p[0] - ox) * 100,
                                 e.pose()[1] - (p[1] - oy) * 100)
                   for e, p in zip(ekfs, true, strict=True)]
            pose_error.append(math.fsum(err) / len(err))
    return StandaloneResult(world, nodes, ekfs, tfcs, truth, maps, traffic, mask, energy,
                            n_ticks * dt_s, n_ticks, pose_error, recording)


def replay_mappers(recording: Recording, truth: Truth, tiles: tuple[int, int],
                   factories: Mapping[str, NodeFactory], sample_every_s: float = 1.0
                   ) -> dict[str, MapSeries]:
    """Score several mappers on one recorded run: same beams, poses and deliveries.

    Args:
        recording: from ``run_standalone(..., record=True)``.
        truth: that run's ground truth (``StandaloneResult.truth``).
        tiles: (tiles_x, tiles_y) of the map.
        factories: name -> node factory, e.g. {"atop": node_factory("atop"), ...}.
        sample_every_s: metric sampling period.
    """
    if not recording.beams:
        raise UsageError("recording: it holds no ticks; run with record=True")
    n = len(recording.beams[0])
    sample_every = max(1, int(round(sample_every_s * 1000 / TICK_MS)))
    out: dict[str, MapSeries] = {}
    for name in sorted(factories):
        nodes = [factories[name](i, *tiles) for i in range(n)]
        series = MapSeries()
        n_ticks = len(recording.beams)
        for tick in range(n_ticks):
            now_ms = tick * TICK_MS
            outbox = [nodes[i].on_tick(now_ms, recording.poses[tick][i],
                                       recording.beams[tick][i]) for i in range(n)]
            for sender, receiver in recording.links[tick]:
                for f in outbox[sender]:
                    nodes[receiver].on_packet(f, now_ms)
            if (tick + 1) % sample_every == 0 or tick == n_ticks - 1:
                series.sample((tick + 1) * TICK_MS / 1000, [nd.classify() for nd in nodes],
                              truth)
        out[name] = series
    return out


def summary(result: StandaloneResult) -> dict[str, float | None]:
    """Return the headline figures of a run (final values of each metric)."""
    m = result.maps
    return {
        "iou": m.iou_mean[-1] if m.iou_mean else None,
        "coverage": m.coverage_mean[-1] if m.coverage_mean else None,
        "coverage_union": m.coverage_union[-1] if m.coverage_union else None,
        "tfrr": m.tfrr_mean[-1] if m.tfrr_mean else None,
        "differing_cells": float(m.differing_cells[-1]) if m.differing_cells else None,
        "consensus_time_s": m.consensus_time_s(),
        "collisions_per_robot_hour": result.collisions_per_robot_hour(),
        "bytes_per_packet": result.traffic.bytes_per_packet(),
        "bytes_per_s_per_robot": result.traffic.bytes_per_s_per_robot(result.duration_s),
        "mask_precision": result.mask.precision(),
        "mask_recall": result.mask.recall(),
        "pose_error_cm": result.pose_error_cm[-1] if result.pose_error_cm else None,
        "battery_soc": (math.fsum(result.energy.soc[-1].tolist()) / result.energy.n_robots
                        if result.energy.soc else None),
    }
