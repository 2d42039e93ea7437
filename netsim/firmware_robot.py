"""One robot's on-board loop run by the C firmware (`--stack firmware`).

The agent protocol of `netsim.robot.RobotAgent`, with the BA-EKF, sensing and the node tick
fused in C (firmware/src/ns_robot.c, through the cffi module `netsim._firmware`).

`FirmwareRobotAgent` reads the same sensors in the same order as `RobotAgent`, converts them
at the sensor boundary with `netsim_protocol.fixed.from_float` exactly as `FixedEkf` and the agent
do (so both stacks see identical ints), and hands them to `ns_robot_tick`: EKF step against
the robot's own C map -> sensing with neighbour masking (the neighbour table is in C) -> TFC
command (ns_tfc.c) -> ATOP/PDE node tick; received frames go to `ns_robot_on_packet` (merge,
then the accepted header into the table). Only the gyro start-up calibration
(`netsim_protocol.ekf.GyroCalibration`, float-only: a mean of the still-phase readings) stays in
Python. Same seed => the same packets, maps and trajectories as `RobotAgent` over
`netsim_protocol.node.Node` (tests/firmware/test_robot_differential.py).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from netsim_protocol import fixed as fx
from netsim_protocol.atop import Beam
from netsim_protocol.ekf import CELL_CM, CRAD_PER_RAD, EkfConfig, FixedEkf, GyroCalibration
from netsim_protocol.errors import LocalProtocolError
from netsim_protocol.records import Pose
from netsim_protocol.tfc import Tfc, TfcConfig

from netsim.firmware_node import FirmwareNode, _need_lib, ffi
from netsim.firmware_tfc import _INT_FIELDS, _REAL_FIELDS
from netsim.robot import BASE_TICK_CYCLES, MAPPER_CYCLES_PER_BEAM, read_sensors
from netsim.world.world import World

_ERR_NAMES = {0: "ok", -1: "short", -2: "crc", -5: "range", -13: "arg"}


def ekf_config_q(config: EkfConfig) -> Any:
    """Convert an EkfConfig once to the C filter's Q16.16/int config (as FixedEkf does)."""
    c = _need_lib()
    q = fx.from_float
    if config.k_max > c.NS_CFG_EKF_MAX_UPDATES:
        raise LocalProtocolError(f"EkfConfig.k_max must be <= {c.NS_CFG_EKF_MAX_UPDATES} for "
                                 f"the firmware stack, got {config.k_max}")
    cfg = ffi.new("ns_ekf_config_t *")
    cfg.odom_frac2_q = q(config.odom_frac * config.odom_frac / 2)
    cfg.odom_floor_q = q(config.odom_floor_cm2)
    cfg.gyro_var_q = q(config.gyro_var_crad2)
    cfg.range_var_q = q(config.range_var_cm2)
    cfg.max_range_q = q(config.max_range_cm)
    cfg.cell_q = q(CELL_CM)
    cfg.surface_q = q(CELL_CM * config.surface_offset_cells)
    cfg.floor_xy_q = q(CELL_CM * CELL_CM / 12)
    cfg.floor_th_q = q(config.theta_floor_crad2)
    cfg.k_max = config.k_max
    cfg.cycle_budget = config.cycle_budget
    cfg.cost.predict_cycles = config.cost.predict_cycles
    cfg.cost.march_setup_cycles = config.cost.march_setup_cycles
    cfg.cost.march_step_cycles = config.cost.march_step_cycles
    cfg.cost.update_cycles = config.cost.update_cycles
    return cfg


