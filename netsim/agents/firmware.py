"""One robot's on-board loop run by the C firmware (`--stack firmware`).

The agent protocol of `netsim.agents.robot.RobotAgent`, with the BA-EKF, sensing and the node tick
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
from netsim_protocol.ekf import CRAD_PER_RAD, FixedEkf
from netsim_protocol.errors import LocalProtocolError
from netsim_protocol.records import Pose
from netsim_protocol.tfc import Tfc

from netsim.agents.boundary import BASE_TICK_CYCLES, MAPPER_CYCLES_PER_BEAM, SensorBoundary
from netsim.agents.robot import RobotAgent
from netsim.agents.scanrows import ScanRows
from netsim.cstack.binding import ffi, need_lib
from netsim.cstack.node import FirmwareNode
from netsim.cstack.reception import FirmwareReception
from netsim.cstack.robot import FirmwareEkf, FirmwareTableView, FirmwareTfcView, ekf_config_q
from netsim.cstack.tfc import tfc_config_c
from netsim.world.world import World

_ERR_NAMES = {0: "ok", -1: "short", -2: "crc", -5: "range", -13: "arg"}


class FirmwareRobotAgent(SensorBoundary):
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
        calibration_ticks, pose_oracle: as `netsim.agents.robot.RobotAgent`.

    Raises:
        LocalProtocolError: a node that is not a FirmwareNode, an EKF that is not a FixedEkf,
            a used controller, or a configuration the firmware does not hold (naming it).
    """

    __slots__ = ("node", "ekf", "tfc", "table", "_robot", "_arena", "_bufs", "_n", "_out",
                 "_cap", "_cmd_local", "_cmd_keep", "_cmd_out", "_io", "_odo",
                 "_oracle_buf", "_rows", "_hits_of", "_mask_batch", "_mask_rows")

    def __init__(self, robot_id: int, world: World, node: FirmwareNode, ekf: FixedEkf,
                 tfc: Tfc, commands: np.ndarray, beam_angles_rad: list[float],
                 beam_angles_q: list[int], envelope_cm: int = 5,
                 on_masked: Callable[[int, np.ndarray, np.ndarray], None] | None = None,
                 scan: Callable[[int], tuple[np.ndarray, np.ndarray]] | None = None,
                 calibration_ticks: int = 20,
                 pose_oracle: Callable[[int], tuple[int, int, int]] | None = None) -> None:
        c = need_lib()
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
        super().__init__(robot_id, world, commands, beam_angles_rad, beam_angles_q, envelope_cm,
                         on_masked, scan, calibration_ticks, pose_oracle)
        self.node = node
        rcfg = ffi.new("ns_robot_config_t *")
        rcfg.n_beams = n
        for k in range(n):
            # FixedEkf converts each beam angle per march as const(angle * 100): once here.
            rcfg.ekf_angles_crad_q[k] = fx.from_float(beam_angles_rad[k] * CRAD_PER_RAD)
            rcfg.sense_angles_crad_q[k] = beam_angles_q[k]
            rcfg.tfc_angles_rad[k] = fx.from_float(beam_angles_rad[k])  # Q16.16, as Robot
        rcfg.max_range_mm = self.max_mm
        rcfg.envelope_cm = envelope_cm
        rcfg.calibration_ticks = calibration_ticks
        rcfg.nbr_max_age_ms = 2000  # NeighbourTable's default, as RobotAgent builds it
        self._robot = ffi.new("ns_robot_t *")
        p = ekf.P
        if any(p[i][j] != 0 for i in range(3) for j in range(3) if i != j) or p[0][0] != p[1][1]:
            raise LocalProtocolError("ekf must be freshly constructed (diagonal P, equal x/y "
                                     "variances) to be copied into the firmware filter")
        # The controller's search arrays for this robot's map only (decision 0905).
        n_bytes = c.ns_robot_arena_bytes(node.config.tiles_x, node.config.tiles_y)
        self._arena = ffi.new("uint64_t[]", max(1, n_bytes // 8))
        err = c.ns_robot_init(self._robot, rcfg, ekf_config_q(ekf.config),
                              tfc_config_c(tfc.config), node._node, self._arena, n_bytes,
                              ekf.x, ekf.y, ekf.th, p[0][0], p[2][2])
        if err != c.NS_OK:
            raise LocalProtocolError(f"ns_robot_init rejected the configuration (error {err})")
        node.attach_robot(self._robot)  # its frames_applied counts the robot's accepted frames
        self.ekf = FirmwareEkf(self._robot.ekf, ekf.config)
        self.tfc = FirmwareTfcView(self._robot.tfc, tfc.config)
        self.table = FirmwareTableView(ffi.addressof(self._robot.table))
        self._n = n
        self._bufs = (ffi.new("int32_t[]", n), ffi.new("int32_t[]", n), ffi.new("int32_t[]", n),
                      ffi.new("uint8_t[]", n))
        self._cap = node.config.budget_bytes
        self._out = ffi.new("uint8_t[]", self._cap)
        # The command straight into the shared (N, 2) float64 array when it is one (C order),
        # else through a local pair (decision 1010).
        self._cmd_local = not (isinstance(commands, np.ndarray) and commands.dtype == np.float64
                               and commands.ndim == 2 and commands.shape[1] == 2
                               and commands.flags.c_contiguous and commands.flags.writeable)
        if self._cmd_local:
            self._cmd_keep: Any = None
            self._cmd_out = ffi.new("double[2]")
        else:
            self._cmd_keep = ffi.from_buffer("double[]", commands)
            self._cmd_out = self._cmd_keep + 2 * robot_id
        self._odo = _motion_pointers(world, robot_id)
        # What the fused tick writes and reads, set once (ns_bind_tick_io_t).
        io = ffi.new("ns_bind_tick_io_t *")
        io.out, io.cap, io.cmd_out = self._out, self._cap, self._cmd_out
        if self._odo is not None:
            io.odo_acc, io.gyro_acc = self._odo[2], self._odo[3]
        io.cycles_per_beam, io.base_cycles = MAPPER_CYCLES_PER_BEAM, BASE_TICK_CYCLES
        self._io = io
        self._oracle_buf = ffi.new("int32_t[3]")
        self._rows: ScanRows | None = None
        self._hits_of: Callable[[], np.ndarray] | None = None
        # A batched observer (netsim.metrics.meters.MaskBatch: `slot(robot) -> row` into its
        # C-contiguous uint8 `rows`, one row of B per tick) takes the C robot's mask bytes
        # straight into its rows; any other hook gets (robot, masked, hits) as before.
        self._mask_batch: Any = None
        self._mask_rows: Any = None
        mask_rows = getattr(on_masked, "rows", None)
        if (callable(getattr(on_masked, "slot", None)) and isinstance(mask_rows, np.ndarray)
                and mask_rows.dtype == np.uint8 and mask_rows.ndim == 2
                and mask_rows.shape[1] == n and mask_rows.flags.c_contiguous):
            self._mask_batch = on_masked
            self._mask_rows = ffi.from_buffer("uint8_t[]", mask_rows)

    def use_scan_rows(self, rows: ScanRows, hits: Callable[[], np.ndarray]) -> None:
        """Read the IR scan from `rows` (the whole swarm's, converted once per scan).

        `rows` must be the fixed-point form of what `self.scan` returns (the same `Scans`);
        `hits()` returns that scan's (N, B) hits. The tick then reads odometry and gyro as
        before and passes pointers into the rows, without converting its own.
        """
        if rows.beams != self._n:
            raise LocalProtocolError(f"scan rows hold {rows.beams} beams, the robot {self._n}")
        self._rows = rows
        self._hits_of = hits

    @property
    def last_pose(self) -> Pose | None:
        """The pose the last tick put in its header (read from the C robot on demand).

        None before the first tick. Only `ns_robot_tick` writes the C robot's header pose,
        so reading it later gives what the tick left (not built every tick).
        """
        if self.tick == 0:
            return None
        hp = self._robot.header_pose
        return Pose(hp.x_cm, hp.y_cm, hp.heading)

    @last_pose.setter
    def last_pose(self, value: Pose | None) -> None:
        if value is not None:  # SensorBoundary's __init__ sets None; nothing else may
            raise AttributeError("last_pose is the C robot's header pose (read-only)")

    @property
    def last_beams(self) -> tuple[Beam, ...]:
        """The beams the last tick mapped (read from the C robot)."""
        r = self._robot
        return tuple(Beam(b.x0, b.y0, b.x1, b.y1, bool(b.hit))
                     for b in (r.beams[k] for k in range(r.n_beams_out)))

    def on_tick(self, now_us: int) -> list[bytes]:
        """Sense, estimate, map, encode (in C) and plan; return the frame(s) to broadcast.

        One C call (`ns_bind_tick`, decision 1010): the float boundary (from_float of the
        wheel travel and gyro, the command back to floats, the energy count, the mask row)
        is done there with the same IEEE operations as `fixed.from_float`/`to_float`. After
        the gyro calibration the C call also reads (and zeroes) the world's odometry and gyro
        accumulators through pointers bound at construction, as `World.odometry`/`gyro` do.
        """
        c = need_lib()
        i = self.robot_id
        n = self._n
        rows = self._rows
        odo = self._odo
        if odo is not None and self.tick >= self.calibration_ticks and self._last_us is not None:
            # The calibrated reading, as read_motion: the C call reads the accumulators.
            last = self._last_us
            dt_s = max(1e-6, (now_us - last) / 1e6)
            self._last_us = now_us
            dl = dr = gyro = 0.0
            from_acc, bias = 1, self.calibration.bias_rad_s
        else:
            from_acc = 0
            bias = dt_s = 0.0
            if rows is not None:
                dl, dr, gyro, _calibrating = self.read_motion(now_us)
        if rows is not None:
            # The shared rows: the same ints as the conversion below (decision 0916).
            r_cm, r_mm, r_m, h8 = rows.pointers(i)
            hits = None  # read below only for a hook that takes them
        else:
            q = fx.from_float
            dl, dr, gyro, _calibrating, _ranges, hits, ranges_l, hits_l = \
                self.read_sensors(now_us)
            if len(ranges_l) != n or len(hits_l) != n:
                raise LocalProtocolError(f"scan returned {len(ranges_l)} ranges and "
                                         f"{len(hits_l)} hits for {n} beams")
            r_cm, r_mm, r_m, h8 = self._bufs
            r_cm[0:n] = [q(r * 100) for r in ranges_l]
            r_mm[0:n] = [min(self.max_mm, int(round(r * 1000))) for r in ranges_l]
            r_m[0:n] = [q(r) for r in ranges_l]  # the controller's Q16.16 metres, as Robot
            h8[0:n] = [1 if h else 0 for h in hits_l]
        oracle = ffi.NULL
        if self.pose_oracle is not None:
            self._oracle_buf[0:3] = list(self.pose_oracle(i))
            oracle = self._oracle_buf
        batch = self._mask_batch
        # The mask bytes go straight into the batch's row for this tick (counted once per
        # scan; the tick does not change the scan the row is counted against).
        mask_out = self._mask_rows + batch.slot(i) * n if batch is not None else ffi.NULL
        io = self._io
        err = c.ns_bind_tick(self._robot, io, (now_us // 1000) & 0xFFFFFFFF, dl, dr, gyro,
                             from_acc, bias, dt_s, r_cm, r_mm, r_m, h8, oracle, mask_out)
        if err != c.NS_OK:
            if odo is not None and from_acc:
                dl, dr = odo[0].item(i, 0), odo[0].item(i, 1)
                gyro = odo[1].item(i) - bias * dt_s
            # A NaN input: from_float's own error, naming it.
            for v in (dl * 100, dr * 100, gyro * CRAD_PER_RAD):
                fx.from_float(v)
            raise LocalProtocolError(f"ns_robot_tick failed: error {err} "
                                     f"({_ERR_NAMES.get(err, 'see ns_err_t')})")
        if batch is None and self.on_masked is not None:
            masked = np.frombuffer(ffi.buffer(self._robot.masked, n),
                                   dtype=np.uint8).astype(bool)
            if hits is None:
                hits_of = self._hits_of
                assert hits_of is not None  # set with the rows
                hits = hits_of()[i]
            self.on_masked(i, masked, hits)
        if self._cmd_local:
            # (0, 0) while calibrating; the Q16.16 command as the wheels take it (exact).
            cmd = self._cmd_out
            self.commands[i] = (cmd[0], cmd[1])
        self.cycles += io.cycles_delta
        self.tick += 1
        return [bytes(ffi.buffer(self._out, io.out_len))]

    def on_frame(self, frame: bytes, now_us: int, rssi_dbm: float) -> None:
        """Merge a received frame (in C) and note the sender's pose from its header.

        The C robot counts what it accepts (`node.frames_applied`). In a run the medium
        hands frames to a `FirmwareReception` instead (`firmware_reception`): the same work
        for every receiver of a frame in one C call.
        """
        c = need_lib()
        now_ms = now_us // 1000
        data = bytes(frame)
        c.ns_robot_on_packet(self._robot, data, len(data), now_ms & 0xFFFFFFFF)

    @property
    def robot_ptr(self) -> Any:
        """The C robot (`ns_robot_t *`), for a `FirmwareReception`."""
        return self._robot


def _motion_pointers(world: Any, i: int) -> tuple[Any, ...] | None:
    """Pointers to robot i's odometry and gyro accumulators in `world`, or None.

    Only for a `World` whose reads are `World.odometry`/`World.gyro` themselves (they return
    and zero rows of `World.motion_accumulators()`, arrays the world keeps for its life);
    any other world keeps the method calls. Returns (odo array,
    gyro array, odo row pointer, gyro pointer, the two buffers they point into).
    """
    cls = type(world)
    if not (isinstance(world, World) and cls.odometry is World.odometry
            and cls.gyro is World.gyro):
        return None
    odo, gyro = world.motion_accumulators()
    n = odo.shape[0]
    if not (odo.dtype == np.float64 and odo.shape == (n, 2) and odo.flags.c_contiguous
            and odo.flags.writeable and gyro.dtype == np.float64 and gyro.shape == (n,)
            and gyro.flags.c_contiguous and gyro.flags.writeable and 0 <= i < n):
        return None
    odo_buf = ffi.from_buffer("double[]", odo)
    gyro_buf = ffi.from_buffer("double[]", gyro)
    return (odo, gyro, odo_buf + 2 * i, gyro_buf + i, odo_buf, gyro_buf)


def share_scan_rows(agents: list[Any], scans: Any) -> ScanRows | None:
    """Let every `FirmwareRobotAgent` of `agents` read `scans` through one `ScanRows`.

    `scans` is the swarm's `netsim.runs.swarm.Scans`, the very one each agent's `scan`
    reads (build_swarm passes `scans.scan`). None when no agent is a FirmwareRobotAgent.
    """
    served = [a for a in agents if type(a) is FirmwareRobotAgent]
    if not served:
        return None
    rows = ScanRows(scans, served[0].max_mm, ffi)
    for a in served:
        a.use_scan_rows(rows, lambda: scans.hits)
    return rows


def firmware_reception(agents: list[Any], n_stations: int) -> FirmwareReception | None:
    """Return a `FirmwareReception` serving each `FirmwareRobotAgent` of `agents` (by index).

    Only agents that are exactly a FirmwareRobotAgent are served: their `on_frame` is the
    C robot's receive and nothing else, so the batch does all of it. None when there is none.
    """
    served = [(i, a) for i, a in enumerate(agents) if type(a) is FirmwareRobotAgent]
    if not served:
        return None
    batch = FirmwareReception(n_stations)
    for i, a in served:
        batch.add(i, a.robot_ptr, a)
    return batch

def agent_class(node: Any, ekf: Any) -> Any:
    """Return the agent class for a robot of the firmware stack.

    FirmwareRobotAgent when its node is a FirmwareNode and its filter a FixedEkf, else
    RobotAgent (a study's wrapped node or the float reference filter keep the Python loop).
    """
    if isinstance(node, FirmwareNode) and type(ekf) is FixedEkf:
        return FirmwareRobotAgent
    return RobotAgent
