"""One builder of a swarm from a scenario: world, pose filters, controllers, agents, meters.

    swarm = build_swarm(cfg)     # cfg: netsim.scenario.SimConfig

Every run kind builds its robots here, in one order (arena, placement and world noise from
the run's seed root; then each robot's node, filter and agent in id order), so one seed
gives the same swarm whoever runs it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from netsim_protocol.ekf import EKF_FILTERS, EkfConfig, FixedEkf
from netsim_protocol.node import Node, NodeConfig
from netsim_protocol.sensing import beam_angles_crad_q
from netsim_protocol.tfc import Tfc, TfcConfig

from netsim.agents.robot import RobotAgent
from netsim.engine.rng import Streams
from netsim.metrics.meters import MaskBatch, MaskMeter
from netsim.metrics.truth import Truth, build_truth, map_tiles
from netsim.runs.maplimits import check_arena, check_arena_config, cut_region
from netsim.scenario import SimConfig
from netsim.world.arena import Arena
from netsim.world.arenas import build_arena
from netsim.world.world import BodyConfig, World, place_robots
from netsim.world.world import SensorConfig as WorldSensor

NodeFactory = Callable[[SimConfig, int, int, int], Any]  # (cfg, robot_id, tiles_x, tiles_y)
# (config, x_cm, y_cm, theta_rad) at the deployment pose -> the robot's pose filter
EkfFactory = Callable[[EkfConfig, float, float, float], Any]


def scenario_arena(cfg: SimConfig, streams: Streams | None = None) -> Arena:
    """Build the scenario's arena: the ground truth raster (a map is read from its files).

    A command calls it before making its output folder when the arena is a map file, so that
    a bad map stops the run before anything is written. The scenario's `arena.region` cuts
    the arena; an arena beyond the wire's 65,535 tiles is refused here (netsim.runs.maplimits).
    """
    check_arena_config(cfg)
    a = cfg.arena
    arena = build_arena(a.kind, streams or Streams(cfg.run.seed), width_m=a.width_m,
                        height_m=a.height_m, obstacles=a.obstacles,
                        thin_obstacles=a.thin_obstacles, map_path=a.map,
                        map_m_per_px=a.map_m_per_px, map_loader=a.map_loader)
    if a.region is not None:
        arena = cut_region(arena, a.region)
    check_arena(arena, cfg)
    return arena


def check_map_files(cfg: SimConfig) -> None:
    """Read a map arena's YAML and image now, and check every arena's size.

    For the commands that write files: a bad map, or an arena beyond the wire's 65,535 tiles
    (decision 0886), is exit 2, one line naming the file and key, before `--out` is made
    (`netsim run`, `compare`, `sweep`, `forged`).

    Raises:
        UsageError: naming the map file and the key or what in the image is wrong.
    """
    if cfg.arena.kind == "map":
        scenario_arena(cfg)
    else:
        check_arena_config(cfg)


def build_world(cfg: SimConfig, streams: Streams | None = None) -> tuple[Arena, World]:
    """Build the arena and place the robots (refusing impossible placements by index).

    The arena, placement and world noise draw from their own categories of `streams`
    (default: `Streams(cfg.run.seed)`, the run's one seed root; see netsim.engine.rng).
    """
    streams = streams or Streams(cfg.run.seed)
    arena = scenario_arena(cfg, streams)
    body = BodyConfig(radius_m=cfg.swarm.diameter_m / 2,
                      max_speed_m_s=max(1e-3, cfg.swarm.speed_mps))
    sensor = WorldSensor(beams=cfg.sensor.beams, max_range_m=cfg.sensor.max_range_m,
                         range_noise_sd_m=cfg.sensor.noise_sd_m,
                         dropout_p=cfg.sensor.dropout_p, specular_p=cfg.sensor.specular_p)
    poses = place_robots(arena, cfg.swarm.robots, streams, body)
    return arena, World(arena, poses, streams, body=body, sensor=sensor)


def make_node(cfg: SimConfig, robot_id: int, tiles_x: int, tiles_y: int) -> Any:
    """Build one robot's protocol node on the chosen stack."""
    s = cfg.stack
    nc = NodeConfig(robot_id, tiles_x, tiles_y, budget_bytes=s.budget_bytes, mapper=s.mapper,
                    merge=s.merge, refresh_every_ticks=s.refresh_every_ticks,
                    dissemination=s.dissemination, digest=cfg.stack_digest.protocol())
    if s.impl == "firmware":
        from netsim.cstack.node import FirmwareNode

        return FirmwareNode(nc)
    return Node(nc)


class Scans:
    """Every robot's IR returns, taken at once (vectorised) after each physics step.

    An agent reads its own row through `scan`, so a reading is up to one physics step old:
    25 ms on average, 2 mm at the robots' speed, a tenth of a cell.
    """

    __slots__ = ("world", "ranges", "hits", "taken")

    def __init__(self, world: World) -> None:
        self.world = world
        self.ranges = np.zeros((world.n, world.sensor.beams))
        self.hits = np.zeros((world.n, world.sensor.beams), dtype=bool)
        self.taken = 0  # scans taken: whoever caches a form of the scan compares it

    def take(self) -> None:
        """Scan every robot in the world as it stands now."""
        self.ranges, self.hits = self.world.scan_all()
        self.taken += 1

    def scan(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Return robot `i`'s last (ranges_m, hits)."""
        return self.ranges[i], self.hits[i]


@dataclass
class Swarm:
    """A built swarm, ready for a run kind to drive.

    Attributes:
        arena: the ground-truth raster.
        world: the truth the robots' sensors read.
        truth: the per-cell ground truth the metrics use.
        agents: one agent per robot, in id order.
        commands: the shared (N, 2) command array the agents write and the world applies.
        scans: the vectorised IR returns the agents read.
        mask: the neighbour-masking meter fed by the agents' observer hook.
    """

    arena: Arena
    world: World
    truth: Truth
    agents: list[Any]
    commands: np.ndarray
    scans: Scans
    mask: MaskMeter

    @property
    def origin_m(self) -> tuple[float, float]:
        """The arena's lower-left corner: the robots' map frame starts there."""
        ox, oy = self.arena.origin_m
        return ox, oy


def build_swarm(cfg: SimConfig, node_factory: NodeFactory | None = None,
                ekf_factory: EkfFactory | None = None) -> Swarm:
    """Build the world and every robot's node, filter, controller and agent.

    Args:
        cfg: the validated scenario.
        node_factory: builds each robot's node, `(cfg, robot_id, tiles_x, tiles_y) -> node`;
            default `make_node` (the scenario's stack).
        ekf_factory: builds each robot's pose filter at its deployment pose, `(config,
            x_cm, y_cm, theta_rad) -> filter`; default the Q16.16 `FixedEkf`.

    Raises:
        UsageError: an impossible combination (e.g. robots that do not fit the arena).
    """
    # One seed root: the world's streams and the engine's (Simulation makes its own
    # Streams(cfg.run.seed)) are categories of the same table, never the same stream.
    arena, world = build_world(cfg, Streams(cfg.run.seed))
    n = world.n
    tiles_x, tiles_y = map_tiles(arena)
    truth = build_truth(arena, world.positions_m())
    ox, oy = arena.origin_m

    ekf_cfg = EkfConfig(max_range_cm=world.sensor.max_range_m * 100,
                        **EKF_FILTERS[cfg.stack.ekf])
    tfc_cfg = TfcConfig(radio_range_m=cfg.radio.range_m,
                        v_max_m_s=min(0.08, world.body.max_speed_m_s),
                        safety_stop_m=world.body.radius_m + 0.02)
    angles = [float(x) for x in world.sensor.beam_angles_rad()]
    angles_q = beam_angles_crad_q(world.sensor.beams)
    commands = np.zeros((n, 2))
    mask = MaskMeter()
    scans = Scans(world)
    scans.take()
    # Every agent reads its IR from `scans`: the masks of a scan are counted in one pass
    # (decision 0994), the same counts as MaskMeter.add per tick.
    observe_mask = MaskBatch(mask, world.sensor.beams, lambda: scans.hits,
                             lambda: world.last_scan_who, capacity=2 * n + 16)
    agents: list[Any] = []
    for i, p in enumerate(world.poses_m()):
        node = (node_factory or make_node)(cfg, i, tiles_x, tiles_y)
        ekf = (ekf_factory or FixedEkf)(ekf_cfg, (p[0] - ox) * 100, (p[1] - oy) * 100, p[2])
        agent_cls: Any = RobotAgent
        if cfg.stack.impl == "firmware":
            from netsim.agents.firmware import agent_class  # EKF + sensing + node tick in C

            agent_cls = agent_class(node, ekf)
        agents.append(agent_cls(i, world, node, ekf, Tfc(tfc_cfg), commands, angles,
                                angles_q, on_masked=observe_mask, scan=scans.scan))
    if cfg.stack.impl == "firmware":
        from netsim.agents.firmware import share_scan_rows

        share_scan_rows(agents, scans)  # one fixed-point conversion per scan (decision 0916)
    return Swarm(arena, world, truth, agents, commands, scans, mask)
