"""The Simulation: one frozen config, one geometry, one agent per station; traces at the end.

    sim = Simulation(EngineConfig(...), geometry, agents)   # agents[i] None = passive station
    sim.run(until_us=10_000_000)
    sim.frames_df(); sim.receptions_df(); sim.ticks_df(); sim.summary()

The world drives positions through its geometry provider (see netsim.engine.geometry) and may add
its own SimPy processes to `sim.env` (integer microseconds). Robots' agents follow the
`Agent` protocol of netsim.engine.clock; frames are opaque bytes no longer than the radio
MTU.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import simpy

from netsim.engine import rng as rngmod
from netsim.engine.clock import Agent, RobotTask, RobotTiming
from netsim.engine.connectivity import ScheduledLinks
from netsim.engine.geometry import GeometryProvider
from netsim.engine.links import GeometricLinks, LinkProvider
from netsim.engine.loss import GilbertElliott, LogDistance, UnitDisk
from netsim.engine.mac import MacConfig, StationMac, make_mac
from netsim.engine.medium import OUTCOMES, Medium
from netsim.engine.radio import profile
from netsim.engine.rng import BufferedUniform, Streams
from netsim.engine.trace import (
    ACCESS_FAIL,
    QUEUE_DROP,
    SENT,
    FrameLog,
    TickLog,
    frames_frame,
    receptions_frame,
    ticks_frame,
)
from netsim.engine.traffic import PoissonSource
from netsim.errors import UsageError


@dataclass(frozen=True, slots=True)
class EngineConfig:
    """Everything that defines a run besides the geometry and the agents.

    Attributes:
        radio: radio profile name (netsim.engine.radio.PROFILES).
        mac: MAC configuration.
        loss: `UnitDisk` or `LogDistance`.
        gilbert: optional burst loss per directed link.
        schedule: optional scripted contact schedule; overrides the geometry when set.
        capture_db: optional SINR capture threshold (dB), None = no capture; the SINR is
            against the sum of every other signal present (netsim.engine.medium).
        sensitivity_dbm: with capture, the weakest frame decodable without interference: the
            SINR's noise term is sensitivity_dbm - capture_db; None = no noise term.
        timing: robot task timing.
        seed: the run's seed.
        trace_receptions: keep per-receiver records.
    """

    radio: str = "espnow-v1"
    mac: MacConfig = field(default_factory=MacConfig)
    loss: UnitDisk | LogDistance = field(default_factory=UnitDisk)
    gilbert: GilbertElliott | None = None
    schedule: ScheduledLinks | None = None
    capture_db: float | None = None
    sensitivity_dbm: float | None = None
    timing: RobotTiming = field(default_factory=RobotTiming)
    seed: int = 0
    trace_receptions: bool = True

    def __post_init__(self) -> None:
        profile(self.radio)  # raises UsageError naming the known radios
        kinds: tuple[tuple[str, type | tuple[type, ...], str], ...] = (
            ("mac", MacConfig, "MacConfig"),
            ("loss", (UnitDisk, LogDistance), "UnitDisk or LogDistance"),
            ("timing", RobotTiming, "RobotTiming"),
            ("gilbert", (GilbertElliott, type(None)), "GilbertElliott or None"),
            ("schedule", (ScheduledLinks, type(None)), "ScheduledLinks or None"),
        )
        for name, kind, label in kinds:
            value = getattr(self, name)
            if not isinstance(value, kind):
                raise UsageError(f"EngineConfig.{name} must be {label}, got {type(value).__name__}")
        if not isinstance(self.seed, int) or self.seed < 0:
            raise UsageError(f"seed must be an integer >= 0, got {self.seed!r}")
        if self.capture_db is not None and not 0.0 <= self.capture_db <= 60.0:
            raise UsageError(f"capture_db must be in 0..60 dB, got {self.capture_db}")
        if self.sensitivity_dbm is not None and not -200.0 <= self.sensitivity_dbm <= 0.0:
            raise UsageError(
                f"sensitivity_dbm must be in -200..0 dBm, got {self.sensitivity_dbm}")


class Simulation:
    """One run of the engine.

    Args:
        config: the run's configuration.
        geometry: positions provider; its row count is the number of stations.
        agents: one entry per station, None for a passive station (it only receives).
        compiled_medium: the medium's implementation (`Medium`'s `compiled`: None, the
            compiled one when built and without capture; False, the Python reference).
        compiled_mac: the DCF's implementation (`make_mac`'s `compiled`: None, the compiled
            `CDcfMac` on the compiled medium; False, the reference `DcfMac`; decision 1004).
    """

    def __init__(
        self,
        config: EngineConfig,
        geometry: GeometryProvider,
        agents: Sequence[Agent | None],
        compiled_medium: bool | None = None,
        compiled_mac: bool | None = None,
    ) -> None:
        n = len(geometry.positions_m())
        if len(agents) != n:
            raise UsageError(f"agents: need one per station ({n}), got {len(agents)}")
        self.config = config
        self.geometry = geometry
        self.agents = list(agents)
        self.n = n
        self.env = simpy.Environment()
        self.streams = Streams(config.seed)
        self.radio = profile(config.radio)
        links: LinkProvider
        if config.schedule is not None:
            if config.schedule.n != n:
                raise UsageError(f"schedule is for {config.schedule.n} stations, geometry has {n}")
            links = config.schedule
        else:
            links = GeometricLinks(
                config.loss, geometry, self.streams.generator(rngmod.SHADOWING, 0)
            )
        self.medium = Medium(
            self.env,
            n,
            self.radio,
            links,
            self.streams,
            gilbert=config.gilbert,
            capture_db=config.capture_db,
            trace_receptions=config.trace_receptions,
            noise_dbm=None if config.capture_db is None or config.sensitivity_dbm is None
            else config.sensitivity_dbm - config.capture_db,
            compiled=compiled_medium,
        )
        self.frame_log = FrameLog()
        self.tick_log = TickLog()
        self.macs: list[StationMac] = []
        for i in range(n):
            mac = make_mac(
                i,
                config.mac,
                self.medium,
                self.frame_log,
                BufferedUniform(self.streams.generator(rngmod.MAC, i)),
                compiled=compiled_mac,
            )
            self.macs.append(mac)
            self.medium.macs[i] = mac
            self.medium.sinks[i] = self.agents[i]
        self.tasks: list[RobotTask] = []
        for i, agent in enumerate(self.agents):
            if agent is not None and hasattr(agent, "on_tick"):
                task = RobotTask(
                    i,
                    agent,
                    config.timing,
                    self.streams.generator(rngmod.ROBOT, i),
                    self.env,
                    self.send,
                    self.tick_log,
                )
                task.delivered = self.medium.delivered_to
                self.tasks.append(task)
        self.sources: list[PoissonSource] = []

    def send(self, station: int, frame: bytes, now_us: int) -> None:
        """Hand one frame to a station's MAC (raises UsageError if it exceeds the MTU)."""
        if type(frame) is not bytes:
            if not isinstance(frame, bytearray | memoryview):
                raise UsageError(
                    f"station {station}: frames must be bytes, got {type(frame).__name__}"
                )
            frame = bytes(frame)  # the medium keeps it: it must not change under us
        n = len(frame)
        fid = self.frame_log.new(station, n, now_us, self.medium.airtime_us(n), frame)
        self.macs[station].enqueue(fid, frame, now_us)

    def add_traffic(self, station: int, arrivals_us: np.ndarray, frame: bytes) -> None:
        """Make `station` enqueue `frame` at each of `arrivals_us` (integer, non-decreasing)."""
        self.medium.airtime_us(len(frame))  # validates the size against the MTU
        self.sources.append(PoissonSource(station, arrivals_us, frame, self.env, self.send))

    def run(self, until_us: int) -> None:
        """Advance the simulation to `until_us` (frames still on air stay unfinished)."""
        if until_us < self.env.now:
            raise UsageError(f"until_us must be >= now ({self.env.now}), got {until_us}")
        if until_us > self.env.now:
            self.env.run(until=until_us)

    def frames_df(self) -> pd.DataFrame:
        """One row per frame (see netsim.engine.trace)."""
        return frames_frame(self.frame_log, self.medium.frame_rx_count)

    def receptions_df(self) -> pd.DataFrame:
        """One row per (frame, receiver) (see netsim.engine.trace)."""
        return receptions_frame(*self.medium.reception_arrays())

    def ticks_df(self) -> pd.DataFrame:
        """One row per robot tick (see netsim.engine.trace)."""
        return ticks_frame(self.tick_log)

    def summary(self) -> dict[str, int]:
        """Counters: frames by status, receptions by outcome, overruns, events."""
        out = {
            "frames_sent": self.frame_log.count(SENT),
            "queue_drops": self.frame_log.count(QUEUE_DROP),
            "access_fails": self.frame_log.count(ACCESS_FAIL),
            "ticks": len(self.tick_log.rows),
            "overruns": sum(t.overruns for t in self.tasks),  # int sum
        }
        for name, c in zip(OUTCOMES, self.medium.outcome_counts, strict=True):
            out[f"rx_{name}"] = int(c)
        return out
