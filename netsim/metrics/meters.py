"""Counters fed by the simulation loop: traffic, neighbour masking, pose, collisions, energy.

These observe; they never feed anything back to a robot. Definitions are in docs/metrics.md.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from netsim_protocol import detmath
from netsim_protocol.ekf import CRAD_PER_RAD, nees
from netsim_protocol.errors import LocalProtocolError

from netsim.engine.radio import profile
from netsim.errors import Limit, UsageError, check_limits


@dataclass
class TrafficMeter:
    """Bytes and frames sent and heard, per robot.

    Attributes:
        n_robots: robots in the run.
    """

    n_robots: int
    tx_frames: np.ndarray = field(init=False)
    tx_bytes: np.ndarray = field(init=False)
    rx_frames: np.ndarray = field(init=False)
    rx_bytes: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        if self.n_robots < 1:
            raise UsageError(f"n_robots = {self.n_robots}; allowed: >= 1")
        self.tx_frames = np.zeros(self.n_robots, dtype=np.int64)
        self.tx_bytes = np.zeros(self.n_robots, dtype=np.int64)
        self.rx_frames = np.zeros(self.n_robots, dtype=np.int64)
        self.rx_bytes = np.zeros(self.n_robots, dtype=np.int64)

    def sent(self, robot: int, n_bytes: int) -> None:
        """Count one frame of n_bytes broadcast by robot."""
        self.tx_frames[robot] += 1
        self.tx_bytes[robot] += n_bytes

    def heard(self, robot: int, n_bytes: int) -> None:
        """Count one frame of n_bytes delivered to robot."""
        self.rx_frames[robot] += 1
        self.rx_bytes[robot] += n_bytes

    def bytes_per_packet(self) -> float:
        """Return the mean frame size over every frame sent (bytes)."""
        frames = int(self.tx_frames.sum())
        return float(self.tx_bytes.sum()) / frames if frames else 0.0

    def bytes_per_s_per_robot(self, duration_s: float) -> float:
        """Return the mean over robots of bytes sent per second."""
        if duration_s <= 0:
            raise UsageError(f"duration_s = {duration_s}; allowed: > 0")
        return int(self.tx_bytes.sum()) / self.n_robots / duration_s


class MaskMeter:
    """Precision and recall of neighbour masking against the simulator's truth.

    A positive is a measured return that truly came from another robot's body; a
    prediction is a return the robot masked. Scans may come one at a time (`add`) or through
    a `MaskBatch`, whose pending rows every read of a count takes in first.
    """

    __slots__ = ("_tp", "_fp", "_fn", "_batches")

    def __init__(self, true_pos: int = 0, false_pos: int = 0, false_neg: int = 0) -> None:
        self._tp = true_pos
        self._fp = false_pos
        self._fn = false_neg
        self._batches: list[MaskBatch] = []

    def __repr__(self) -> str:
        return (f"MaskMeter(true_pos={self.true_pos}, false_pos={self.false_pos}, "
                f"false_neg={self.false_neg})")

    def add(self, masked: np.ndarray, measured_hit: np.ndarray, hit_robot: np.ndarray) -> None:
        """Add scans: per beam the mask, whether it returned, and the robot it hit (-1).

        One scan (B,) or several rows of them (K, B): the counts are sums over beams.
        """
        on_robot = measured_hit & (hit_robot >= 0)
        masked = masked & measured_hit
        self._tp += int(np.count_nonzero(masked & on_robot))
        self._fp += int(np.count_nonzero(masked & ~on_robot))
        self._fn += int(np.count_nonzero(~masked & on_robot))

    def flush(self) -> None:
        """Count what every attached `MaskBatch` holds."""
        for batch in self._batches:
            batch.flush()

    @property
    def true_pos(self) -> int:
        """Masked returns that came from another robot."""
        self.flush()
        return self._tp

    @property
    def false_pos(self) -> int:
        """Masked returns that came from a wall."""
        self.flush()
        return self._fp

    @property
    def false_neg(self) -> int:
        """Returns from another robot that were not masked."""
        self.flush()
        return self._fn

    def precision(self) -> float:
        """Return TP / (TP + FP), NaN when nothing was masked."""
        n = self.true_pos + self.false_pos
        return self.true_pos / n if n else math.nan

    def recall(self) -> float:
        """Return TP / (TP + FN), NaN when no return hit a robot."""
        n = self.true_pos + self.false_neg
        return self.true_pos / n if n else math.nan


class MaskBatch:
    """The robots' per-tick masks of one scan, counted into a `MaskMeter` in one pass.

    The observer hook `(robot, masked, hits)` of the agents, for a run whose agents all read
    their IR from one swarm-wide scan: `hits_of()` is that scan's (N, B) hits and `who_of()`
    its (N, B) true hit robot (-1: a wall or nothing), both replaced by new arrays with every
    scan. A tick stores only its mask row (`rows[slot(robot)]`: the firmware agent copies the
    C robot's bytes there); the rows are counted against the scan they were taken with when
    the scan changes, when the rows are full, or when the meter is read. The counts are sums,
    so they equal `MaskMeter.add` per tick (tests/netsim/metrics/test_mask_batch.py;
    decision 0994).

    Args:
        meter: where the counts go.
        beams: beams per scan (the rows' width).
        hits_of: the current scan's hits, (N, B) bool.
        who_of: the current scan's true hit robot, (N, B) int.
        capacity: mask rows held before they are counted.
    """

    __slots__ = ("meter", "rows", "_ids", "_k", "_hits_of", "_who_of", "_hits", "_who")

    def __init__(self, meter: MaskMeter, beams: int, hits_of: Callable[[], np.ndarray],
                 who_of: Callable[[], np.ndarray], capacity: int = 256) -> None:
        if beams < 1 or capacity < 1:
            raise UsageError(f"MaskBatch: beams = {beams}, capacity = {capacity}; "
                             "allowed: >= 1 each")
        self.meter = meter
        self.rows = np.zeros((capacity, beams), dtype=np.uint8)
        self._ids = np.zeros(capacity, dtype=np.int64)
        self._k = 0
        self._hits_of = hits_of
        self._who_of = who_of
        self._hits: np.ndarray | None = None
        self._who: np.ndarray | None = None
        meter._batches.append(self)

    def slot(self, robot: int) -> int:
        """Reserve the row for robot's mask of this tick and return its index in `rows`."""
        hits = self._hits_of()
        k = self._k
        if hits is not self._hits or k == self._ids.shape[0]:
            self.flush()
            self._hits = hits
            self._who = self._who_of()
            k = 0
        self._ids[k] = robot
        self._k = k + 1
        return k

    def __call__(self, robot: int, masked: np.ndarray, hits: np.ndarray) -> None:
        """Hold one tick's mask (the agents' `on_masked` hook; `hits` is `hits_of()[robot]`)."""
        self.rows[self.slot(robot)] = masked

    def flush(self) -> None:
        """Count the held rows against their scan."""
        k = self._k
        if k == 0:
            return
        self._k = 0
        assert self._hits is not None and self._who is not None  # set with the first row
        ids = self._ids[:k]
        self.meter.add(self.rows[:k] != 0, self._hits[ids], self._who[ids])


@dataclass
class PoseMeter:
    """Pose error and NEES of the robots' filters against the world's truth, per sample.

    `pose_error_cm[k]` is the mean over robots of |estimated - true| position at sample k,
    `nees[k]` the mean over robots of e^T P^-1 e with e in the filter's units (cm, cm,
    crad) and P its own covariance (NaN when no robot's P was positive definite).
    """

    pose_error_cm: list[float] = field(default_factory=list)
    nees: list[float] = field(default_factory=list)
    #: per sample, one value per robot (for the consistency tests of
    #: benchmarks/bench_ekf_consistency.py): NEES (NaN: P not positive definite), the
    #: squared pose error (cm^2, crad^2), and the filter's NIS sum and accepted updates so far
    nees_robots: list[list[float]] = field(default_factory=list)
    error_robots: list[list[tuple[float, float, float]]] = field(default_factory=list)
    nis_robots: list[list[tuple[float, int]]] = field(default_factory=list)

    def sample(self, filters: Sequence[Any], true_map_cm_rad: np.ndarray) -> None:
        """Add one sample: each filter's `pose()`/`covariance()` against (N, 3) true poses."""
        errs, vals = [], []
        per: list[float] = []
        err3: list[tuple[float, float, float]] = []
        nis: list[tuple[float, int]] = []
        for f, (tx, ty, tth) in zip(filters, true_map_cm_rad.tolist(), strict=True):
            x, y, th = f.pose()
            wrapped = (th - tth + math.pi) % (2 * math.pi) - math.pi
            e = (x - tx, y - ty, wrapped * CRAD_PER_RAD)
            errs.append(detmath.hypot(e[0], e[1]))
            err3.append(e)
            # (NaN, 0) for a filter that does not count its NIS (a study's own filter)
            nis.append((f.nis_sum(), int(f.updates_applied)) if hasattr(f, "nis_sum")
                       else (math.nan, 0))
            try:
                vals.append(nees(e, f.covariance()))
                per.append(vals[-1])
            except LocalProtocolError:  # a saturated P is not positive definite: no figure
                per.append(math.nan)
        self.nees_robots.append(per)
        self.error_robots.append(err3)
        self.nis_robots.append(nis)
        # Means as math.fsum / n: correctly rounded, so the same on every CPU and CPython.
        self.pose_error_cm.append(math.fsum(errs) / len(errs) if errs else math.nan)
        self.nees.append(math.fsum(vals) / len(vals) if vals else math.nan)


def collisions_per_robot_hour(collision_counts: np.ndarray, duration_s: float) -> float:
    """Return collision onsets per robot per hour of simulated time."""
    if duration_s <= 0:
        raise UsageError(f"duration_s = {duration_s}; allowed: > 0")
    n = len(collision_counts)
    return int(np.sum(collision_counts, dtype=np.int64)) / (n * duration_s / 3600.0)


def espnow_airtime_us(payload_bytes: int) -> float:
    """Return the on-air time of one ESP-NOW v1 frame, from the engine's radio profile.

    One formula for the whole project: `netsim.engine.radio` (802.11b long preamble 192 us,
    43 B of vendor-action-frame overhead, 1 Mbps).
    """
    return float(profile("espnow-v1").airtime_us(payload_bytes))


@dataclass(frozen=True, slots=True)
class EnergyConfig:
    """Currents and battery of the energy model, from named datasheets (decision 0922).

    The table of sources is docs/metrics.md, "Energy currents and their sources" (a test
    holds these defaults equal to it). ESP32-S3: Espressif, ESP32-S3 Series Datasheet v2.2,
    Table 5-9 (Modem-sleep, 240 MHz, Typ at 3.3 V, all peripheral clocks disabled) for the
    CPU, Table 5-7 (Wi-Fi active mode: TX 802.11b 1 Mbps at 21 dBm 340 mA peak, RX HT20
    88 mA, both rated with the CPU idle) for the radio. The meter adds the CPU's and the
    radio's currents, and the datasheet's radio figures already hold the idle CPU, so the
    radio's defaults are the table's figure minus the idle CPU (340 - 32.9, 88 - 32.9): the
    chip then draws exactly the table's current while it sends or receives. The datasheet
    gives no separate listening figure; an ESP-NOW receiver keeps its receive chain on, so
    listening draws the RX current. Motors: two Pololu Micro Metal Gearmotors LP 6V 100:1
    (item 992; Pololu, Micro Metal Gearmotors datasheet Rev 2.0, performance table: no load
    130 RPM and 0.02 A, stall 0.36 A at 6 V): a 50 mm robot's rolling load is well under 1 %
    of the stall torque, so each motor draws about its no-load current at full drive, and
    with PWM speed control the battery current scales with the duty (the speed). Battery:
    a 3.7 V LiPo of ``battery_mah`` (an assumption: no part named by the paper).

    Attributes:
        cpu_active_ma: CPU computing (one core running, the other idle).
        cpu_idle_ma: CPU waiting between tasks (both cores in WAITI).
        tx_ma: radio transmitting, on top of the idle CPU.
        rx_ma: radio receiving a frame, on top of the idle CPU.
        listen_ma: radio listening, no frame, on top of the idle CPU.
        motor_ma_at_vmax: both motors at top speed.
        v_max_m_s: the speed motor_ma_at_vmax refers to.
        battery_mah: capacity.
        clock_hz: CPU clock (turns cycles into active time).
    """

    cpu_active_ma: float = 51.2
    cpu_idle_ma: float = 32.9
    tx_ma: float = 307.1
    rx_ma: float = 55.1
    listen_ma: float = 55.1
    motor_ma_at_vmax: float = 40.0
    v_max_m_s: float = 0.1
    battery_mah: float = 500.0
    clock_hz: float = 240e6

    # The currents in mA; the speed, capacity and clock only need to be positive.
    LIMITS: ClassVar[tuple[Limit, ...]] = (
        Limit(("cpu_active_ma", "cpu_idle_ma", "tx_ma", "rx_ma", "listen_ma",
               "motor_ma_at_vmax"), 0, 5000),
        Limit(("v_max_m_s", "battery_mah", "clock_hz"), 0, math.inf, lo_open=True),
    )

    def __post_init__(self) -> None:
        check_limits(self, self.LIMITS, "energy.")


@dataclass
class EnergyMeter:
    """Per-robot charge drawn, by component, and the battery state of charge over time."""

    n_robots: int
    config: EnergyConfig = field(default_factory=EnergyConfig)
    charge_mas: dict[str, np.ndarray] = field(init=False)
    times_s: list[float] = field(default_factory=list)
    soc: list[np.ndarray] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.charge_mas = {k: np.zeros(self.n_robots) for k in ("cpu", "tx", "rx", "motor")}

    def tick(self, dt_s: float, cpu_cycles: np.ndarray, tx_airtime_us: np.ndarray,
             rx_airtime_us: np.ndarray, wheel_speed_m_s: np.ndarray) -> None:
        """Account one tick per robot: CPU cycles, radio airtimes and mean |wheel speed|."""
        c = self.config
        active_s = np.minimum(cpu_cycles / c.clock_hz, dt_s)
        self.charge_mas["cpu"] += active_s * c.cpu_active_ma + (dt_s - active_s) * c.cpu_idle_ma
        tx_s = np.minimum(tx_airtime_us * 1e-6, dt_s)
        rx_s = np.minimum(rx_airtime_us * 1e-6, dt_s - tx_s)
        listen_s = dt_s - tx_s - rx_s
        self.charge_mas["tx"] += tx_s * c.tx_ma
        self.charge_mas["rx"] += rx_s * c.rx_ma + listen_s * c.listen_ma
        self.charge_mas["motor"] += (np.abs(wheel_speed_m_s) / c.v_max_m_s
                                     * c.motor_ma_at_vmax * dt_s)

    def sample(self, t_s: float) -> None:
        """Record the state of charge (0..1) of every robot at t_s."""
        q = self.charge_mas
        # Elementwise, in a fixed order (each + is one IEEE rounding per robot).
        used_mah = (q["cpu"] + q["tx"] + q["rx"] + q["motor"]) / 3600.0
        self.times_s.append(float(t_s))
        self.soc.append(np.clip(1.0 - used_mah / self.config.battery_mah, 0.0, 1.0))

    def mean_current_ma(self, duration_s: float) -> dict[str, float]:
        """Return the mean current per component over the run, averaged over robots."""
        if duration_s <= 0:
            raise UsageError(f"duration_s = {duration_s}; allowed: > 0")
        return {k: math.fsum(v.tolist()) / len(v) / duration_s
                for k, v in self.charge_mas.items()}
