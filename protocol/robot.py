"""One robot's on-board loop, sans-IO: the Python twin of firmware/src/ns_robot.c.

    robot = Robot(robot_id, node, ekf, tfc, RobotConfig(angles_rad, angles_q, max_range_mm=300))
    frames, (v_m_s, omega_rad_s) = robot.on_tick(now_ms, odometry, gyro, scan)
    accepted = robot.on_packet(frame, now_ms)

Per tick, in ns_robot_tick's order (the results are the same): the gyro start-up calibration
-> BA-EKF step against the robot's own merged map -> sensing with neighbour masking -> the
header pose -> node tick (mapper, then one packed frame) -> TFC command, which reads the map
as it stood at the tick start (classified before the node tick) -> (0, 0) while calibrating.
Per received frame: the node decodes, checks and merges it; an accepted frame's header pose
goes into the neighbour table (a refused frame plants no neighbour).

Time, odometry, gyro, IR returns and frames come in as arguments; the robot owns no clock,
radio or random source, and reads nothing of the world: the simulator's thin agent
(`netsim.agents.robot.RobotAgent`) reads the sensors and hands the command to the wheels.

Where this differs from ns_robot.h, and why (decision 0836):
- Ranges come in once, in metres (`Scan.ranges_m`); the robot derives the EKF's cm, the
  mapper's whole mm and the controller's metres itself, with the very expressions the C
  caller uses to fill ns_robot_tick's three arrays (the C core keeps floats off its EKF path).
- Odometry is wheel travel in metres (`Odometry`), the gyro the raw integrated heading change
  in radians with its integration interval (`Gyro`); FixedEkf converts to Q16.16 cm / crad
  itself, as the C caller does before ns_robot_tick.
- The gyro start-up calibration (`GyroCalibration`, float-only: a mean of the still-phase
  readings) is the robot's here; in C it stays with the caller (the firmware agent).
- The node and the filter are any objects with `Node`'s and `FixedEkf`'s API (a study's
  wrapped node, the float reference filter), not only the Q16.16 ones.
- `on_tick` may return several frames (a node's `on_tick` returns a list); ns_node_tick
  writes exactly one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

from netsim_protocol import fixed as fx
from netsim_protocol.atop import Beam
from netsim_protocol.codec import decode_packet_cached
from netsim_protocol.ekf import CellMap, GyroCalibration
from netsim_protocol.errors import LocalProtocolError, RemoteProtocolError
from netsim_protocol.node import Node, Received, decode_received_cached
from netsim_protocol.records import Pose
from netsim_protocol.sensing import heading_256, sense
from netsim_protocol.tfc import NeighbourTable, Tfc


class Odometry(NamedTuple):
    """Wheel travel since the last tick, metres."""

    d_left_m: float
    d_right_m: float


class Gyro(NamedTuple):
    """The gyro's integrated heading change since the last tick (raw: turn-on bias included)."""

    dtheta_rad: float
    dt_s: float  # the interval it integrates over, > 0 (the bias is a rate)


class Scan(NamedTuple):
    """One IR scan: per beam (RobotConfig's order) the range from the robot centre and a hit."""

    ranges_m: Sequence[float]
    hits: Sequence[bool]


@dataclass(frozen=True, slots=True)
class RobotConfig:
    """The beam layout and the robot's own limits (ns_robot_config_t).

    Attributes:
        beam_angles_rad: beam directions relative to the heading, for the EKF and the
            controller (ns_robot_config_t's ekf_angles_crad_q and tfc_angles_rad).
        beam_angles_crad_q: the same in the units sensing takes (`beam_angles_crad_q`;
            sense_angles_crad_q).
        max_range_mm: the IR range, 1..32767; a non-hit beam ends here.
        envelope_cm: the neighbour-masking envelope radius, 0..1000.
        calibration_ticks: the robot holds still (command (0, 0), gyro bias averaged) while
            its tick count is below this.
        nbr_max_age_ms: neighbour entries older than this are ignored, 1..10^9.

    Raises:
        LocalProtocolError: a field out of range, naming it.
    """

    beam_angles_rad: tuple[float, ...]
    beam_angles_crad_q: tuple[int, ...]
    max_range_mm: int
    envelope_cm: int = 5
    calibration_ticks: int = 20
    nbr_max_age_ms: int = 2000

    def __post_init__(self) -> None:
        n = len(self.beam_angles_rad)
        if n < 1 or len(self.beam_angles_crad_q) != n:
            raise LocalProtocolError(
                f"RobotConfig: beam_angles_rad and beam_angles_crad_q must hold the same >= 1 "
                f"beams, got {n} and {len(self.beam_angles_crad_q)}")
        for name, lo, hi in (("max_range_mm", 1, 32767), ("envelope_cm", 0, 1000),
                             ("calibration_ticks", 0, 0xFFFFFFFF),
                             ("nbr_max_age_ms", 1, 10**9)):
            v = getattr(self, name)
            if type(v) is not int or not lo <= v <= hi:
                raise LocalProtocolError(f"RobotConfig.{name} must be an int in {lo}..{hi}, "
                                         f"got {v!r}")


