"""Read views and config converters of the C robot (firmware/src/ns_robot.c).

`FirmwareEkf`, `FirmwareTfcView` and `FirmwareTableView` give observers the reads they make
of `FixedEkf`, `Tfc` and `NeighbourTable` on the C structs inside an `ns_robot_t`;
`ekf_config_q` converts an EkfConfig to the C filter's Q16.16 config once. The agent that
drives the C robot is `netsim.agents.firmware.FirmwareRobotAgent`.
"""

from __future__ import annotations

from typing import Any

from netsim_protocol import fixed as fx
from netsim_protocol.ekf import CRAD_PER_RAD, DerivedConstants, EkfConfig
from netsim_protocol.errors import LocalProtocolError
from netsim_protocol.tfc import TfcConfig

from netsim.cstack.binding import ffi, need_lib


def ekf_config_q(config: EkfConfig) -> Any:
    """Convert an EkfConfig once to the C filter's Q16.16/int config (as FixedEkf does)."""
    c = need_lib()
    q = fx.from_float
    if config.k_max > c.NS_CFG_EKF_MAX_UPDATES:
        raise LocalProtocolError(f"EkfConfig.k_max must be <= {c.NS_CFG_EKF_MAX_UPDATES} for "
                                 f"the firmware stack, got {config.k_max}")
    cfg = ffi.new("ns_ekf_config_t *")
    k = DerivedConstants.of(config)  # the constants FixedEkf rounds, from the one definition
    cfg.odom_frac2_q = q(k.odom_frac2)
    cfg.odom_floor_q = q(k.odom_floor)
    cfg.gyro_var_q = q(k.gyro_var)
    cfg.range_var_q = q(k.range_var)
    cfg.max_range_q = q(k.max_range)
    cfg.cell_q = q(k.cell)
    cfg.surface_q = q(k.surface)
    cfg.floor_xy_q = q(k.floor_xy)
    cfg.floor_th_q = q(k.floor_th)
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
        """Frontier searches started so far."""
        return int(self._t.searches)


class FirmwareTableView:
    """Read access to the C neighbour table inside an ns_robot_t (NeighbourTable's reads)."""

    __slots__ = ("_table", "_out", "_n")

    def __init__(self, table_cdata: Any) -> None:
        self._table = table_cdata
        self._out = ffi.new("ns_nbr_pos_t[]", need_lib().NS_CFG_TFC_MAX_NEIGHBOURS)
        self._n = ffi.new("size_t *")

    def positions_cm(self, now_ms: int) -> list[tuple[int, int, int]]:
        """Return (sender_id, x_cm, y_cm) of fresh entries, in id order."""
        c = need_lib()
        if c.ns_nbr_positions(self._table, now_ms & 0xFFFFFFFF, self._out,
                              c.NS_CFG_TFC_MAX_NEIGHBOURS, self._n) != c.NS_OK:
            raise LocalProtocolError("ns_nbr_positions failed")
        out = self._out
        return [(int(out[i].id), int(out[i].x_cm), int(out[i].y_cm)) for i in range(self._n[0])]