class FirmwareEkf:
    """Read access to the C filter inside an ns_robot_t (what observers read of FixedEkf)."""

    __slots__ = ("_e", "config")

    def __init__(self, ekf_cdata: Any, config: EkfConfig) -> None:
        self._e = ekf_cdata
        self.config = config

    @property
    def cycles_used(self) -> int:
        """Cycles charged by the cost model so far."""
        return int(self._e.cycles_used)

    @property
    def credit(self) -> int:
        """The cycle credit left."""
        return int(self._e.credit)

    @property
    def updates_applied(self) -> int:
        """Beam updates applied so far."""
        return int(self._e.updates_applied)

    @property
    def updates_rejected(self) -> int:
        """Beam updates the gate rejected so far."""
        return int(self._e.updates_rejected)

    def pose_q16(self) -> tuple[int, int, int]:
        """Return the raw Q16.16 state (x_cm, y_cm, theta_crad)."""
        e = self._e
        return int(e.x_q), int(e.y_q), int(e.th_q)

    def pose(self) -> tuple[float, float, float]:
        """Return the estimate as reals: (x_cm, y_cm, theta_rad)."""
        x, y, th = self.pose_q16()
        return fx.to_float(x), fx.to_float(y), fx.to_float(th) / CRAD_PER_RAD

    def covariance(self) -> list[list[float]]:
        """Return P as reals, in cm^2, cm*crad and crad^2."""
        return [[fx.to_float(int(self._e.p[i][j])) for j in range(3)] for i in range(3)]

    def covariance_q16(self) -> list[list[int]]:
        """Return P raw (Q16.16)."""
        return [[int(self._e.p[i][j]) for j in range(3)] for i in range(3)]


def tfc_config_c(config: TfcConfig) -> Any:
    """Convert a TfcConfig to the C controller's config (the reals stay doubles)."""
    cfg = ffi.new("ns_tfc_config_t *")
    for name in _REAL_FIELDS:
        setattr(cfg, name, float(getattr(config, name)))
    for name in _INT_FIELDS:
        setattr(cfg, name, getattr(config, name))
    return cfg


class FirmwareTfcView:
    """Read access to the C controller inside an ns_robot_t (what observers read of Tfc)."""

    __slots__ = ("_t", "config")

    def __init__(self, tfc_cdata: Any, config: TfcConfig) -> None:
        self._t = tfc_cdata
        self.config = config

    @property
    def done(self) -> bool:
        """True once exploration found no frontier left."""
        return bool(self._t.done)

    @property
    def target(self) -> tuple[int, int] | None:
        """The current frontier cell (cx, cy), or None."""
        t = self._t
        return (int(t.target_cx), int(t.target_cy)) if t.has_target else None

    @property
    def searches(self) -> int:
        """Frontier searches run so far."""
        return int(self._t.searches)


class FirmwareTableView:
    """Read access to the C neighbour table inside an ns_robot_t (NeighbourTable's reads)."""

    __slots__ = ("_table", "_out", "_n")

    def __init__(self, table_cdata: Any) -> None:
        self._table = table_cdata
        self._out = ffi.new("ns_nbr_pos_t[]", 256)
        self._n = ffi.new("size_t *")

    def positions_cm(self, now_ms: int) -> list[tuple[int, int, int]]:
        """Return (sender_id, x_cm, y_cm) of fresh entries, in id order."""
        c = _need_lib()
        if c.ns_nbr_positions(self._table, now_ms & 0xFFFFFFFF, self._out, 256,
                              self._n) != c.NS_OK:
            raise LocalProtocolError("ns_nbr_positions failed")
        out = self._out
        return [(int(out[i].id), int(out[i].x_cm), int(out[i].y_cm)) for i in range(self._n[0])]