def _i16(v: int) -> int:
    return max(-32768, min(32767, v))


def _per100(q: int) -> int:
    """Divide a Q16.16 value by 100, rounded (fixed.div by from_int(100); ns_fx_div_int)."""
    return fx.div(q, 100 << fx.FRAC_BITS)


# Whole cm -> Q16.16 m, `_per100(fx.from_int(cm))`, memoised (decision 0996): every tick turns
# each fresh neighbour's header position (int16 cm, so at most 65,536 keys) into controller
# units, and neighbours stand still or move a few cm between ticks.
_M_Q_OF_CM: dict[int, int] = {}


def _m_q_of_cm(cm: int) -> int:
    m_q = _M_Q_OF_CM.get(cm)
    if m_q is None:
        m_q = _M_Q_OF_CM[cm] = _per100(fx.from_int(cm))
    return m_q


class Robot:
    """One robot's stack: node, BA-EKF, controller, neighbour table, sensing, calibration.

    Args:
        robot_id: this robot's id (its neighbour table ignores its own frames); the node's.
        node: the robot's protocol node, `netsim_protocol.node.Node`'s API (`on_tick`,
            `on_packet`, `classify`, `frames_applied`); the robot maps into it.
        ekf: the robot's pose filter at its deployment pose, `FixedEkf`'s API (`step`,
            `pose_q16`, `cycles_used`).
        tfc: the robot's controller (`Tfc`'s `command`).
        config: the beam layout and limits.

    Attributes (what the last tick did, for observers; ns_robot_t's fields):
        tick: ticks completed.
        beams: the beams mapped.
        masked: per input beam, whether it fell on a neighbour.
        pose_q: the Q16.16 pose (x_cm, y_cm, theta_crad) sensing, header and controller used.
        header_pose: the pose sent in the frame header.
        ekf_applied: EKF beam updates applied.
        n_neighbours: fresh neighbours heard.
        v_m_s, omega_rad_s: the command.

    Raises:
        LocalProtocolError: a missing node, filter or controller.
    """

    __slots__ = ("robot_id", "node", "ekf", "tfc", "config", "table", "calibration", "tick",
                 "beams", "masked", "pose_q", "header_pose", "ekf_applied", "n_neighbours",
                 "v_m_s", "omega_rad_s", "_angles_q")

    def __init__(self, robot_id: int, node: Any, ekf: Any, tfc: Tfc,
                 config: RobotConfig) -> None:
        for name, v in (("node", node), ("ekf", ekf), ("tfc", tfc)):
            if v is None:
                raise LocalProtocolError(f"Robot: {name} is required")
        if not isinstance(config, RobotConfig):
            raise LocalProtocolError(f"Robot: config must be a RobotConfig, got "
                                     f"{type(config).__name__}")
        self.robot_id = robot_id
        self.node = node
        self.ekf = ekf
        self.tfc = tfc
        self.config = config
        self.table = NeighbourTable(robot_id, config.nbr_max_age_ms)
        self.calibration = GyroCalibration()
        self.tick = 0
        self.beams: tuple[Beam, ...] = ()
        self.masked: tuple[bool, ...] = ()
        self.pose_q: tuple[int, int, int] = (0, 0, 0)
        self.header_pose: Pose | None = None
        self.ekf_applied = 0
        self.n_neighbours = 0
        self.v_m_s = 0.0
        self.omega_rad_s = 0.0
        # The controller's beam angles, Q16.16 radians (ns_robot_config_t.tfc_angles_q).
        self._angles_q = [fx.from_float(a) for a in config.beam_angles_rad]

    @property
    def calibrating(self) -> bool:
        """True while the robot holds still for the gyro calibration (this tick included)."""
        return self.tick < self.config.calibration_ticks

    def on_tick(self, now_ms: int, odometry: tuple[float, float], gyro: tuple[float, float],
                scan: tuple[Sequence[float], Sequence[bool]],
                pose_override_q: tuple[int, int, int] | None = None
                ) -> tuple[list[bytes], tuple[float, float]]:
        """Run one 20 Hz tick; return the frame(s) to broadcast and (v_m_s, omega_rad_s).

        Args:
            now_ms: the robot's clock.
            odometry: `Odometry` (d_left_m, d_right_m) since the last tick.
            gyro: `Gyro` (dtheta_rad, dt_s), raw; while calibrating the robot knows it is not
                turning, so the filter sees no rotation while the bias is averaged; afterwards
                the mean bias is subtracted.
            scan: `Scan` (ranges_m, hits), one of each per configured beam.
            pose_override_q: None, or a Q16.16 pose (x_cm, y_cm, theta_crad) that sensing,
                the header and the controller use instead of the estimate (a study's oracle;
                the filter still runs).

        Raises:
            LocalProtocolError: a scan that does not hold one range and hit per beam, a bad
                interval or range (from the calibration, sensing or the filter).
        """
        cfg = self.config
        angles = cfg.beam_angles_rad
        ranges_l, hits_l = scan
        if len(ranges_l) != len(angles) or len(hits_l) != len(angles):
            raise LocalProtocolError(f"scan holds {len(ranges_l)} ranges and {len(hits_l)} "
                                     f"hits for {len(angles)} beams")
        dl, dr = odometry
        dtheta, dt_s = gyro
        calibrating = self.tick < cfg.calibration_ticks
        dtheta = self.calibration.reading(dtheta, dt_s, calibrating)
        # The merged map as it stands now (everything merged since the last tick included):
        # the EKF's expected ranges and the controller's frontiers are read from it.
        cls = self.node.classify()
        h_cells, w_cells = cls.shape
        # int8 cells as bytes: FixedEkf marches them directly (a Python index per cell, not a
        # numpy one); any other filter calls the CellMap as its lookup.
        lookup = CellMap(cls.tobytes(), w_cells, h_cells)
        est = self.ekf
        self.ekf_applied = est.step(dl * 100, dr * 100, dtheta, [r * 100 for r in ranges_l],
                                    hits_l, angles, lookup, w_cells, h_cells)
        xq, yq, thq = est.pose_q16() if pose_override_q is None else pose_override_q
        self.pose_q = (xq, yq, thq)
        heard = self.table.positions_cm(now_ms)
        self.n_neighbours = len(heard)
        max_mm = cfg.max_range_mm
        r_mm = [min(max_mm, int(round(r * 1000))) for r in ranges_l]
        sensed = sense(xq, yq, thq, r_mm, hits_l, cfg.beam_angles_crad_q, max_mm,
                       [(x, y) for _, x, y in heard], cfg.envelope_cm)
        self.masked = sensed.masked
        pose = Pose(_i16(fx.to_int_round(xq)), _i16(fx.to_int_round(yq)), heading_256(thq))
        frames: list[bytes] = self.node.on_tick(now_ms, pose, sensed.beams)
        self.beams = sensed.beams
        self.header_pose = pose
        # The controller steers by the same pose the robot mapped with, in Q16.16 metres and
        # radians (cm and crad divided by 100, rounded once: ns_fx_div_int), over the map
        # classified before the node tick; ranges and angles as ns_robot_tick gets them.
        ff = fx.from_float
        # The settle phase wanders (ns_robot_tick's twin, decision 0900); a wrapped node (the
        # studies' SecureNode, ForgerNode) has no observing switch and never settles.
        self.tfc.wander = not getattr(self.node, "observing", True)
        v_q, omega_q = self.tfc.command(
            self.tick, (_per100(xq), _per100(yq), _per100(thq)), cls,
            [ff(r) for r in ranges_l], hits_l, self._angles_q,
            [(_m_q_of_cm(x), _m_q_of_cm(y)) for _, x, y in heard])
        if calibrating:
            v_q, omega_q = 0, 0  # holding still while the gyro bias is averaged
        v, omega = fx.to_float(v_q), fx.to_float(omega_q)
        self.v_m_s, self.omega_rad_s = v, omega
        self.tick += 1
        return frames, (v, omega)

    def on_packet(self, frame: bytes, now_ms: int) -> bool:
        """Merge a received frame; note its sender's header pose if accepted. True if accepted.

        Any bytes: a frame the node refuses (bad CRC, bad tag, replay, out of range...) is
        counted by the node and plants no neighbour in masking or collision avoidance.
        """
        if type(self.node) is Node:
            return self.on_received(decode_received_cached(bytes(frame)), now_ms)
        return self._on_packet_any(frame, now_ms)

    def on_received(self, received: Received, now_ms: int) -> bool:
        """on_packet for a frame already decoded once for all its receivers.

        `received` comes from `node.decode_received` (or its memo); the result and the state
        after are those of on_packet(received.frame). A `Node` takes the decoded frame
        (`Node.on_received`); any other node (a study's wrapper, the firmware node) gets the
        frame's bytes through its own on_packet.
        """
        if type(self.node) is not Node:
            return self._on_packet_any(received.frame, now_ms)
        if not self.node.on_received(received):
            return False
        packet = received.packet
        assert packet is not None  # the node accepted it, so it decoded
        # A frame that decodes passed the CRC and holds the very header note_frame would
        # parse, so its pose is taken without parsing and checking again.
        p = packet.pose
        self.table.note(packet.sender_id, p.x_cm, p.y_cm, p.heading, now_ms)
        return True

    def _on_packet_any(self, frame: bytes, now_ms: int) -> bool:
        node = self.node
        before = node.frames_applied
        node.on_packet(frame, now_ms)
        if node.frames_applied == before:
            return False
        try:
            # The node has just decoded these bytes (memoised for a plain decode). A frame
            # that decodes passed the CRC and holds the very header note_frame would parse,
            # so its pose is taken without parsing and checking again.
            packet = decode_packet_cached(bytes(frame))
        except RemoteProtocolError:
            self.table.note_frame(frame, now_ms)  # e.g. sealed (auth) frames: header only
            return True
        p = packet.pose
        self.table.note(packet.sender_id, p.x_cm, p.y_cm, p.heading, now_ms)
        return True
