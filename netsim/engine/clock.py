"""Robot tasks and time: each robot runs its own 20 Hz task on its own drifting clock.

Time is a SimPy environment counting integer microseconds.

The agent protocol (what the world plugs in for each robot; the engine never looks inside
the frames):

    class Agent(Protocol):
        def on_tick(self, now_us: int) -> list[bytes]: ...      # frames to broadcast
        def on_frame(self, frame: bytes, now_us: int, rssi_dbm: float) -> None: ...

Tick k of robot i is nominally at phase_i + round(k * period_us * (1 + drift_ppm_i * 1e-6))
(computed from k each time, so rounding never accumulates), plus a per-tick wake-up jitter
uniform in [0, jitter_us] (a task wakes late, never early). `on_tick(start_us)` runs at the
tick start; the tick then takes `ComputeCost.tick_us(frames received since the last tick)`
of CPU time, after which its frames go to the MAC. A tick whose compute time exceeds the
period is an overrun; the next tick then starts when this one ends (it slips), as a FreeRTOS
`vTaskDelayUntil` task catches up with back-to-back runs.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import InitVar, dataclass, field
from typing import Protocol

import numpy as np
import simpy

from netsim.engine import draws
from netsim.engine.events import timers
from netsim.engine.trace import TickLog
from netsim.errors import Limit, check_limits


class Agent(Protocol):
    """A robot's protocol stack as the engine drives it."""

    def on_tick(self, now_us: int) -> list[bytes]:
        """Run one 20 Hz tick; return the frames to broadcast."""
        ...

    def on_frame(self, frame: bytes, now_us: int, rssi_dbm: float) -> None:
        """Handle a frame decoded by this robot's radio."""
        ...


@dataclass(frozen=True, slots=True)
class ComputeCost:
    """CPU time of one tick, per pipeline stage, in microseconds.

    ATOP, PDE and SCC come from the C firmware core's measured instruction counts
    (`benchmarks/bench_firmware.py`, callgrind, one tick of 16 beams, one encode, two merged
    frames: ATOP 75,375, PDE 24,255, SCC 18,857 = 9,429 per frame), turned into time at
    240 MHz with one instruction per cycle (the ESP32-S3's LX7 is single-issue; x86-64
    instruction counts stand in for Xtensa ones, so treat these as +-50 %). BA-EKF and TFC
    are not in the firmware yet: their defaults stay order-of-magnitude PLACEHOLDERS; see
    docs/decisions/0205-performance-design.md.
    """

    atop_us: int = 314  # 75,375 instructions / 240 MHz
    ekf_us: int = 600  # placeholder
    pde_us: int = 101  # 24,255 instructions / 240 MHz
    scc_us: int = 0  # all of SCC's measured cost is per frame
    scc_per_frame_us: int = 39  # 9,429 instructions / 240 MHz
    tfc_us: int = 300  # placeholder

    def __post_init__(self) -> None:
        check_limits(self, (Limit(("atop_us", "ekf_us", "pde_us", "scc_us", "scc_per_frame_us",
                                   "tfc_us"), 0, 10_000_000, integer=True),), "compute.")

    def tick_us(self, frames_received: int) -> int:
        """Compute time of a tick that merges `frames_received` frames."""
        return (
            self.atop_us
            + self.ekf_us
            + self.pde_us
            + self.scc_us
            + self.scc_per_frame_us * frames_received
            + self.tfc_us
        )


@dataclass(frozen=True, slots=True)
class RobotTiming:
    """Tick period, clock drift and jitter, and the compute model.

    Attributes:
        period_us: nominal tick period (50 ms = 20 Hz).
        drift_ppm_max: each robot's drift is uniform in [-max, +max] ppm.
        jitter_us: per-tick wake-up jitter, uniform in [0, jitter_us].
        compute: per-stage compute cost.
    """

    period_us: int = 50_000
    drift_ppm_max: float = 20.0
    jitter_us: int = 200
    compute: ComputeCost = field(default_factory=ComputeCost)

    def __post_init__(self) -> None:
        # jitter_us's bound depends on period_us, which is checked first.
        check_limits(self, (Limit(("period_us",), 1_000, 10_000_000, integer=True),
                            Limit(("drift_ppm_max",), 0.0, 1000.0)))
        check_limits(self, (Limit(("jitter_us",), 0, self.period_us - 1, integer=True),))