class FirmwareRobotAgent:
    """Robot `robot_id`'s stack with EKF, sensing and node in C; the API of RobotAgent.

    Args:
        robot_id: index into the world.
        world: the ground truth the robot's sensors read.
        node: the robot's `FirmwareNode` (the C robot maps into it).
        ekf: a `FixedEkf` at the deployment pose: its config, pose and covariance are copied
            into the C filter once (then `ekf` is the C filter's read view).
        tfc: a fresh `Tfc`: its config is given to the C controller (then `tfc` is the C
            controller's read view).
        commands, beam_angles_rad, beam_angles_q, envelope_cm, on_masked, scan,
        calibration_ticks, pose_oracle: as `netsim.robot.RobotAgent`.

    Raises:
        LocalProtocolError: a node that is not a FirmwareNode, an EKF that is not a FixedEkf,
            a used controller, or a configuration the firmware does not hold (naming it).
    """

    __slots__ = ("robot_id", "world", "node", "ekf", "tfc", "table", "commands",
                 "angles", "angles_q", "max_mm", "envelope_cm", "tick", "cycles",
                 "on_masked", "scan", "calibration", "calibration_ticks", "_last_us",
                 "pose_oracle", "last_pose", "_robot", "_bufs", "_n", "_out", "_cap",
                 "_cmd", "_oracle_buf", "_out_len")

    def __init__(self, robot_id: int, world: World, node: FirmwareNode, ekf: FixedEkf,
                 tfc: Tfc, commands: np.ndarray, beam_angles_rad: list[float],
                 beam_angles_q: list[int], envelope_cm: int = 5,
                 on_masked: Callable[[int, np.ndarray, np.ndarray], None] | None = None,
                 scan: Callable[[int], tuple[np.ndarray, np.ndarray]] | None = None,
                 calibration_ticks: int = 20,
                 pose_oracle: Callable[[int], tuple[int, int, int]] | None = None) -> None:
        c = _need_lib()
        if not isinstance(node, FirmwareNode):
            raise LocalProtocolError(f"node must be a FirmwareNode, got {type(node).__name__}")
        if not isinstance(ekf, FixedEkf):
            raise LocalProtocolError(f"ekf must be a FixedEkf, got {type(ekf).__name__}")
        if not isinstance(tfc, Tfc) or tfc.searches or tfc.done or tfc.target is not None:
            raise LocalProtocolError("tfc must be a fresh netsim_protocol.tfc.Tfc")
        n = len(beam_angles_rad)
        if not 1 <= n <= c.NS_CFG_MAX_BEAMS or len(beam_angles_q) != n:
            raise LocalProtocolError(
                f"beam_angles_rad and beam_angles_q must hold the same 1..{c.NS_CFG_MAX_BEAMS} "
                f"beams, got {n} and {len(beam_angles_q)}")
        self.robot_id = robot_id
        self.world = world
        self.node = node
        self.commands = commands
        self.angles = beam_angles_rad
        self.angles_q = beam_angles_q
        self.max_mm = int(round(world.sensor.max_range_m * 1000))
        self.envelope_cm = envelope_cm
        self.tick = 0
        self.cycles = 0.0
        self.on_masked = on_masked
        self.scan = scan if scan is not None else world.scan
        self.calibration = GyroCalibration()
        self.calibration_ticks = calibration_ticks
        self._last_us: int | None = None
        self.pose_oracle = pose_oracle
        self.last_pose: Pose | None = None
        rcfg = ffi.new("ns_robot_config_t *")
        rcfg.n_beams = n
        for k in range(n):
            # FixedEkf converts each beam angle per march as const(angle * 100): once here.
            rcfg.ekf_angles_crad_q[k] = fx.from_float(beam_angles_rad[k] * CRAD_PER_RAD)
            rcfg.sense_angles_crad_q[k] = beam_angles_q[k]
            rcfg.tfc_angles_rad[k] = float(beam_angles_rad[k])
        rcfg.max_range_mm = self.max_mm
        rcfg.envelope_cm = envelope_cm
        rcfg.calibration_ticks = calibration_ticks
        rcfg.nbr_max_age_ms = 2000  # NeighbourTable's default, as RobotAgent builds it
        self._robot = ffi.new("ns_robot_t *")
        p = ekf.P
        if any(p[i][j] != 0 for i in range(3) for j in range(3) if i != j) or p[0][0] != p[1][1]:
            raise LocalProtocolError("ekf must be freshly constructed (diagonal P, equal x/y "
                                     "variances) to be copied into the firmware filter")
        err = c.ns_robot_init(self._robot, rcfg, ekf_config_q(ekf.config),
                              tfc_config_c(tfc.config), node._node, ekf.x, ekf.y, ekf.th,
                              p[0][0], p[2][2])
        if err != c.NS_OK:
            raise LocalProtocolError(f"ns_robot_init rejected the configuration (error {err})")
        self.ekf = FirmwareEkf(self._robot.ekf, ekf.config)
        self.tfc = FirmwareTfcView(self._robot.tfc, tfc.config)
        self.table = FirmwareTableView(ffi.addressof(self._robot.table))
        self._n = n
        self._bufs = (ffi.new("int32_t[]", n), ffi.new("int32_t[]", n), ffi.new("double[]", n),
                      ffi.new("uint8_t[]", n))
        self._cap = node.config.budget_bytes
        self._out = ffi.new("uint8_t[]", self._cap)
        self._out_len = ffi.new("size_t *")
        self._cmd = ffi.new("double[2]")
        self._oracle_buf = ffi.new("int32_t[3]")

    @property
    def last_beams(self) -> tuple[Beam, ...]:
        """The beams the last tick mapped (read from the C robot)."""
        r = self._robot
        return tuple(Beam(b.x0, b.y0, b.x1, b.y1, bool(b.hit))
                     for b in (r.beams[k] for k in range(r.n_beams_out)))

    def on_tick(self, now_us: int) -> list[bytes]:
        """Sense, estimate, map, encode (in C) and plan; return the frame(s) to broadcast."""
        c = _need_lib()
        i = self.robot_id
        now_ms = now_us // 1000
        dl, dr, gyro, _calibrating, _ranges, hits, ranges_l, hits_l = read_sensors(self, now_us)
        n = self._n
        if len(ranges_l) != n or len(hits_l) != n:
            raise LocalProtocolError(f"scan returned {len(ranges_l)} ranges and {len(hits_l)} "
                                     f"hits for {n} beams")
        q = fx.from_float
        r_cm, r_mm, r_m, h8 = self._bufs
        r_cm[0:n] = [q(r * 100) for r in ranges_l]
        r_mm[0:n] = [min(self.max_mm, int(round(r * 1000))) for r in ranges_l]
        r_m[0:n] = ranges_l
        h8[0:n] = [1 if h else 0 for h in hits_l]
        oracle = ffi.NULL
        if self.pose_oracle is not None:
            self._oracle_buf[0:3] = list(self.pose_oracle(i))
            oracle = self._oracle_buf
        before = self.ekf.cycles_used
        robot = self._robot
        cmd = self._cmd
        err = c.ns_robot_tick(robot, now_ms & 0xFFFFFFFF, q(dl * 100), q(dr * 100),
                              q(gyro * CRAD_PER_RAD), r_cm, r_mm, r_m, h8, oracle, self._out,
                              self._cap, self._out_len, cmd, cmd + 1)
        if err != c.NS_OK:
            raise LocalProtocolError(f"ns_robot_tick failed: error {err} "
                                     f"({_ERR_NAMES.get(err, 'see ns_err_t')})")
        if self.on_masked is not None:
            masked = np.frombuffer(ffi.buffer(robot.masked, n), dtype=np.uint8).astype(bool)
            self.on_masked(i, masked, hits)
        hp = robot.header_pose
        self.last_pose = Pose(hp.x_cm, hp.y_cm, hp.heading)
        frames = [bytes(ffi.buffer(self._out, self._out_len[0]))]
        self.commands[i] = (cmd[0], cmd[1])  # (0, 0) in C while calibrating
        self.cycles += (self.ekf.cycles_used - before
                        + MAPPER_CYCLES_PER_BEAM * int(robot.n_beams_out) + BASE_TICK_CYCLES)
        self.tick += 1
        return frames

    def on_frame(self, frame: bytes, now_us: int, rssi_dbm: float) -> None:
        """Merge a received frame (in C) and note the sender's pose from its header."""
        c = _need_lib()
        now_ms = now_us // 1000
        data = bytes(frame)
        if c.ns_robot_on_packet(self._robot, data, len(data), now_ms & 0xFFFFFFFF) == c.NS_OK:
            self.node.frames_applied += 1  # and the C table noted the sender's header pose

def agent_class(node: Any, ekf: Any) -> Any:
    """Return the agent class for a robot of the firmware stack.

    FirmwareRobotAgent when its node is a FirmwareNode and its filter a FixedEkf, else
    RobotAgent (a study's wrapped node or the float reference filter keep the Python loop).
    """
    from netsim.robot import RobotAgent

    if isinstance(node, FirmwareNode) and type(ekf) is FixedEkf:
        return FirmwareRobotAgent
    return RobotAgent
