"""A whole run: the world, N robots running the full stack, the SimPy engine and the observers.

    result = run_simulation(cfg)              # cfg: netsim.scenario.SimConfig
    result.summary["consensus_time_s"], result.timeseries, result.packets

Wiring (who owns what):
- the engine (`netsim.engine`) owns time and the radio: each robot's 20 Hz task with its own
  phase, drift and jitter, the MAC, the medium, loss and the traces;
- the world (`netsim.world`) owns the truth; a physics step (a callback, not a SimPy
  process: decision 0808) moves it every `PHYSICS_STEP_US`, and the world is itself the
  medium's geometry provider (positions, walls);
- the swarm is built by `netsim.runs.swarm.build_swarm`: each robot a `netsim.agents` agent
  around a protocol node (`--stack python`: the sans-IO `netsim_protocol.node.Node`;
  `--stack firmware`: the C core through cffi);
- observers (`netsim.metrics`) sample the robots' maps every `sample_every_s`; nothing they
  compute reaches a robot.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import networkx as nx
import numpy as np
import pandas as pd
from netsim_protocol import fixed as fx
from netsim_protocol.ekf import CRAD_PER_RAD
from netsim_protocol.node import Node
from simpy.core import StopSimulation

from netsim import __version__
from netsim.agents.firmware import firmware_reception
from netsim.cstack.node import FirmwareNode
from netsim.engine import connectivity as conn
from netsim.engine.clock import RobotTiming
from netsim.engine.connectivity import ScheduledLinks
from netsim.engine.events import call_at
from netsim.engine.loss import GilbertElliott, LogDistance, UnitDisk
from netsim.engine.mac import MacConfig
from netsim.engine.radio import profile
from netsim.engine.simulation import EngineConfig, Simulation
from netsim.errors import UsageError
from netsim.metrics.airtime import AirtimeMeter
from netsim.metrics.consensus import MeteredAgent, UpdateMeter, coarse_bytes
from netsim.metrics.feed import ChangeFeed
from netsim.metrics.maps import CoarseMapSeries, MapSeries
from netsim.metrics.meters import PoseMeter, collisions_per_robot_hour
from netsim.metrics.truth import Truth, map_tiles
from netsim.runs.swarm import EkfFactory, NodeFactory, Swarm, build_swarm
from netsim.scenario import RadioConfig, SimConfig
from netsim.world.arena import Arena
from netsim.world.world import World

PHYSICS_STEP_US = 50_000
#: Every key a simulation's summary can hold (some only with a reason to give): what a sweep
#: figure may name. tests/netsim/metrics/test_consensus.py keeps it equal to a real summary.
SUMMARY_KEYS: tuple[str, ...] = (
    "scenario", "robots", "seed", "netsim_version", "stack", "mapper", "merge", "sim_s",
    "wall_s", "real_time_factor", "iou", "tfrr", "coverage", "coverage_union",
    "disagreement_final", "settle_s", "consensus_at_s", "consensus_time_s", "consensus_reason",
    "packet_bytes_p50", "packet_bytes_p95", "packet_bytes_max", "packets_sent",
    "packets_delivered", "collisions", "queue_drops", "robot_collisions_per_hour",
    "tick_overruns", "frames_rejected", "measured_B_s", "pose_error_cm", "pose_error_cm_mean",
    "nees_mean", "mask_precision", "mask_recall", "updates_seen", "updates_tracked",
    "update_sample_stride", "updates_reached_all_share", "update_pairs_reached_share",
    "update_latency_p50_s", "update_latency_p95_s", "update_latency_max_s",
    "update_latency_reason", "update_latency_bound_p50_s", "update_latency_bound_p95_s",
    "update_latency_bound_max_s", "update_latency_bound_reason", "update_latency_by_hops",
    "consensus_flood_bound_s",
    "lacking_tiles_at_settle_max", "consensus_bandwidth_bound_s", "lacking_bytes_at_settle_max",
    "consensus_bytes_bound_s", "consensus_lower_bound_0824_s", "consensus_lower_bound_s",
    "consensus_bound_note", "state_consensus_time_s", "state_consensus_reason",
    "stopped_at_s",
)
BATTERY_V = 3.7  # nominal LiPo voltage: turns the energy model's charge into joules

Progress = Callable[[float, float], None]  # (sim_s, wall_s)


@dataclass
class RunResult:
    """Everything one run produced.

    Attributes:
        summary: the headline figures (JSON-ready; see `docs/metrics.md`).
        timeseries: one row per sample: t_s, iou, coverage, tfrr, disagreement, conflicts,
            bytes_on_air, energy_j, battery_soc, pose_error_cm, nees (mean over robots of
            the filter's normalised estimation error squared).
        packets: the radio trace, one row per frame.
        receptions: one row per (frame, receiver) with the outcome.
        ticks: one row per robot tick.
        arena: the ground truth raster.
        truth: the per-cell ground truth used by the metrics.
        maps: each robot's final classified map (int8 [cy, cx]).
        contact_graph: union of all contacts over the run (edge weight = frames delivered).
        trajectory: sampled true positions, (samples, N, 2), for pictures.
        commands: the (v, omega) every physics step applied, (steps, N, 2); pass it as
            `drive` to another run to give it identical trajectories.
        updates: one row per tracked update (netsim.metrics.consensus): origin, tile, t_s,
            robots reached, whether all were, the time to reach all and its lower bound.
    """

    summary: dict[str, Any]
    timeseries: pd.DataFrame
    packets: pd.DataFrame
    receptions: pd.DataFrame
    ticks: pd.DataFrame
    arena: Arena
    truth: Truth
    maps: list[np.ndarray]
    contact_graph: nx.Graph
    trajectory: np.ndarray = field(repr=False)
    commands: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 0, 2)))
    updates: pd.DataFrame = field(repr=False, default_factory=pd.DataFrame)
    #: each frame's bytes by frame id, when the run was asked to keep them (`keep_frames`)
    frames: list[bytes] | None = field(repr=False, default=None)
    #: the pose meter with its per-robot samples (NEES, errors, NIS: PoseMeter)
    pose: PoseMeter | None = field(repr=False, default=None)


def _schedule(cfg: SimConfig, n: int) -> ScheduledLinks | None:
    c = cfg.contacts
    step_us = int(round(c.step_s * 1e6))
    if c.schedule == "radio":
        return None
    if c.schedule == "ring":
        return conn.ring_schedule(n, c.window_steps, step_us)
    if c.schedule == "line":
        return conn.line_schedule(n, c.window_steps, step_us)
    if c.schedule == "matching":
        return conn.matching_schedule(n, c.window_steps, cfg.run.seed, step_us)
    if c.schedule == "healing_partition":
        heal = max(1, int(round(c.heal_at_s / c.step_s)))
        horizon = max(heal + 1, int(math.ceil(cfg.run.duration_s / c.step_s)) + 1)
        return conn.partition_heal_schedule(n, heal, horizon, step_us)
    raise UsageError(f"contacts.schedule = {c.schedule!r} is not known")


# Stations more than this far under the sensitivity get no energy from a frame (they neither
# decode it nor count it as interference): the engine's LogDistance default relation.
ENERGY_FLOOR_BELOW_SENSITIVITY_DB = 10.0


def propagation_model(r: RadioConfig) -> UnitDisk | LogDistance:
    """Return the engine's loss model of a scenario's `[radio]` (docs/radio.md).

    `disk`: the unit disk of `range_m` (walls cut links), as before the propagation key.
    `log_distance`: PL(d) = ref_loss_db + 10 n log10(d / 1 m) + X_sigma + walls x
    wall_loss_db, decode probability a logistic curve 1 dB wide around `sensitivity_dbm`,
    carrier sense at the sensitivity, no energy 10 dB below it.
    """
    if r.propagation == "disk":
        return UnitDisk(range_m=r.range_m)
    return LogDistance(
        tx_power_dbm=r.tx_power_dbm,
        pl_d0_db=r.ref_loss_db,
        d0_m=1.0,
        exponent=r.path_loss_exponent,
        sigma_db=r.shadowing_sigma_db,
        per50_dbm=r.sensitivity_dbm,
        per_width_db=1.0,
        floor_dbm=r.sensitivity_dbm - ENERGY_FLOOR_BELOW_SENSITIVITY_DB,
        cs_threshold_dbm=r.sensitivity_dbm,
        wall_db_per_cell=0.0,
        wall_db_per_wall=r.wall_loss_db,
    )


def engine_config(cfg: SimConfig, n: int) -> EngineConfig:
    """Translate a scenario into the engine's configuration."""
    r = cfg.radio
    if r.channels != 1:
        raise UsageError(f"radio.channels = {r.channels}: a run models one shared channel; "
                         "several channels are only accounted by `netsim budget`")
    gilbert = None
    if r.loss == "gilbert_elliott":
        gilbert = GilbertElliott(r.loss_p_good_bad, r.loss_p_bad_good)
    elif r.loss == "bernoulli" and r.loss_p > 0:
        # Independent loss p is the Gilbert-Elliott chain with p(g->b) = p, p(b->g) = 1 - p:
        # each frame is in the bad (lost) state with probability p, independently.
        gilbert = GilbertElliott(r.loss_p, 1.0 - r.loss_p) if r.loss_p < 1 else \
            GilbertElliott(1.0, 0.0)
    period_us = int(round(1e6 / cfg.swarm.rate_hz))
    return EngineConfig(
        radio=r.profile,
        mac=MacConfig(kind=r.mac_kind),
        loss=propagation_model(r),
        capture_db=r.capture_db if r.capture == "sinr" else None,
        sensitivity_dbm=r.sensitivity_dbm,
        gilbert=gilbert,
        schedule=_schedule(cfg, n),
        timing=RobotTiming(period_us=period_us, jitter_us=min(200, period_us - 1)),
        seed=cfg.run.seed,
    )


def run_simulation(cfg: SimConfig, progress: Progress | None = None,
                   sample_every_s: float = 1.0, drive: np.ndarray | None = None,
                   node_factory: NodeFactory | None = None,
                   ekf_factory: EkfFactory | None = None,
                   keep_frames: bool = False, map_at_true_pose: bool = False) -> RunResult:
    """Run one scenario to its duration and return the summary, series and traces.

    Args:
        cfg: the validated scenario.
        progress: called with (sim_s, wall_s) at every sample.
        sample_every_s: how often the observers sample the maps.
        drive: recorded commands of an earlier run of the same scenario and seed
            (`RunResult.commands`): the world applies them instead of the robots' own, so
            the trajectories (and, since every noise stream is drawn in the same order,
            the sensor noise) are identical, whatever this run's mapper or merge. This is
            how baselines are compared on identical trajectories.
        node_factory: builds each robot's node, `(cfg, robot_id, tiles_x, tiles_y) -> node`;
            default `make_node` (the scenario's stack). Studies that wrap nodes (e.g. the
            forged-robot study's authenticated or adversarial nodes) pass their own.
        ekf_factory: builds each robot's pose filter at its deployment pose, `(config,
            x_cm, y_cm, theta_rad) -> filter`; default the Q16.16 `FixedEkf`. With `drive`,
            the float reference `FloatEkf` can be run on identical trajectories and noise.
        keep_frames: keep every frame's bytes in `RunResult.frames` (for a pcap); off by
            default, it changes nothing else.
        map_at_true_pose: a measurement-only variant (the IoU study, decision 0959): every
            robot senses, maps and sends its header at its true pose (the agents' pose
            oracle, `true_pose_oracle`; its filter still runs and is what the pose meter
            reads). Robot code is unchanged. With `drive` the trajectories and the sensor
            noise are the driving run's, so the maps differ from it only by where they
            were written.

    Raises:
        UsageError: an impossible combination (e.g. robots that do not fit the arena).
    """
    wall0 = time.perf_counter()
    swarm = build_swarm(cfg, node_factory, ekf_factory)
    n = swarm.world.n
    if drive is not None and (drive.ndim != 3 or drive.shape[1:] != (n, 2)):
        raise UsageError(f"drive: recorded commands of shape {drive.shape}; this run needs "
                         f"(steps, {n}, 2): the same scenario, robots and seed")
    if map_at_true_pose:
        oracle = true_pose_oracle(swarm.world, swarm.origin_m)
        for a in swarm.agents:
            a.pose_oracle = oracle
    run = _EngineRun(cfg, swarm, sample_every_s, drive, progress, wall0)
    if keep_frames:
        run.sim.frame_log.payloads = []
    run.start()
    try:
        run.sim.run(until_us=run.duration_us + 1)
    except StopSimulation:
        pass  # run.stop_after_agreement_s: the sample that saw agreement held ended the run
    result = run.result(time.perf_counter() - wall0)
    result.frames = run.sim.frame_log.payloads
    result.pose = run.pose
    return result


def true_pose_oracle(world: World, origin_m: tuple[float, float]
                     ) -> Callable[[int], tuple[int, int, int]]:
    """Return `(robot_id) -> Q16.16 (x_cm, y_cm, theta_crad)`: the robot's true pose now.

    In the filters' frame (map cm from the arena's lower-left corner, heading wrapped into
    [-pi, pi) and in crad, as `FixedEkf.pose_q16` gives it); an observer's oracle for
    measurement-only variants, never a robot's own source.
    """
    ox, oy = origin_m

    def oracle(i: int) -> tuple[int, int, int]:
        x, y, th = world.poses_m()[i].tolist()
        th = (th + math.pi) % (2 * math.pi) - math.pi
        return (fx.from_float((x - ox) * 100), fx.from_float((y - oy) * 100),
                fx.from_float(th * CRAD_PER_RAD))

    return oracle


class _EngineRun:
    """One engine run's steps: physics (its energy: netsim.metrics.airtime), sampling, result.

    Physics and sampling stay callbacks scheduled with `call_at` (not SimPy processes): the
    order of same-time events, and so every figure, is the one recorded (decision 0808).
    """

    def __init__(self, cfg: SimConfig, swarm: Swarm, sample_every_s: float,
                 drive: np.ndarray | None, progress: Progress | None, wall0: float) -> None:
        self.cfg = cfg
        self.swarm = swarm
        self.world = swarm.world
        self.agents = swarm.agents
        self.drive = drive
        self.progress = progress
        self.wall0 = wall0
        n = swarm.world.n
        self.n = n
        tx, ty = map_tiles(swarm.arena)
        self.updates = UpdateMeter(n, tx * ty)
        # Nodes whose classified map is CLASS_LUT of their coarse view are sampled
        # incrementally from their views (decision 0876); others (a log-odds layer, wrapped
        # nodes of studies) are classified whole at every sample, as before.
        coarse_series = all(_classifies_coarse(a.node) for a in swarm.agents)
        # The meter (reader 0) and the coarse map series (reader 1) read only the tiles whose
        # view changed, from the nodes' changed sets (decision 0910).
        self.feed = ChangeFeed([a.node for a in swarm.agents], 2 if coarse_series else 1,
                               [_takes_changes(a.node) for a in swarm.agents])
        # The world is the medium's geometry provider: true positions (its version changes
        # at every physics step) and its walls for line-of-sight attenuation. The engine
        # drives each agent through a MeteredAgent: the update meter reads the node's map
        # before and after every tick (it observes; nothing flows back).
        self.sim = Simulation(engine_config(cfg, n), swarm.world,
                              [MeteredAgent(a, self.updates, i, self.feed, 0)
                               for i, a in enumerate(swarm.agents)])
        # Firmware robots receive in one C call per frame (decision 0842): MeteredAgent's
        # on_frame only passes the frame on, so skipping it per receiver changes nothing.
        batch = firmware_reception(swarm.agents, n)
        if batch is not None:
            self.sim.medium.set_batch_sink(batch, batch.stations)
        radio = profile(cfg.radio.profile)
        # Receptions are charged at the airtime of a full-budget frame (AirtimeMeter.charge).
        self.air = AirtimeMeter(n, radio.airtime_us(min(cfg.stack.budget_bytes,
                                                        radio.max_payload_bytes)))
        self.energy = self.air.energy
        self.maps = (CoarseMapSeries(n_robots=n, truth=swarm.truth, tiles_x=tx, tiles_y=ty)
                     if coarse_series else MapSeries())
        self.pose = PoseMeter()
        self.duration_us = int(round(cfg.run.duration_s * 1e6))
        #: when the run ended: duration_us, or the sample that stopped it (decision 0963)
        self.end_us = self.duration_us
        self.settle_us = (None if cfg.run.settle_s is None
                          else int(round(cfg.run.settle_s * 1e6)))
        stop_s = cfg.run.stop_after_agreement_s
        self.stop_hold_us = None if stop_s is None else int(round(stop_s * 1e6))
        self.sample_us = int(round(sample_every_s * 1e6))
        self.dt_s = PHYSICS_STEP_US / 1e6
        self.rows: list[dict[str, Any]] = []
        self.trajectory: list[np.ndarray] = []
        self.applied: list[np.ndarray] = []

    def start(self) -> None:
        """Schedule the first physics step and the first sample."""
        call_at(self.sim.env, PHYSICS_STEP_US, self.physics)
        call_at(self.sim.env, self.sample_us, self.sample)
        settle_s = self.cfg.run.settle_s
        if settle_s is not None:
            settle_us = int(round(settle_s * 1e6))
            if settle_us == 0:
                self.settle()
            else:
                call_at(self.sim.env, settle_us, self.settle)

    def settle(self, _ev: object = None) -> None:
        """Start the settle phase: every robot stops mapping, keeps driving and talking."""
        for a in self.agents:
            node = a.node
            if not hasattr(node, "observing"):
                raise UsageError(f"run.settle_s: robot {a.robot_id}'s node "
                                 f"({type(node).__name__}) has no observing switch")
            node.observing = False
        self.updates.settle(int(self.sim.env.now), [coarse_bytes(a.node) for a in self.agents])

    def physics(self, _ev: object = None) -> None:
        """Step the world by the commands (the robots' own or the recorded ones), rescan."""
        now = int(self.sim.env.now)
        drive = self.drive
        k = len(self.applied)
        if drive is not None:
            if k >= len(drive):
                raise UsageError(f"drive: {len(drive)} recorded steps; this run needs more")
            step_cmd = drive[k]
        else:
            step_cmd = self.swarm.commands.copy()
        self.applied.append(step_cmd)
        self.world.step(self.dt_s, step_cmd)
        self.swarm.scans.take()
        world = self.world
        self.air.charge(self.dt_s, [a.cycles for a in self.agents], self.sim.frame_log,
                        self.sim.medium.delivered_to, world.velocities(),
                        world.body.wheel_base_m)
        nxt = now + PHYSICS_STEP_US
        if nxt <= self.duration_us:
            call_at(self.sim.env, nxt, self.physics)

    def sample(self, _ev: object = None) -> None:
        """Sample the maps, energy, bytes on air and pose errors into one timeseries row."""
        now = int(self.sim.env.now)
        t_s = now / 1e6
        agents, maps, energy, world = self.agents, self.maps, self.energy, self.world
        ox, oy = self.swarm.origin_m
        if isinstance(maps, CoarseMapSeries):
            feed = self.feed
            maps.sample_changes(t_s, [feed.take(1, r) for r in range(len(agents))])
        else:
            maps.sample(t_s, [a.node.classify() for a in agents], self.swarm.truth)
        energy.sample(t_s)
        on_air = self.air.bytes_on_air(self.sim.frame_log)
        true = world.poses_m()
        # The filters' frame: map cm (the arena's lower-left corner is 0), heading in rad.
        pose = self.pose
        pose.sample([a.ekf for a in agents],
                    np.column_stack([(true[:, 0] - ox) * 100, (true[:, 1] - oy) * 100,
                                     true[:, 2]]))
        used_j = math.fsum(x for v in energy.charge_mas.values() for x in v.tolist()
                           ) / 1000.0 * BATTERY_V
        self.rows.append({
            "t_s": t_s, "iou": maps.iou_mean[-1], "coverage": maps.coverage_mean[-1],
            "tfrr": maps.tfrr_mean[-1], "disagreement": maps.differing_cells[-1],
            "conflicts": maps.conflict_cells[-1], "bytes_on_air": on_air,
            "energy_j": used_j, "battery_soc": _mean(energy.soc[-1].tolist()),
            "pose_error_cm": pose.pose_error_cm[-1], "nees": pose.nees[-1],
            "differing_tiles": self.updates.n_differing,
            "open_updates": self.updates.open_updates,
        })
        self.trajectory.append(world.positions_m())
        if self.progress is not None:
            self.progress(t_s, time.perf_counter() - self.wall0)
        if self._agreement_held(now):
            self.end_us = now
            raise StopSimulation(None)
        nxt = now + self.sample_us
        if nxt <= self.duration_us:
            call_at(self.sim.env, nxt, self.sample)

    def _agreement_held(self, now: int) -> bool:
        """Tell whether run.stop_after_agreement_s ends the run at this sample (decision 0963).

        Every robot's view (the update meter's, to the tick) has been identical since at least
        the hold before now, counted from the settle start, and the classified maps agree at
        this sample: in the settle phase nothing writes observations, so what agreed then has
        held for the hold and `consensus_time_s` is already reached.
        """
        hold, settle = self.stop_hold_us, self.settle_us
        if hold is None or settle is None or now < settle:
            return False
        # Read only under the rule: a run without it asks the meter nothing new.
        since = self.updates.agreed_since_us
        if since is None:
            return False
        return now - max(since, settle) >= hold and self.maps.differing_cells[-1] == 0

    def result(self, wall_s: float) -> RunResult:
        """Collect the traces and the summary once the engine has run to the end."""
        cfg, n, sim, swarm, pose = self.cfg, self.n, self.sim, self.swarm, self.pose
        packets = sim.frames_df()
        receptions = sim.receptions_df()
        ticks = sim.ticks_df()
        summary = _summary(cfg, n, wall_s, self.maps, packets, receptions, swarm.world,
                           self.agents, sim, self.end_us)
        if cfg.run.stop_after_agreement_s is not None:
            # None: agreement never held long enough, the run went to run.duration_s
            summary["stopped_at_s"] = (self.end_us / 1e6 if self.end_us < self.duration_us
                                       else None)
        errs = pose.pose_error_cm
        summary["pose_error_cm"] = errs[-1] if errs else None
        summary["pose_error_cm_mean"] = _mean(errs) if errs else None
        nees_series = [v for v in pose.nees if not math.isnan(v)]
        summary["nees_mean"] = _mean(nees_series) if nees_series else None
        # NaN (nothing masked / no return hit a robot) becomes None: the summary is JSON.
        mask = swarm.mask
        for key, value in (("mask_precision", mask.precision()),
                           ("mask_recall", mask.recall())):
            summary[key] = None if math.isnan(value) else round(value, 4)
        graph = _contact_graph(n, packets, receptions)
        extra, updates = self.updates.finish(packets, receptions, self.end_us,
                                             cfg.stack.budget_bytes)
        summary.update(extra)
        return RunResult(summary, pd.DataFrame(self.rows), packets, receptions, ticks,
                         swarm.arena, swarm.truth, [a.node.classify() for a in self.agents],
                         graph,
                         np.array(self.trajectory) if self.trajectory else np.zeros((0, n, 2)),
                         np.array(self.applied) if self.applied else np.zeros((0, n, 2)),
                         updates)


def _classifies_coarse(node: Any) -> bool:
    """Tell whether `node.classify()` is CLASS_LUT of `coarse_bytes(node)` (exact classes)."""
    t = type(node)
    return t is FirmwareNode or (t is Node and node.logodds is None)


def _takes_changes(node: Any) -> bool:
    """Tell whether `node`'s changed set covers its whole coarse view (decision 0910)."""
    t = type(node)
    return t is FirmwareNode or t is Node


def _mean(values: list[float]) -> float:
    # math.fsum is correctly rounded: the same mean on every CPU and CPython, in any order.
    return math.fsum(values) / len(values)


def _contact_graph(n: int, packets: pd.DataFrame, receptions: pd.DataFrame) -> nx.Graph:
    g = nx.Graph()
    g.add_nodes_from(range(n))
    if len(receptions) == 0:
        return g
    ok = receptions[receptions["outcome"] == "delivered"].merge(
        packets[["frame_id", "sender"]], on="frame_id")
    pairs = np.sort(ok[["sender", "receiver"]].to_numpy(), axis=1)
    if len(pairs):
        uniq, counts = np.unique(pairs, axis=0, return_counts=True)
        for (a, b), c in zip(uniq.tolist(), counts.tolist(), strict=True):
            if a != b:
                g.add_edge(int(a), int(b), weight=int(c))
    return g


def measured_b_s(n: int, packets: pd.DataFrame, receptions: pd.DataFrame, step_us: int,
                 horizon_us: int) -> float | None:
    """Measured B in seconds from the delivered frames (None if never B-connected)."""
    if n <= 1:
        return 0.0
    steps = conn.contact_steps(packets, receptions, n, step_us, horizon_us)
    union = [e for st in steps for e in st]
    if conn.partition_count(n, union) > 1:
        return None  # the union of every contact is not connected: no window is
    b = conn.measured_b(n, steps)
    return None if b is None else b * step_us / 1e6


def consensus_summary(maps: MapSeries, settle_s: float | None) -> dict[str, Any]:
    """Consensus time (docs/metrics.md), from the settle phase's start when there is one.

    `consensus_at_s` is the sample time from which disagreement stays 0; `consensus_time_s`
    the same measured from `run.settle_s` (0 when the maps already agreed then). A run that
    never reaches it gives None and says why in `consensus_reason`.
    """
    at = maps.consensus_time_s()
    out: dict[str, Any] = {"settle_s": settle_s, "consensus_at_s": at}
    ref = settle_s or 0.0
    out["consensus_time_s"] = None if at is None else max(0.0, at - ref)
    if at is None:
        if not maps.differing_cells:
            out["consensus_reason"] = "no map sample was taken"
        else:
            out["consensus_reason"] = (f"never: {maps.differing_cells[-1]} cells still differ "
                                       f"between robots at the last sample "
                                       f"({maps.times_s[-1]:g} s)")
    return out


def _summary(cfg: SimConfig, n: int, wall_s: float, maps: MapSeries, packets: pd.DataFrame,
             receptions: pd.DataFrame, world: World, agents: list[Any],
             sim: Simulation, end_us: int) -> dict[str, Any]:
    sent = packets[packets["start_us"] >= 0]
    sizes = sent["bytes"].to_numpy()
    delivered = int((receptions["outcome"] == "delivered").sum()) if len(receptions) else 0
    collided = int((receptions["outcome"] == "collided").sum()) if len(receptions) else 0
    # the simulated time the run covered: run.duration_s, or where its stop rule ended it
    duration_s = cfg.run.duration_s if end_us == round(cfg.run.duration_s * 1e6) else end_us / 1e6
    period_us = int(round(1e6 / cfg.swarm.rate_hz))
    rejected: dict[str, int] = {}
    for a in agents:
        for k, v in sorted(getattr(a.node, "rejected", {}).items()):
            rejected[k] = rejected.get(k, 0) + int(v)

    def last(xs: list[float]) -> float | None:
        return float(xs[-1]) if xs else None

    return {
        "scenario": cfg.name,
        "robots": n,
        "seed": cfg.run.seed,
        # which code produced these figures (decision 0800); not part of the run's identity
        "netsim_version": __version__,
        "stack": cfg.stack.impl,
        "mapper": cfg.stack.mapper,
        "merge": cfg.stack.merge,
        "sim_s": duration_s,
        "wall_s": round(wall_s, 3),
        "real_time_factor": round(duration_s / wall_s, 3) if wall_s > 0 else None,
        "iou": last(maps.iou_mean),
        "tfrr": last(maps.tfrr_mean),
        "coverage": last(maps.coverage_mean),
        "coverage_union": last(maps.coverage_union),
        "disagreement_final": int(maps.differing_cells[-1]) if maps.differing_cells else None,
        **consensus_summary(maps, cfg.run.settle_s),
        "packet_bytes_p50": float(np.percentile(sizes, 50)) if len(sizes) else None,
        "packet_bytes_p95": float(np.percentile(sizes, 95)) if len(sizes) else None,
        "packet_bytes_max": int(sizes.max()) if len(sizes) else None,
        "packets_sent": int(len(sent)),
        "packets_delivered": delivered,
        "collisions": collided,
        "queue_drops": int((packets["status"] == "queue_drop").sum()),
        "robot_collisions_per_hour": collisions_per_robot_hour(world.collision_counts,
                                                                duration_s),
        "tick_overruns": int(sum(t.overruns for t in sim.tasks)),  # int sum
        "frames_rejected": rejected,
        "measured_B_s": measured_b_s(n, packets, receptions, period_us, end_us),
    }
