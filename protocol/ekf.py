"""BA-EKF: the budget-aware 3-state pose EKF, in Q16.16 fixed point and as a float reference.

State ``(x_cm, y_cm, theta_crad)``: position in centimetres and heading in centiradians
(1/100 rad). The units are chosen for Q16.16: with metres and radians a covariance of
(5 mm)^2 would be 1.6 LSB; in cm^2 and crad^2 typical variances sit between 10^3 and 10^9 LSB
and saturate only beyond (181 cm)^2 or (1.8 rad)^2.

Two filters share the budget schedule of one tick (``_Ekf.step``) and compute the same
equations in the same order: ``FixedEkf`` in Q16.16 (`fixed`: ints, round half away from
zero, int32 saturation), the one fixed-point form, which ``firmware/src/ns_ekf.c`` mirrors
statement for statement; and ``FloatEkf``, the same equations over the ``FLOAT`` arithmetic
object (Python floats, detmath trigonometry), the float reference. Their difference is the
quantisation.

Predict (every tick) from wheel odometry and gyro: ``ds = (dl + dr) / 2``, ``dth`` = gyro;
``x += ds cos(th + dth/2)``, ``y += ds sin(th + dth/2)``, ``th += dth``;
``P = F P F^T + Q`` with ``F = I + [[0, 0, -ds s / 100], [0, 0, ds c / 100], [0, 0, 0]]`` and
``Q = diag-from(var_ds (c^2, cs, s^2), var_dth)``, ``var_ds = (odom_frac * |ds|)^2 / 2 +
odom_floor``, ``var_dth = gyro_var_per_tick``.

Update (sequential scalar updates, no matrix inverse: only divisions by the positive
innovation variance) from beams selected against the robot's own map: for each measured hit
the expected range is found by an exact grid traversal (DDA) of the robot's classified map
from the estimated pose until the first occupied cell. The face it enters through gives an
exact local wall model: an x-face at ``x_w`` gives ``r = (x_w - x) / cos(phi)``, so
``H = [-1/c, 0, r s / (100 c)]``; a y-face ``H = [0, -1/s, -r c / (100 s)]``. A beam is
informative when its predicted hit lies within range, the incidence is within 60 degrees of
the face normal (|c| or |s| >= 1/2), every cell crossed before it is known free, the face is
flat (both cells beside the hit cell along the face are occupied, the two in front of them
free: no corner, no stair step of a curved surface), and the measured beam is a hit;
informative beams are ranked by ``H P H^T`` (the variance they can remove) and the best K
are applied, each gated at chi^2(1) 99 % (6.63). The expected range adds half a cell (along
the beam, divided by the incidence cosine) to the face distance: an occupied cell holds its
surface somewhere inside, on average half a cell behind the face. The diagonal of P is
floored at cell^2/12 (position) and ``theta_floor_crad2``: beams on the same wall share one
quantisation error, and the filter must not claim to know the pose better than the map.

Budget (a documented cost model of ESP32-S3 cycles, ``CostModel``): each tick adds
``cycle_budget`` to a credit (capped at twice the budget). The predict is always paid; then
beams are marched while the credit pays for a march, and the best K updates that the rest
of the credit pays for are applied. A budget too small for one march plus one update skips
the update this tick and saves the credit: K and the update rate both follow the budget.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from netsim_protocol import detmath as dm
from netsim_protocol import fixed as fx
from netsim_protocol._generated import GEOMETRY_CELL_SIZE_M
from netsim_protocol.errors import LocalProtocolError

CELL_CM = GEOMETRY_CELL_SIZE_M * 100.0  # 2 cm coarse cells
GATE_CHI2_1DOF_99 = 6.63
CRAD_PER_RAD = 100
MAP_FOLLOW_DEFAULT = 1.0 / 16  # decision 0930: measured
#: The gyro-bias consider state (decision 0956) is kept in crad of heading drift per
#: BIAS_TICKS ticks: in crad per tick its variance (~1e-6) would be below one Q16.16 LSB.
#: A power of two, so its per-tick gain 1 / BIAS_TICKS is exact in Q16.16 (64 LSB).
BIAS_TICKS = 1024


class _FloatOps:
    """Plain float arithmetic: the reference (trigonometry from detmath, never libm's)."""

    one = 1.0
    zero = 0.0

    @staticmethod
    def add(a: float, b: float) -> float:
        return a + b

    @staticmethod
    def sub(a: float, b: float) -> float:
        return a - b

    @staticmethod
    def mul(a: float, b: float) -> float:
        return a * b

    @staticmethod
    def div(a: float, b: float) -> float:
        if b == 0:
            raise LocalProtocolError("div: divisor is zero")
        return a / b

    sin = staticmethod(dm.sin)
    cos = staticmethod(dm.cos)

    @staticmethod
    def const(v: float) -> float:
        return float(v)

    @staticmethod
    def to_float(a: float) -> float:
        return a

    @staticmethod
    def floor_int(a: float) -> int:
        return math.floor(a)

    @staticmethod
    def abs(a: float) -> float:
        return abs(a)


FLOAT = _FloatOps()


@dataclass(frozen=True, slots=True)
class CostModel:
    """ESP32-S3 cycle costs of the estimator's steps (documented estimates, not measured).

    Counted from the operations in ``FixedEkf``: a Q16.16 multiply is a 32x32->64 multiply plus
    a rounding shift (about 6 cycles on the LX7), a divide a 64/32 software division (about
    60), a sine or cosine five multiplies plus folding (about 50).

    Attributes:
        predict_cycles: one predict (about 20 mul, 2 div, 2 trig).
        march_setup_cycles: start of one expected-range march (2 trig, 4 div).
        march_step_cycles: one DDA step (compares, adds, a map read).
        update_cycles: one scalar update (about 25 mul, 4 div).
        consider_predict_cycles: what the map-consider filter adds to a predict (its
            cross-covariance and map covariance: about 40 mul).
        consider_update_cycles: what it adds to an update (about 30 mul).
    """

    predict_cycles: int = 350
    march_setup_cycles: int = 400
    march_step_cycles: int = 25
    update_cycles: int = 420
    consider_predict_cycles: int = 250
    consider_update_cycles: int = 200

    def __post_init__(self) -> None:
        for name in ("predict_cycles", "march_setup_cycles", "march_step_cycles",
                     "update_cycles", "consider_predict_cycles", "consider_update_cycles"):
            v = getattr(self, name)
            if not isinstance(v, int) or not 1 <= v <= 10**7:
                raise LocalProtocolError(f"CostModel.{name} must be an int in 1..10^7, "
                                         f"got {v!r}")


@dataclass(frozen=True, slots=True)
class EkfConfig:
    """Noise model and budget of the BA-EKF (reals; converted once to the filter's numbers).

    Attributes:
        odom_frac: relative sd of the travelled distance per tick.
        odom_floor_cm2: variance floor of the distance per tick (cm^2).
        gyro_var_crad2: heading variance added per tick (crad^2): gyro noise plus bias drift.
        range_var_cm2: range measurement variance (cm^2), sensor noise plus map quantisation.
        max_range_cm: IR range.
        theta_floor_crad2: lower bound of the heading variance (crad^2).
        surface_offset_cells: how far behind the entered face of the first occupied cell the
            surface is expected: 0.5 when the surface lies uniformly inside the cell, as in
            a rasterised ground truth and in the robot's own ATOP map (its lobes go only
            beside and behind an endpoint, and returns are mapped inside the obstacle, so
            its walls do not grow towards the robot: decision 0405).

    The gyro variance per tick matches the world's default gyro (decision 0405): white rate
    noise 0.0008 rad/s over 50 ms is 1.6e-5 crad^2 per tick, and 1e-4 leaves room for the
    bias left after the 1 s start-up calibration. The range variance (4 cm^2) covers the
    map's half-cell quantisation as well as the sensor. Against a rasterised ground truth
    use ``LATTICE_TRUTH`` values (range_var_cm2 1), with which the NEES test is run.
        k_max: at most this many beam updates per tick.
        cycle_budget: cycles per tick granted to the estimator.
        cost: the cycle cost model.
        map_follow: the map-consider filter's rate (decision 0930): the fraction of the
            local map's error that is renewed from the current pose error per tick (the
            robot maps with its own estimate, so the walls it matches against inherit its
            error). 0 is the seed's filter (the map taken as exact: no consider state).
        odom_bias_frac: the mean over-report of a wheel's travel (decision 0957): a wheel
            that slips with probability p per tick over-reports by slip_frac, so the
            travel reads (1 + p slip_frac) times too long on average; the predict divides
            the travel by 1 + odom_bias_frac. 0: no correction (the seed's filter).
        gyro_bias_var_crad2: variance of the heading drift over BIAS_TICKS ticks that the
            gyro bias left after the start-up calibration causes (decision 0956): the
            filter does not estimate that bias but considers it (a Schmidt consider
            parameter with its cross-covariances to the pose and the map). 0: no bias
            consider state (the seed's filter).
        gyro_bias_walk_crad2: what that variance grows by per tick (the bias random walk).
        heading_consider: 1: the beam updates consider the heading instead of estimating
            it (decision 0982): a Schmidt update whose gain on the heading is zero, so the
            heading follows the gyro and the beams correct the position only, with the
            heading's uncertainty in S and its cross-covariances kept. Walls of a map drawn
            with the swarm's headings pull the heading towards the map's own rotation
            (decision 0958). 0: the heading is estimated (the seed's filter).
        contact_range_mm: a measured hit closer than this (mm, from the robot's centre) on
            a beam that faces the travel (within 90 degrees of it) means the body may be
            blocked: the world refuses a step into an obstacle and the wheels report the
            commanded travel while the body stays (decision 1000). The predict then keeps
            the position and adds the reported travel's square to its variance along the
            heading (the travel is 0 if blocked, the reported one if not). 0: off (the
            seed's filter). An int (the C config holds it in a byte), 0 .. 255.

    ``SENSOR_NOISE`` (decisions 0956, 0957) holds the noise model of the world's default
    sensors at 20 Hz (netsim.world.world.SensorConfig): wheel travel sd 2 % with 1 % slips
    of 30 %: per wheel sd sqrt(0.02^2 + 0.01 * 0.99 * 0.3^2) = 3.6 % about a mean 0.3 % too
    long; IR range sd 5 mm (0.25 cm^2) plus the map's quantisation, the surface uniform
    inside its 2 cm cell (cell^2 / 12 = 0.33 cm^2), 0.58 cm^2; gyro: white rate noise
    0.0008 rad/s over 50 ms (1.6e-5 crad^2 per tick), the bias's calibration error over 20
    still ticks 0.0008 / sqrt(20) rad/s, which drifts the heading by 0.92 crad per 1024
    ticks (0.84 crad^2), its walk 1e-5 rad/s/sqrt(s) (1.3e-4 crad^2 per tick in those
    units). Measured on clutter_40 (decision 0958), it is not the default: with it the
    NIS is consistent but the pose error rises.
    """

    odom_frac: float = 0.03
    odom_floor_cm2: float = 0.0004
    gyro_var_crad2: float = 0.0001
    range_var_cm2: float = 4.0
    max_range_cm: float = 30.0
    theta_floor_crad2: float = 0.25
    surface_offset_cells: float = 0.5
    k_max: int = 4
    cycle_budget: int = 6000
    cost: CostModel = CostModel()
    map_follow: float = MAP_FOLLOW_DEFAULT
    odom_bias_frac: float = 0.0
    gyro_bias_var_crad2: float = 0.0
    gyro_bias_walk_crad2: float = 0.0
    heading_consider: int = 0
    contact_range_mm: int = 0

    def __post_init__(self) -> None:
        checks = (("odom_frac", 0.0, 1.0), ("odom_floor_cm2", 1e-6, 1e4),
                  ("gyro_var_crad2", 1e-6, 1e4), ("range_var_cm2", 1e-3, 1e4),
                  ("max_range_cm", 1.0, 1000.0), ("theta_floor_crad2", 1e-6, 1e4),
                  ("surface_offset_cells", 0.0, 4.0), ("map_follow", 0.0, 0.5),
                  ("odom_bias_frac", 0.0, 0.5), ("gyro_bias_var_crad2", 0.0, 1e4),
                  ("gyro_bias_walk_crad2", 0.0, 1e4))
        for name, lo, hi in checks:
            v = getattr(self, name)
            if not isinstance(v, int | float) or not lo <= v <= hi:
                raise LocalProtocolError(f"EkfConfig.{name} must be in [{lo}, {hi}], got {v!r}")
        if self.heading_consider not in (0, 1) or isinstance(self.heading_consider, bool):
            raise LocalProtocolError(f"EkfConfig.heading_consider must be 0 or 1, "
                                     f"got {self.heading_consider!r}")
        # 1.0 (a study's parsed number) is stored as the int the C config holds (uint8).
        object.__setattr__(self, "heading_consider", int(self.heading_consider))
        mm = self.contact_range_mm
        if isinstance(mm, bool) or not isinstance(mm, int | float) or mm != int(mm) \
                or not 0 <= mm <= 255:
            raise LocalProtocolError(f"EkfConfig.contact_range_mm must be an int in 0..255, "
                                     f"got {mm!r}")
        object.__setattr__(self, "contact_range_mm", int(mm))
        if not isinstance(self.k_max, int) or not 0 <= self.k_max <= 360:
            raise LocalProtocolError(f"EkfConfig.k_max must be an int in 0..360, "
                                     f"got {self.k_max!r}")
        if not isinstance(self.cycle_budget, int) or not 0 <= self.cycle_budget <= 10**9:
            raise LocalProtocolError(f"EkfConfig.cycle_budget must be an int in 0..10^9, "
                                     f"got {self.cycle_budget!r}")


# A rasterised ground truth is a prior map, exact to its lattice: no map error to consider.
LATTICE_TRUTH = {"range_var_cm2": 1.0, "surface_offset_cells": 0.5, "map_follow": 0.0}

#: The filters a scenario chooses by `stack.ekf` (EkfConfig overrides): `consider` the
#: map-consider filter (decision 0930), `seed` the seed paper's filter, which takes the map
#: as exact.
#: The noise model of the world's default sensors (decisions 0956, 0957; see EkfConfig):
#: the honest odometry, gyro and range variances, the slips' mean and the gyro-bias
#: consider parameter. The seed's values (EkfConfig's defaults) are its fixed guesses.
SENSOR_NOISE: dict[str, Any] = {"odom_frac": 0.036, "gyro_var_crad2": 0.000016,
                                "range_var_cm2": 0.58, "odom_bias_frac": 0.003,
                                "gyro_bias_var_crad2": 0.84, "gyro_bias_walk_crad2": 0.00013}
EKF_FILTERS: dict[str, dict[str, Any]] = {"consider": {}, "seed": {"map_follow": 0.0}}


class GyroCalibration:
    """Start-up gyro bias estimate: the mean rate while the robot holds still.

    Feed ``add`` the integrated gyro readings of the still phase, then ``correct`` every
    later reading. The 3-state filter does not estimate bias, so this is what keeps the
    heading from drifting by the turn-on bias.
    """

    def __init__(self) -> None:
        self.sum_rad = 0.0
        self.time_s = 0.0

    def add(self, dtheta_rad: float, dt_s: float) -> None:
        """Accumulate one still-phase reading (integrated rad over dt_s)."""
        if not dt_s > 0:
            raise LocalProtocolError(f"dt_s must be > 0, got {dt_s!r}")
        self.sum_rad += dtheta_rad
        self.time_s += dt_s

    @property
    def bias_rad_s(self) -> float:
        """Return the estimated bias (0 before any reading)."""
        return self.sum_rad / self.time_s if self.time_s else 0.0

    def correct(self, dtheta_rad: float, dt_s: float) -> float:
        """Return a reading with the estimated bias removed."""
        return dtheta_rad - self.bias_rad_s * dt_s

    def reading(self, dtheta_rad: float, dt_s: float, still: bool) -> float:
        """Return what the filter sees of one reading.

        0 while `still` (the reading is averaged: the robot knows it is not turning), else
        the reading less the bias.
        """
        if still:
            self.add(dtheta_rad, dt_s)
            return 0.0
        return self.correct(dtheta_rad, dt_s)


@dataclass(frozen=True, slots=True)
class Expected:
    """The expected range of one beam from the robot's own map and its Jacobian row."""

    range_cm: Any
    h: tuple[Any, Any, Any]
    steps: int


OccupancyLookup = Callable[[int, int], int]


@dataclass(frozen=True, slots=True)
class DerivedConstants:
    """The real-valued constants an EkfConfig implies, computed once for every filter.

    `FloatEkf` keeps them as floats, `FixedEkf` and the C filter (netsim.cstack.robot) round
    each to Q16.16; one definition keeps the three from drifting apart.
    """

    odom_frac2: float
    odom_floor: float
    gyro_var: float
    range_var: float
    max_range: float
    cell: float
    surface: float
    floor_xy: float
    floor_th: float
    follow: float
    odom_scale: float
    bias_var: float
    bias_walk: float
    bias_gain: float
    contact_range: float

    @classmethod
    def of(cls, config: EkfConfig) -> DerivedConstants:
        """Return the constants of `config` (squares as products: float ** calls libm's pow)."""
        return cls(
            odom_frac2=config.odom_frac * config.odom_frac / 2,
            odom_floor=config.odom_floor_cm2,
            gyro_var=config.gyro_var_crad2,
            range_var=config.range_var_cm2,
            max_range=config.max_range_cm,
            cell=CELL_CM,
            surface=CELL_CM * config.surface_offset_cells,
            floor_xy=CELL_CM * CELL_CM / 12,
            floor_th=config.theta_floor_crad2,
            follow=config.map_follow,
            odom_scale=1.0 / (1.0 + config.odom_bias_frac),
            bias_var=config.gyro_bias_var_crad2,
            bias_walk=config.gyro_bias_walk_crad2,
            bias_gain=1.0 / BIAS_TICKS,
            contact_range=config.contact_range_mm / 10,
        )


class _Ekf(ABC):
    """What both filters share: the budget schedule of one tick (``step``) and the read-outs.

    A subclass holds the state ``x``, ``y``, ``th`` and ``P`` in its own numbers (Q16.16 ints
    in ``FixedEkf``, floats in ``FloatEkf``) and supplies the arithmetic.
    """

    x: Any
    y: Any
    th: Any
    P: list[list[Any]]
    _ops: Any  # the arithmetic: _FIXED (Q16.16 ints) or FLOAT

    def __init__(self, config: EkfConfig) -> None:
        self.config = config
        self.credit = 0
        self.cycles_used = 0
        self.updates_applied = 0
        self.updates_rejected = 0
        # The map-consider state (decision 0930): C = cov(pose error, local map error) and
        # M = cov(local map error), both 3x3 in the filter's numbers; zero and never touched
        # in the seed's filter (map_follow 0), which then runs the seed's equations.
        self._consider = config.map_follow > 0
        # The gyro-bias consider parameter (decision 0956): U = cov(pose error, bias), W =
        # cov(map error, bias) (3-vectors), Pbb its variance; zero and never touched when
        # gyro_bias_var_crad2 is 0 (the seed's filter).
        self._bias = config.gyro_bias_var_crad2 > 0
        # Decision 0982: the updates' gain on the heading is zero (a consider state).
        self._hold_heading = config.heading_consider == 1
        # Decision 1000: a near hit ahead of the travel may mean a blocked body.
        self._contact = config.contact_range_mm > 0
        self.contact_ticks = 0  # ticks whose travel was taken as possibly blocked
        cost = config.cost
        self._update_cost = cost.update_cycles + (cost.consider_update_cycles
                                                  if self._consider or self._bias else 0)
        self.C: list[list[Any]] = []
        self.M: list[list[Any]] = []
        self.U: list[Any] = []
        self.W: list[Any] = []
        self.Pbb: Any = 0
        self._nis_sum: Any = 0  # the NIS (nu^2 / S) of every accepted update, summed

    def _start(self, c: Callable[[float], Any], zero: Any, x_cm: float, y_cm: float,
               theta_rad: float, sd_xy_cm: float, sd_theta_rad: float) -> None:
        """Set the initial state and the constants, each converted by `c` to own numbers."""
        self.x = c(x_cm)
        self.y = c(y_cm)
        self.th = c(_wrap_real(theta_rad) * CRAD_PER_RAD)
        # Squares as products: CPython's float ** calls libm's pow, which is not always x * x.
        var_xy = c(sd_xy_cm * sd_xy_cm)
        sd_th_crad = sd_theta_rad * CRAD_PER_RAD
        var_th = c(sd_th_crad * sd_th_crad)
        self.P = [[var_xy, zero, zero], [zero, var_xy, zero], [zero, zero, var_th]]
        self._zero = zero
        self._nis_sum = zero
        if self._consider:
            # The first map is drawn from the deployment pose: its error is the pose's.
            self.C = [row[:] for row in self.P]
            self.M = [row[:] for row in self.P]
        else:
            self.C = [[zero] * 3 for _ in range(3)]
            self.M = [[zero] * 3 for _ in range(3)]
        k = DerivedConstants.of(self.config)
        # The bias's error is independent of the deployment pose's (and of the first map).
        self.U = [zero, zero, zero]
        self.W = [zero, zero, zero]
        self.Pbb = c(k.bias_var) if self._bias else zero
        self._bias_walk = c(k.bias_walk)
        self._bias_gain = c(k.bias_gain)
        self._odom_scale = c(k.odom_scale)
        self._follow_k = c(k.follow)
        # 1 - follow exactly, in the filter's own numbers (not a second rounding of 1 - f)
        self._stay_k = c(1.0) - self._follow_k
        self._half = c(0.5)
        self._hundred = c(100.0)
        self._cell = c(k.cell)
        self._half_cell = c(k.surface)
        self._two_pi_crad = c(2 * math.pi * CRAD_PER_RAD)
        self._pi_crad = c(math.pi * CRAD_PER_RAD)
        self._odom_frac2 = c(k.odom_frac2)
        self._odom_floor = c(k.odom_floor)
        self._gyro_var = c(k.gyro_var)
        self._r_var = c(k.range_var)
        self._max_range = c(k.max_range)
        self._gate = c(GATE_CHI2_1DOF_99)
        floor_xy = c(k.floor_xy)
        self._p_floor = (floor_xy, floor_xy, c(k.floor_th))
        self._min_incidence = c(0.5)
        self._half_pi_crad = c(math.pi * CRAD_PER_RAD / 2)
        self._contact_range = c(k.contact_range)

    @staticmethod
    @abstractmethod
    def _real(v: Any) -> float:
        """Return one of the filter's numbers as a float."""

    @abstractmethod
    def _wrap(self, crad: Any) -> Any:
        """Return a heading in crad wrapped into [-pi_crad, pi_crad)."""

    @abstractmethod
    def predict(self, d_left_cm: float, d_right_cm: float, dtheta_rad: float,
                blocked: bool = False) -> None:
        """Propagate with this tick's wheel travel (cm) and gyro heading change (rad).

        ``blocked``: the travel may not have happened (decision 1000, ``_may_be_blocked``).
        """

    @abstractmethod
    def expected(self, beam_angle_rad: float, occupancy: OccupancyLookup, width_cells: int,
                 height_cells: int) -> Expected | None:
        """March the robot's own map along one beam from the estimate (None: not usable)."""

    @abstractmethod
    def _information(self, h: tuple[Any, Any, Any]) -> Any:
        """Return ``H P H^T`` of a beam's Jacobian row: the variance it can remove."""

    @abstractmethod
    def update_one(self, measured_cm: float, exp: Expected) -> bool:
        """Apply one scalar range update; return False if the innovation gate rejects it."""

    def nis_sum(self) -> float:
        """Return the sum of the NIS (nu^2 / S) of every accepted update, as a real."""
        return self._real(self._nis_sum)

    def consider_covariances(self) -> tuple[list[list[float]], list[list[float]]]:
        """Return (C, M) as reals: cov(pose error, map error) and cov(map error)."""
        f = self._real
        return ([[f(v) for v in row] for row in self.C], [[f(v) for v in row] for row in self.M])

    # ---- the map-consider filter (decision 0930), one form over the filter's arithmetic ----
    def _follow(self, a: Any, b: Any) -> None:
        """Propagate C and M over one tick; P is still the pre-predict covariance.

        The local map's error e_m follows the pose error e_x (the robot maps with its own
        estimate): e_m' = (1 - f) e_m + f e_x, while e_x' = F e_x + w with F = I + [[0, 0,
        a], [0, 0, b], [0, 0, 0]]. So, with A = (1 - f) C + f P: C' = F A and
        M' = (1 - f) ((1 - f) M + f C^T) + f A (its upper triangle, mirrored).
        """
        o = self._ops
        al, be = self._follow_k, self._stay_k
        add, mul = o.add, o.mul
        P, C, M = self.P, self.C, self.M
        A = [[add(mul(be, C[i][j]), mul(al, P[i][j])) for j in range(3)] for i in range(3)]
        nm = [[self._zero] * 3 for _ in range(3)]
        for i in range(3):
            for j in range(i, 3):
                bij = add(mul(be, M[i][j]), mul(al, C[j][i]))
                nm[i][j] = nm[j][i] = add(mul(be, bij), mul(al, A[i][j]))
        a2 = A[2]
        self.C = [[add(A[0][j], mul(a, a2[j])) for j in range(3)],
                  [add(A[1][j], mul(b, a2[j])) for j in range(3)],
                  [a2[0], a2[1], a2[2]]]
        self.M = nm
        self.cycles_used += self.config.cost.consider_predict_cycles

    def _bias_predict(self, a: Any, b: Any) -> None:
        """Add the gyro-bias consider terms to one predict (decision 0956).

        Called after P (and C, M) hold the predict without the bias; U and W are still
        the pre-predict ones. The heading error takes on g e_b per tick (g = 1 /
        BIAS_TICKS: e_b is the drift over BIAS_TICKS ticks), so with v = F U:
        P' += g (v e3^T + e3 v^T) + g^2 Pbb e3 e3^T, U' = v + g Pbb e3,
        W' = (1 - f) W + f U, C' += g e3 W'^T, Pbb' = Pbb + walk. The half tick of bias
        inside the predict's mid-heading (a g / 2 in x and y) is left out: it is below
        a thousandth of the heading term.
        """
        o = self._ops
        add, mul = o.add, o.mul
        g = self._bias_gain
        u, w, pbb = self.U, self.W, self.Pbb
        if self._consider:
            al, be = self._follow_k, self._stay_k
            w = [add(mul(be, w[i]), mul(al, u[i])) for i in range(3)]
            c2 = self.C[2]
            self.C[2] = [add(c2[j], mul(g, w[j])) for j in range(3)]
            self.W = w
        v0 = add(u[0], mul(a, u[2]))
        v1 = add(u[1], mul(b, u[2]))
        v2 = u[2]
        P = self.P
        g0, g1, g2 = mul(g, v0), mul(g, v1), mul(g, v2)
        P[0][2] = P[2][0] = add(P[0][2], g0)
        P[1][2] = P[2][1] = add(P[1][2], g1)
        P[2][2] = add(add(P[2][2], add(g2, g2)), mul(g, mul(g, pbb)))
        self.U = [v0, v1, add(v2, mul(g, pbb))]
        self.Pbb = add(pbb, self._bias_walk)

    def _update_consider(self, measured_cm: float, exp: Expected) -> bool:
        """One Schmidt (consider) update against a map whose error is the consider state.

        The range depends on the pose relative to the map, z = h(e_x - e_m) + v, so with
        d = (P - C) h and g = (M - C^T) h: S = h.d + h.g + R, K = d / S, P' = P - K d^T,
        C' = C + K g^T, and M is not updated (the map is considered, not estimated). With
        the gyro-bias consider parameter (decision 0956): U' = U - K h (U - W).
        """
        o = self._ops
        add, sub, mul, div = o.add, o.sub, o.mul, o.div
        nu = sub(o.const(measured_cm), exp.range_cm)
        h0, h1, h2 = exp.h
        P, C, M = self.P, self.C, self.M
        d = [add(add(mul(sub(P[i][0], C[i][0]), h0), mul(sub(P[i][1], C[i][1]), h1)),
                 mul(sub(P[i][2], C[i][2]), h2)) for i in range(3)]
        g = [add(add(mul(sub(M[i][0], C[0][i]), h0), mul(sub(M[i][1], C[1][i]), h1)),
                 mul(sub(M[i][2], C[2][i]), h2)) for i in range(3)]
        hd = add(add(mul(h0, d[0]), mul(h1, d[1])), mul(h2, d[2]))
        hg = add(add(mul(h0, g[0]), mul(h1, g[1])), mul(h2, g[2]))
        U, W = self.U, self.W
        s = add(add(hd, hg), self._r_var)
        # h (P - C - C^T + M) h^T is a variance (>= 0); rounding must not take S below the
        # sensor's own variance.
        if s < self._r_var:
            s = self._r_var
        self.cycles_used += self._update_cost
        nis = div(mul(nu, nu), s)
        if nis > self._gate:
            self.updates_rejected += 1
            return False
        k = [div(d[0], s), div(d[1], s), self._zero if self._hold_heading else div(d[2], s)]
        self.x = add(self.x, mul(k[0], nu))
        self.y = add(self.y, mul(k[1], nu))
        self.th = self._wrap(add(self.th, mul(k[2], nu)))
        new = [[sub(P[i][j], mul(k[i], d[j])) for j in range(3)] for i in range(3)]
        if self._hold_heading:
            self._mirror_heading(new)
        half = self._half
        for i in range(3):
            for j in range(i + 1, 3):
                m = mul(add(new[i][j], new[j][i]), half)
                new[i][j] = new[j][i] = m
        for i in range(3):
            if new[i][i] < self._p_floor[i]:
                new[i][i] = self._p_floor[i]
        self.P = new
        self.C = [[add(C[i][j], mul(k[i], g[j])) for j in range(3)] for i in range(3)]
        if self._bias:
            # cov(innovation, bias) = h (U - W): the bias is considered, not updated.
            q = add(add(mul(h0, sub(U[0], W[0])), mul(h1, sub(U[1], W[1]))),
                    mul(h2, sub(U[2], W[2])))
            self.U = [sub(U[i], mul(k[i], q)) for i in range(3)]
        self._nis_sum += nis  # unbounded: a plain int (float) sum, int64 in C
        self.updates_applied += 1
        return True

    @staticmethod
    def _mirror_heading(new: list[list[Any]]) -> None:
        """Make P - K v^T symmetric when the heading's gain is zero (decision 0982).

        The Schmidt update leaves the heading's row of P unchanged (its gain is zero) but
        changes the heading's column (the position rows' P_x,theta - k_x v_theta); the
        column is the right cross-covariance, so the row takes it before the symmetrising
        mean (which then leaves it as it is).
        """
        new[2][0] = new[0][2]
        new[2][1] = new[1][2]

    def pose(self) -> tuple[float, float, float]:
        """Return the estimate as reals: (x_cm, y_cm, theta_rad)."""
        f = self._real
        return f(self.x), f(self.y), f(self.th) / CRAD_PER_RAD

    def covariance(self) -> list[list[float]]:
        """Return P as reals, in cm^2, cm*crad and crad^2."""
        f = self._real
        return [[f(v) for v in row] for row in self.P]

    def _may_be_blocked(self, d_left_cm: float, d_right_cm: float, ranges_cm: Sequence[float],
                        hits: Sequence[bool], beam_angles_rad: Sequence[float]) -> bool:
        """Whether a hit nearer than contact_range_mm lies on a beam facing the travel.

        Decision 1000: the world refuses a step into an obstacle and the wheels then report
        the commanded travel. A beam faces the travel when it is within 90 degrees of the
        heading (driving forward) or of its reverse (backward); a beam at exactly 90
        degrees faces neither. Compared in the filter's own numbers (the C twin's).
        """
        o = self._ops
        travel = o.add(o.const(d_left_cm), o.const(d_right_cm))
        if travel == self._zero:
            return False
        forward = travel > self._zero
        quarter = self._half_pi_crad
        for hit, r_cm, ang in zip(hits, ranges_cm, beam_angles_rad, strict=True):
            if not hit or not o.const(r_cm) < self._contact_range:
                continue
            a = self._wrap(o.const(ang * CRAD_PER_RAD))
            a_abs = a if a >= self._zero else o.sub(self._zero, a)
            if (a_abs < quarter) if forward else (a_abs > quarter):
                return True
        return False

    # ---- one tick --------------------------------------------------------------------------
    def step(self, d_left_cm: float, d_right_cm: float, dtheta_rad: float,
             ranges_cm: Sequence[float], hits: Sequence[bool],
             beam_angles_rad: Sequence[float], occupancy: OccupancyLookup | None,
             width_cells: int = 0, height_cells: int = 0) -> int:
        """Run one 20 Hz tick: predict, then budgeted beam updates; return updates applied.

        Args:
            d_left_cm: left wheel travel this tick.
            d_right_cm: right wheel travel this tick.
            dtheta_rad: gyro heading change this tick.
            ranges_cm: measured ranges (one per beam).
            hits: whether each beam hit something.
            beam_angles_rad: beam directions relative to the heading.
            occupancy: ``occupancy(cx, cy)`` of the robot's own classified map, or None.
            width_cells: map width in coarse cells.
            height_cells: map height in coarse cells.
        """
        if not (len(ranges_cm) == len(hits) == len(beam_angles_rad)):
            raise LocalProtocolError("ranges_cm, hits and beam_angles_rad must have the same "
                                     f"length, got {len(ranges_cm)}, {len(hits)}, "
                                     f"{len(beam_angles_rad)}")
        cost = self.config.cost
        budget = self.config.cycle_budget
        self.credit = min(self.credit + budget, 2 * budget)
        before = self.cycles_used
        blocked = self._contact and self._may_be_blocked(d_left_cm, d_right_cm, ranges_cm,
                                                         hits, beam_angles_rad)
        if blocked:
            self.contact_ticks += 1
        self.predict(d_left_cm, d_right_cm, dtheta_rad, blocked)
        self.credit -= self.cycles_used - before
        if occupancy is None or self.config.k_max == 0:
            return 0
        upd = self._update_cost
        min_cost = cost.march_setup_cycles + upd
        if self.credit < min_cost:
            return 0  # save the credit: the update rate drops with the budget
        candidates: list[tuple[Any, int, Expected]] = []
        reserve = upd
        for k, (hit, ang) in enumerate(zip(hits, beam_angles_rad, strict=True)):
            if not hit:
                continue
            if self.credit - cost.march_setup_cycles < reserve:
                break
            exp = self.expected(ang, occupancy, width_cells, height_cells)
            spent = cost.march_setup_cycles + (exp.steps if exp else 1) * cost.march_step_cycles
            self.credit -= spent
            self.cycles_used += spent
            if exp is None:
                continue
            candidates.append((self._information(exp.h), k, exp))
        # Most informative first; ties by beam index so both filters pick the same beams.
        candidates.sort(key=lambda item: (-self._real(item[0]), item[1]))
        applied = 0
        for _, k, exp in candidates[: self.config.k_max]:
            if self.credit < upd:
                break
            self.credit -= upd
            if self.update_one(ranges_cm[k], exp):
                applied += 1
        return applied


class FloatEkf(_Ekf):
    """The same BA-EKF in float arithmetic: the reference for FixedEkf.

    Written over the ``FLOAT`` arithmetic object, operation for operation in FixedEkf's
    order (``o.add``, ``o.mul``, ...), so the two filters differ only by quantisation.

    Args:
        config: noise model and budget.
        x_cm: initial x.
        y_cm: initial y.
        theta_rad: initial heading.
        sd_xy_cm: initial position sd.
        sd_theta_rad: initial heading sd.
    """

    def __init__(self, config: EkfConfig, x_cm: float, y_cm: float, theta_rad: float,
                 sd_xy_cm: float = 0.5, sd_theta_rad: float = 0.01) -> None:
        super().__init__(config)
        self.ops = self._ops = ops = FLOAT
        self._start(ops.const, ops.zero, x_cm, y_cm, theta_rad, sd_xy_cm, sd_theta_rad)

    def pose_q16(self) -> tuple[int, int, int]:
        """Return the state rounded to Q16.16 (x_cm, y_cm, theta_crad), as FixedEkf does.

        The robot's packets and mapper take Q16.16 poses, so the float reference can stand
        in for the fixed filter in a whole run (the rounding is the packets', not the
        filter's).
        """
        return fx.from_float(self.x), fx.from_float(self.y), fx.from_float(self.th)

    @staticmethod
    def _real(v: Any) -> float:
        return FLOAT.to_float(v)

    # ---- helpers ---------------------------------------------------------------------------
    def _rad(self, crad: Any) -> Any:
        return self.ops.div(crad, self._hundred)

    def _wrap(self, crad: Any) -> Any:
        o = self.ops
        while crad >= self._pi_crad:
            crad = o.sub(crad, self._two_pi_crad)
        while crad < o.sub(o.zero, self._pi_crad):
            crad = o.add(crad, self._two_pi_crad)
        return crad

    # ---- predict ---------------------------------------------------------------------------
    def predict(self, d_left_cm: float, d_right_cm: float, dtheta_rad: float,
                blocked: bool = False) -> None:
        """Propagate with this tick's wheel travel (cm) and gyro heading change (rad)."""
        o = self.ops
        dl, dr = o.const(d_left_cm), o.const(d_right_cm)
        dth = o.const(dtheta_rad * CRAD_PER_RAD)
        ds = o.mul(o.mul(o.add(dl, dr), self._half), self._odom_scale)
        reported = ds
        if blocked:
            ds = o.zero  # a blocked body stays where it is (decision 1000)
        mid = o.add(self.th, o.mul(dth, self._half))
        c, s = o.cos(self._rad(mid)), o.sin(self._rad(mid))
        self.x = o.add(self.x, o.mul(ds, c))
        self.y = o.add(self.y, o.mul(ds, s))
        self.th = self._wrap(o.add(self.th, dth))
        a = o.sub(o.zero, o.div(o.mul(ds, s), self._hundred))  # dx/dtheta
        b = o.div(o.mul(ds, c), self._hundred)  # dy/dtheta
        if self._consider:
            self._follow(a, b)
        p = self.P
        p02, p12, p22 = p[0][2], p[1][2], p[2][2]
        n00 = o.add(o.add(p[0][0], o.mul(o.add(a, a), p02)), o.mul(o.mul(a, a), p22))
        n01 = o.add(o.add(o.add(p[0][1], o.mul(a, p12)), o.mul(b, p02)),
                    o.mul(o.mul(a, b), p22))
        n02 = o.add(p02, o.mul(a, p22))
        n11 = o.add(o.add(p[1][1], o.mul(o.add(b, b), p12)), o.mul(o.mul(b, b), p22))
        n12 = o.add(p12, o.mul(b, p22))
        abs_ds = o.abs(reported)
        var_ds = o.add(o.mul(o.mul(abs_ds, abs_ds), self._odom_frac2), self._odom_floor)
        if blocked:  # the travel is 0 or the reported one: its square as its variance
            var_ds = o.add(var_ds, o.mul(abs_ds, abs_ds))
        n00 = o.add(n00, o.mul(var_ds, o.mul(c, c)))
        n01 = o.add(n01, o.mul(var_ds, o.mul(c, s)))
        n11 = o.add(n11, o.mul(var_ds, o.mul(s, s)))
        n22 = o.add(p22, self._gyro_var)
        self.P = [[n00, n01, n02], [n01, n11, n12], [n02, n12, n22]]
        if self._bias:
            self._bias_predict(a, b)
        self.cycles_used += self.config.cost.predict_cycles

    # ---- measurement model -----------------------------------------------------------------
    def expected(self, beam_angle_rad: float, occupancy: OccupancyLookup, width_cells: int,
                 height_cells: int) -> Expected | None:
        """March the robot's own map along one beam from the estimate (None: not usable).

        Args:
            beam_angle_rad: beam direction relative to the heading.
            occupancy: ``occupancy(cx, cy)`` -> -1 free, 0 unknown, +1 occupied.
            width_cells: map width in coarse cells.
            height_cells: map height in coarse cells.
        """
        o = self.ops
        phi = self._wrap(o.add(self.th, o.const(beam_angle_rad * CRAD_PER_RAD)))
        c, s = o.cos(self._rad(phi)), o.sin(self._rad(phi))
        px = o.div(self.x, self._cell)  # position in cells
        py = o.div(self.y, self._cell)
        ix, iy = o.floor_int(px), o.floor_int(py)
        big = o.const(1e4)
        tiny = o.const(1e-4)
        step_x = 1 if c > o.zero else -1
        step_y = 1 if s > o.zero else -1
        if o.abs(c) > tiny:
            t_dx = o.div(o.one, o.abs(c))
            edge = o.const(ix + 1) if step_x > 0 else o.const(ix)
            t_mx = o.div(o.sub(edge, px), c)
        else:
            t_dx, t_mx = big, big
        if o.abs(s) > tiny:
            t_dy = o.div(o.one, o.abs(s))
            edge = o.const(iy + 1) if step_y > 0 else o.const(iy)
            t_my = o.div(o.sub(edge, py), s)
        else:
            t_dy, t_my = big, big
        limit = o.div(self._max_range, self._cell)
        steps = 0
        while True:
            steps += 1
            if t_mx < t_my:
                t, face = t_mx, 0
                ix += step_x
                t_mx = o.add(t_mx, t_dx)
            else:
                t, face = t_my, 1
                iy += step_y
                t_my = o.add(t_my, t_dy)
            if t > limit or not (0 <= ix < width_cells and 0 <= iy < height_cells):
                return None
            cls = occupancy(ix, iy)
            if cls > 0:
                break
            if cls == 0:  # an unknown cell: the wall behind it is not trustworthy
                return None
        # Only a flat face is a good local wall model: both cells beside the hit cell along
        # the face are occupied and the cells in front of them are free (no corner, no
        # stair step of a curved or diagonal surface).
        if face == 0:
            side = ((ix, iy - 1), (ix, iy + 1), (ix - step_x, iy - 1), (ix - step_x, iy + 1))
        else:
            side = ((ix - 1, iy), (ix + 1, iy), (ix - 1, iy - step_y), (ix + 1, iy - step_y))
        for n, (sx, sy) in enumerate(side):
            if not (0 <= sx < width_cells and 0 <= sy < height_cells):
                return None
            want_occ = n < 2
            if (occupancy(sx, sy) > 0) != want_occ:
                return None
        r = o.mul(t, self._cell)
        if face == 0:
            if o.abs(c) < self._min_incidence:
                return None
            # The surface lies somewhere inside the occupied cell: on average half a cell
            # behind the face the beam enters by (along the beam, 1/|cos| times that).
            r = o.add(r, o.div(self._half_cell, o.abs(c)))
            h = (o.sub(o.zero, o.div(o.one, c)), o.zero,
                 o.div(o.mul(r, s), o.mul(self._hundred, c)))
        else:
            if o.abs(s) < self._min_incidence:
                return None
            r = o.add(r, o.div(self._half_cell, o.abs(s)))
            h = (o.zero, o.sub(o.zero, o.div(o.one, s)),
                 o.sub(o.zero, o.div(o.mul(r, c), o.mul(self._hundred, s))))
        return Expected(r, h, steps)

    def _information(self, h: tuple[Any, Any, Any]) -> Any:
        o = self.ops
        pht = self._pht(h)
        return o.add(o.add(o.mul(h[0], pht[0]), o.mul(h[1], pht[1])), o.mul(h[2], pht[2]))

    def _pht(self, h: tuple[Any, Any, Any]) -> list[Any]:
        o = self.ops
        return [o.add(o.add(o.mul(self.P[i][0], h[0]), o.mul(self.P[i][1], h[1])),
                      o.mul(self.P[i][2], h[2])) for i in range(3)]

    def update_one(self, measured_cm: float, exp: Expected) -> bool:
        """Apply one scalar range update; return False if the innovation gate rejects it."""
        if self._consider or self._bias:
            return self._update_consider(measured_cm, exp)
        o = self.ops
        z = o.const(measured_cm)
        nu = o.sub(z, exp.range_cm)
        pht = self._pht(exp.h)
        hph = o.add(o.add(o.mul(exp.h[0], pht[0]), o.mul(exp.h[1], pht[1])),
                    o.mul(exp.h[2], pht[2]))
        s = o.add(hph, self._r_var)
        self.cycles_used += self.config.cost.update_cycles
        nis = o.div(o.mul(nu, nu), s)
        if nis > self._gate:
            self.updates_rejected += 1
            return False
        self._nis_sum += nis  # unbounded: a plain int (float) sum, int64 in C
        k = [o.div(pht[0], s), o.div(pht[1], s),
             o.zero if self._hold_heading else o.div(pht[2], s)]
        self.x = o.add(self.x, o.mul(k[0], nu))
        self.y = o.add(self.y, o.mul(k[1], nu))
        self.th = self._wrap(o.add(self.th, o.mul(k[2], nu)))
        new = [[o.sub(self.P[i][j], o.mul(k[i], pht[j])) for j in range(3)] for i in range(3)]
        if self._hold_heading:
            self._mirror_heading(new)
        # Keep P symmetric and its diagonal positive despite rounding.
        for i in range(3):
            for j in range(i + 1, 3):
                m = o.mul(o.add(new[i][j], new[j][i]), self._half)
                new[i][j] = new[j][i] = m
        # Floor the diagonal (adding to it keeps P positive definite): the map is quantised
        # to cells, so successive beams on the same wall share one error and the filter
        # must never claim to know the pose better than the lattice (uniform cell error:
        # cell^2 / 12).
        for i in range(3):
            if new[i][i] < self._p_floor[i]:
                new[i][i] = self._p_floor[i]
        self.P = new
        self.updates_applied += 1
        return True


def _wrap_real(theta: float) -> float:
    return (theta + math.pi) % (2 * math.pi) - math.pi


_SIGNED = tuple(v - 256 if v > 127 else v for v in range(256))  # int8 byte -> its value


class CellMap:
    """A classified map as the occupancy lookup: int8 cells as bytes, row-major [cy, cx].

    Callable like any ``OccupancyLookup`` (so every filter accepts it); ``FixedEkf`` instead
    reads ``cells`` directly in its map march, which is what makes it worth passing.

    Args:
        cells: ``width * height`` bytes, each an int8 class (-1 free, 0 unknown, +1 occupied),
            e.g. ``classified.tobytes()`` of an int8 [cy, cx] array. Not copied: the caller
            keeps it unchanged while a step runs.
        width: map width in coarse cells.
        height: map height in coarse cells.

    Raises:
        LocalProtocolError: ``cells`` is not ``width * height`` bytes long.
    """

    __slots__ = ("cells", "width", "height")

    def __init__(self, cells: bytes, width: int, height: int) -> None:
        if width < 0 or height < 0 or len(cells) != width * height:
            raise LocalProtocolError(f"CellMap: {len(cells)} bytes for a {width} x {height} map "
                                     f"(must be width * height)")
        self.cells = cells
        self.width = width
        self.height = height

    def __call__(self, cx: int, cy: int) -> int:
        """Return the class of cell (cx, cy): -1 free, 0 unknown, +1 occupied."""
        if not (0 <= cx < self.width and 0 <= cy < self.height):
            raise LocalProtocolError(f"CellMap: cell ({cx}, {cy}) is outside the "
                                     f"{self.width} x {self.height} map")
        return _SIGNED[self.cells[cy * self.width + cx]]


class _LookupCells:
    """A lookup callable read like ``CellMap.cells``: index ``cy * width + cx`` -> a byte.

    Lets ``FixedEkf`` run its one map march over any ``OccupancyLookup``: a class > 0 reads
    as 1 (occupied), 0 as 0 (unknown), < 0 as 255 (int8 -1, free). The march checks the
    bounds before every read and reads the cells in the same order as from bytes.
    """

    __slots__ = ("occupancy", "width")

    def __init__(self, occupancy: OccupancyLookup, width: int) -> None:
        self.occupancy = occupancy
        self.width = width

    def __getitem__(self, index: int) -> int:
        cy, cx = divmod(index, self.width)
        cls = self.occupancy(cx, cy)
        return 1 if cls > 0 else 0 if cls == 0 else 255


# The fixed-point primitives, bound once for the inlined forms below.
_add, _sub, _mul, _div = fx.add, fx.sub, fx.mul, fx.div
_const = fx.from_float
_SIN = fx.SIN_TABLE
_I32_MAX, _I32_MIN = fx.INT32_MAX, fx.INT32_MIN
_TWO_PI_Q, _SIN_OFFSET, _COS_OFFSET = fx.TWO_PI, fx.PI, fx.PI + fx.HALF_PI


class _FixedOps:
    """Q16.16 arithmetic as an object (FLOAT's interface): the shared consider equations."""

    add = staticmethod(fx.add)
    sub = staticmethod(fx.sub)
    mul = staticmethod(fx.mul)
    div = staticmethod(fx.div)
    const = staticmethod(fx.from_float)


_FIXED = _FixedOps()


class FixedEkf(_Ekf):
    """The BA-EKF in Q16.16 (ints): what the firmware runs, and its only Python form.

    ``netsim_protocol.fixed``'s functions are bound to module names, sin/cos read straight
    from ``fx.SIN_TABLE`` (the polynomial at every wrapped angle), saturating adds are written
    out where they repeat, and the map march reads a ``CellMap``'s bytes instead of calling
    a lookup per cell (decision 0701). ``firmware/src/ns_ekf.c`` is this class statement for
    statement; tests/firmware/ compares the two bit for bit, and tests/protocol/test_ekf.py
    pins its results and checks it against the float reference ``FloatEkf``.

    Args:
        config: noise model and budget.
        x_cm: initial x.
        y_cm: initial y.
        theta_rad: initial heading.
        sd_xy_cm: initial position sd.
        sd_theta_rad: initial heading sd.
    """

    def __init__(self, config: EkfConfig, x_cm: float, y_cm: float, theta_rad: float,
                 sd_xy_cm: float = 0.5, sd_theta_rad: float = 0.01) -> None:
        super().__init__(config)
        c = _const
        self._ops = _FIXED
        self._start(c, 0, x_cm, y_cm, theta_rad, sd_xy_cm, sd_theta_rad)
        # The C twin's integer form of from_float(mm / 10): mm * 6553.6 is never a tie, so
        # the two roundings agree; C needs no float for it.
        self._contact_range = (config.contact_range_mm * 65536 + 5) // 10
        self._beam_q: dict[float, int] = {}  # beam angle (rad) -> Q16.16 crad, a pure function
        self._big = c(1e4)
        self._tiny = c(1e-4)
        self._limit = _div(self._max_range, self._cell)

    @staticmethod
    def _real(v: Any) -> float:
        return fx.to_float(v)

    def pose_q16(self) -> tuple[int, int, int]:
        """Return the raw Q16.16 state (x_cm, y_cm, theta_crad)."""
        return self.x, self.y, self.th

    def _wrap(self, crad: Any) -> Any:
        # Into [-pi_crad, pi_crad) by whole turns. The C twin's saturating sub/add cannot
        # saturate here: crad >= pi_crad > 0 before a subtraction of 2 pi_crad, crad <
        # -pi_crad before an addition, so plain int arithmetic is the same.
        pi_c, two_pi_c = self._pi_crad, self._two_pi_crad
        while crad >= pi_c:
            crad -= two_pi_c
        while crad < -pi_c:
            crad += two_pi_c
        return crad

    def predict(self, d_left_cm: float, d_right_cm: float, dtheta_rad: float,
                blocked: bool = False) -> None:
        """Propagate with this tick's wheel travel (cm) and gyro heading change (rad)."""
        add, sub, mul, div = _add, _sub, _mul, _div
        half, hundred = self._half, self._hundred
        dl, dr = _const(d_left_cm), _const(d_right_cm)
        dth = _const(dtheta_rad * CRAD_PER_RAD)
        ds = mul(mul(add(dl, dr), half), self._odom_scale)
        reported = ds
        if blocked:
            ds = 0  # a blocked body stays where it is (decision 1000)
        mid = div(add(self.th, mul(dth, half)), hundred)
        c = _SIN[(mid + _COS_OFFSET) % _TWO_PI_Q]
        s = _SIN[(mid + _SIN_OFFSET) % _TWO_PI_Q]
        self.x = add(self.x, mul(ds, c))
        self.y = add(self.y, mul(ds, s))
        self.th = self._wrap(add(self.th, dth))
        a = sub(0, div(mul(ds, s), hundred))  # dx/dtheta
        b = div(mul(ds, c), hundred)  # dy/dtheta
        if self._consider:
            self._follow(a, b)
        p = self.P
        p02, p12, p22 = p[0][2], p[1][2], p[2][2]
        n00 = add(add(p[0][0], mul(add(a, a), p02)), mul(mul(a, a), p22))
        n01 = add(add(add(p[0][1], mul(a, p12)), mul(b, p02)), mul(mul(a, b), p22))
        n02 = add(p02, mul(a, p22))
        n11 = add(add(p[1][1], mul(add(b, b), p12)), mul(mul(b, b), p22))
        n12 = add(p12, mul(b, p22))
        abs_ds = reported if reported >= 0 else (-reported if reported > _I32_MIN else _I32_MAX)
        var_ds = add(mul(mul(abs_ds, abs_ds), self._odom_frac2), self._odom_floor)
        if blocked:  # the travel is 0 or the reported one: its square as its variance
            var_ds = add(var_ds, mul(abs_ds, abs_ds))
        n00 = add(n00, mul(var_ds, mul(c, c)))
        n01 = add(n01, mul(var_ds, mul(c, s)))
        n11 = add(n11, mul(var_ds, mul(s, s)))
        n22 = add(p22, self._gyro_var)
        self.P = [[n00, n01, n02], [n01, n11, n12], [n02, n12, n22]]
        if self._bias:
            self._bias_predict(a, b)
        self.cycles_used += self.config.cost.predict_cycles

    def expected(self, beam_angle_rad: float, occupancy: OccupancyLookup, width_cells: int,
                 height_cells: int) -> Expected | None:
        """March the robot's own map along one beam from the estimate (None: not usable).

        Args:
            beam_angle_rad: beam direction relative to the heading.
            occupancy: a ``CellMap`` (its bytes are read directly) or any lookup callable
                ``occupancy(cx, cy)`` -> -1 free, 0 unknown, +1 occupied (read through
                ``_LookupCells``: the same march, one call per cell read).
            width_cells: map width in coarse cells.
            height_cells: map height in coarse cells.
        """
        cells: bytes | _LookupCells
        if type(occupancy) is CellMap and occupancy.width == width_cells \
                and occupancy.height == height_cells:
            cells = occupancy.cells
        else:
            cells = _LookupCells(occupancy, width_cells)
        w, h = width_cells, height_cells
        add, sub, mul, div = _add, _sub, _mul, _div
        one = fx.ONE
        off = self._beam_q.get(beam_angle_rad)
        if off is None:
            off = self._beam_q[beam_angle_rad] = _const(beam_angle_rad * CRAD_PER_RAD)
        phi = div(self._wrap(add(self.th, off)), self._hundred)
        c = _SIN[(phi + _COS_OFFSET) % _TWO_PI_Q]
        s = _SIN[(phi + _SIN_OFFSET) % _TWO_PI_Q]
        cell = self._cell
        px = div(self.x, cell)  # position in cells
        py = div(self.y, cell)
        ix, iy = px >> fx.FRAC_BITS, py >> fx.FRAC_BITS
        big, tiny = self._big, self._tiny
        step_x = 1 if c > 0 else -1
        step_y = 1 if s > 0 else -1
        # |c| and |s| are at most ONE: their absolute value never saturates.
        abs_c = c if c >= 0 else -c
        abs_s = s if s >= 0 else -s
        if abs_c > tiny:
            t_dx = div(one, abs_c)
            t_mx = div(sub(fx.from_int(ix + 1 if step_x > 0 else ix), px), c)
        else:
            t_dx, t_mx = big, big
        if abs_s > tiny:
            t_dy = div(one, abs_s)
            t_my = div(sub(fx.from_int(iy + 1 if step_y > 0 else iy), py), s)
        else:
            t_dy, t_my = big, big
        limit = self._limit
        steps = 0
        while True:
            steps += 1
            if t_mx < t_my:
                t, face = t_mx, 0
                ix += step_x
                t_mx += t_dx
                if t_mx > _I32_MAX:
                    t_mx = _I32_MAX
                elif t_mx < _I32_MIN:
                    t_mx = _I32_MIN
            else:
                t, face = t_my, 1
                iy += step_y
                t_my += t_dy
                if t_my > _I32_MAX:
                    t_my = _I32_MAX
                elif t_my < _I32_MIN:
                    t_my = _I32_MIN
            if t > limit or not (0 <= ix < w and 0 <= iy < h):
                return None
            v = cells[iy * w + ix]
            if 0 < v < 128:  # occupied
                break
            if v == 0:  # an unknown cell: the wall behind it is not trustworthy
                return None
        # Only a flat face is a good local wall model: both cells beside the hit cell along
        # the face occupied and the two in front of them not (no corner, no stair step of a
        # curved or diagonal surface).
        if face == 0:
            side = ((ix, iy - 1), (ix, iy + 1), (ix - step_x, iy - 1), (ix - step_x, iy + 1))
        else:
            side = ((ix - 1, iy), (ix + 1, iy), (ix - 1, iy - step_y), (ix + 1, iy - step_y))
        for n, (sx, sy) in enumerate(side):
            if not (0 <= sx < w and 0 <= sy < h):
                return None
            if (0 < cells[sy * w + sx] < 128) != (n < 2):
                return None
        r = mul(t, cell)
        if face == 0:
            if abs_c < self._min_incidence:
                return None
            r = add(r, div(self._half_cell, abs_c))
            hj = (sub(0, div(one, c)), 0, div(mul(r, s), mul(self._hundred, c)))
        else:
            if abs_s < self._min_incidence:
                return None
            r = add(r, div(self._half_cell, abs_s))
            hj = (0, sub(0, div(one, s)), sub(0, div(mul(r, c), mul(self._hundred, s))))
        return Expected(r, hj, steps)

    def _information(self, h: tuple[Any, Any, Any]) -> Any:
        add, mul = _add, _mul
        p0, p1, p2 = self._pht(h)
        return add(add(mul(h[0], p0), mul(h[1], p1)), mul(h[2], p2))

    def _pht(self, h: tuple[Any, Any, Any]) -> list[Any]:
        add, mul = _add, _mul
        h0, h1, h2 = h
        return [add(add(mul(row[0], h0), mul(row[1], h1)), mul(row[2], h2)) for row in self.P]

    def update_one(self, measured_cm: float, exp: Expected) -> bool:
        """Apply one scalar range update; return False if the innovation gate rejects it."""
        if self._consider or self._bias:
            return self._update_consider(measured_cm, exp)
        add, sub, mul, div = _add, _sub, _mul, _div
        nu = sub(_const(measured_cm), exp.range_cm)
        h0, h1, h2 = exp.h
        pht = self._pht(exp.h)
        p0, p1, p2 = pht
        s = add(add(add(mul(h0, p0), mul(h1, p1)), mul(h2, p2)), self._r_var)
        self.cycles_used += self.config.cost.update_cycles
        nis = div(mul(nu, nu), s)
        if nis > self._gate:
            self.updates_rejected += 1
            return False
        self._nis_sum += nis  # unbounded: a plain int (float) sum, int64 in C
        k0, k1 = div(p0, s), div(p1, s)
        k2 = 0 if self._hold_heading else div(p2, s)
        self.x = add(self.x, mul(k0, nu))
        self.y = add(self.y, mul(k1, nu))
        self.th = self._wrap(add(self.th, mul(k2, nu)))
        P = self.P
        new = [[sub(P[i][j], mul(ki, pht[j])) for j in range(3)]
               for i, ki in enumerate((k0, k1, k2))]
        if self._hold_heading:
            self._mirror_heading(new)
        half = self._half
        for i in range(3):
            for j in range(i + 1, 3):
                m = mul(add(new[i][j], new[j][i]), half)
                new[i][j] = new[j][i] = m
        floor = self._p_floor
        for i in range(3):
            if new[i][i] < floor[i]:
                new[i][i] = floor[i]
        self.P = new
        self.updates_applied += 1
        return True


def nees(error: Sequence[float], covariance: Sequence[Sequence[float]]) -> float:
    """Normalised estimation error squared e^T P^-1 e of a 3-vector (for observers/tests).

    Args:
        error: estimate minus truth, in the filter's units (cm, cm, crad).
        covariance: the filter's P in the same units.
    """
    p = [[float(v) for v in row] for row in covariance]
    det = (p[0][0] * (p[1][1] * p[2][2] - p[1][2] * p[2][1])
           - p[0][1] * (p[1][0] * p[2][2] - p[1][2] * p[2][0])
           + p[0][2] * (p[1][0] * p[2][1] - p[1][1] * p[2][0]))
    if det <= 0:
        raise LocalProtocolError(f"nees: covariance is not positive definite (det {det})")
    inv = [[(p[(j + 1) % 3][(i + 1) % 3] * p[(j + 2) % 3][(i + 2) % 3]
             - p[(j + 1) % 3][(i + 2) % 3] * p[(j + 2) % 3][(i + 1) % 3]) / det
            for j in range(3)] for i in range(3)]
    e = [float(v) for v in error]
    # An explicit left-to-right sum (CPython 3.12+ compensates sum() of floats).
    total = 0.0
    for i in range(3):
        for j in range(3):
            total += e[i] * inv[i][j] * e[j]
    return total