@dataclass(eq=False, repr=False)
class RobotTask:
    """One robot's periodic task (a chain of SimPy timeouts; no generator per robot).

    Constructed as ``RobotTask(robot, agent, timing, rng, env, send, log)``: the dataclass
    stores the parameters (all but `rng`, which only seeds the task); `__post_init__` draws
    the phase and drift and schedules the first tick.

    Args:
        robot: station id.
        agent: the robot's agent.
        timing: the timing model.
        rng: the robot's own stream (phase, drift, jitter).
        env: the SimPy environment.
        send: callback(robot, frame, now_us) that hands a frame to the robot's MAC.
        log: tick records.
    """

    robot: int
    agent: Agent
    timing: RobotTiming
    rng: InitVar[np.random.Generator]
    env: simpy.Environment
    send: Callable[[int, bytes, int], None]
    log: TickLog

    def __post_init__(self, rng: np.random.Generator) -> None:
        timing = self.timing
        self.phase_us = int(rng.integers(timing.period_us))
        self.drift_ppm = draws.uniform_one(rng, -timing.drift_ppm_max, timing.drift_ppm_max)
        self._rng = rng
        self._jitter: list[int] = []
        self._jpos = 0
        self._scale = timing.period_us * (1.0 + self.drift_ppm * 1e-6)
        self._base_cost_us = timing.compute.tick_us(0)
        self._per_frame_us = timing.compute.scc_per_frame_us
        self.tick_index = 0
        self.rx_since_tick = 0
        self.overruns = 0
        # Set by the Simulation: the medium's per-station delivery counters (SCC cost model).
        self.delivered: list[int] | None = None
        self._delivered_seen = 0
        self._timer = timers(self.env).at
        self._schedule(self._wake_time(0, 0))

    def _jit(self) -> int:
        if self.timing.jitter_us == 0:
            return 0
        if self._jpos >= len(self._jitter):
            self._jitter = self._rng.integers(0, self.timing.jitter_us + 1, 256).tolist()
            self._jpos = 0
        self._jpos += 1
        return self._jitter[self._jpos - 1]

    def nominal_us(self, k: int) -> int:
        """Return the true time of tick k's nominal start on this robot's drifting clock."""
        return self.phase_us + round(k * self._scale)

    def _wake_time(self, k: int, not_before_us: int) -> int:
        self._nominal = self.nominal_us(k) + self._jit()
        return max(self._nominal, not_before_us)

    def _schedule(self, t_us: int) -> None:
        self._timer(t_us, self._tick)

    def _tick(self, ev: simpy.Event) -> None:
        now = int(self.env._now)
        frames = self.agent.on_tick(now)
        if self.delivered is not None:
            total = int(self.delivered[self.robot])
            self.rx_since_tick = total - self._delivered_seen
            self._delivered_seen = total
        compute = self._base_cost_us + self._per_frame_us * self.rx_since_tick
        overrun = compute > self.timing.period_us
        if overrun:
            self.overruns += 1
        self.log.add(
            self.robot, self.tick_index, now, self._nominal, compute, overrun, now - self._nominal
        )
        if frames:
            if compute == 0:
                for f in frames:
                    self.send(self.robot, f, now)
            else:
                self._timer(now + compute, self._computed, frames)
        self.tick_index += 1
        self._schedule(self._wake_time(self.tick_index, now + compute))

    def _computed(self, ev: simpy.Event) -> None:
        now = int(self.env.now)
        frames: list[bytes] = ev._value
        for f in frames:
            self.send(self.robot, f, now)
