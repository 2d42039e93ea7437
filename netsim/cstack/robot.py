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
from netsim.cstack.fields import CField, fill
from netsim.cstack.tfc import TfcReads

_Q16_CONSTANTS = ("odom_frac2", "odom_floor", "gyro_var", "range_var", "max_range", "cell",
                  "surface", "floor_xy", "floor_th", "follow", "odom_scale", "bias_var",
                  "bias_walk")
_COST_FIELDS = ("predict_cycles", "march_setup_cycles", "march_step_cycles", "update_cycles",
                "consider_predict_cycles", "consider_update_cycles")


def ekf_config_q(config: EkfConfig) -> Any:
    """Convert an EkfConfig once to the C filter's Q16.16/int config (as FixedEkf does)."""
    c = need_lib()
    if config.k_max > c.NS_CFG_EKF_MAX_UPDATES:
        raise LocalProtocolError(f"EkfConfig.k_max must be <= {c.NS_CFG_EKF_MAX_UPDATES} for "
                                 f"the firmware stack, got {config.k_max}")
    cfg = ffi.new("ns_ekf_config_t *")
    # the constants FixedEkf rounds, from the one definition, each as <name>_q in Q16.16
    fill(cfg, DerivedConstants.of(config), _Q16_CONSTANTS, fx.from_float, suffix="_q")
    fill(cfg, config, ("k_max", "cycle_budget", "heading_consider", "contact_range_mm"))
    fill(cfg.cost, config.cost, _COST_FIELDS)
    return cfg


class FirmwareEkf:
    """Read access to the C filter inside an ns_robot_t (what observers read of FixedEkf)."""

    __slots__ = ("_e", "config")

    def __init__(self, ekf_cdata: Any, config: EkfConfig) -> None:
        self._e = ekf_cdata
        self.config = config

    cycles_used = CField("_e", int, "Cycles charged by the cost model so far.")
    credit = CField("_e", int, "The cycle credit left.")
    updates_applied = CField("_e", int, "Beam updates applied so far.")
    updates_rejected = CField("_e", int, "Beam updates the gate rejected so far.")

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

    def nis_sum(self) -> float:
        """Return the sum of the NIS of every accepted update, as a real (FixedEkf's)."""
        return fx.to_float(int(self._e.nis_sum_q))

    def consider_covariances(self) -> tuple[list[list[float]], list[list[float]]]:
        """Return (C, M) as reals (FixedEkf.consider_covariances)."""
        e = self._e
        return ([[fx.to_float(int(e.c[i][j])) for j in range(3)] for i in range(3)],
                [[fx.to_float(int(e.m[i][j])) for j in range(3)] for i in range(3)])

    def covariance_q16(self) -> list[list[int]]:
        """Return P raw (Q16.16)."""
        return [[int(self._e.p[i][j]) for j in range(3)] for i in range(3)]


class FirmwareTfcView(TfcReads):
    """Read access to the C controller inside an ns_robot_t (what observers read of Tfc)."""

    __slots__ = ("_tfc", "config")

    def __init__(self, tfc_cdata: Any, config: TfcConfig) -> None:
        self._tfc = tfc_cdata
        self.config = config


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
