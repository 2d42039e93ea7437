"""The C filter's default configuration is EkfConfig() as Python converts it.

`ns_ekf_config_default` (firmware/src/ns_ekf.c) writes the Q16.16 constants as literals, for a
robot that runs the default filter without Python (port/esp_idf/example); they must be what
`netsim.cstack.robot.ekf_config_q` makes of `EkfConfig()`, field for field, or the robot and
the simulator run different filters.
"""

from __future__ import annotations

import pytest
from netsim_protocol.ekf import EkfConfig

from netsim.cstack.binding import ffi, need_lib
from netsim.cstack.robot import ekf_config_q

FIELDS = ("odom_frac2_q", "odom_floor_q", "gyro_var_q", "range_var_q", "max_range_q", "cell_q",
          "surface_q", "floor_xy_q", "floor_th_q", "follow_q", "odom_scale_q", "bias_var_q",
          "bias_walk_q", "k_max", "heading_consider", "contact_range_mm", "cycle_budget")
COST = ("predict_cycles", "march_setup_cycles", "march_step_cycles", "update_cycles",
        "consider_predict_cycles", "consider_update_cycles")


@pytest.mark.parametrize("max_range_cm", [30.0, 45.5])
def test_c_default_config_is_the_python_default(max_range_cm):
    lib = need_lib()
    want = ekf_config_q(EkfConfig(max_range_cm=max_range_cm))
    got = ffi.new("ns_ekf_config_t *")
    assert lib.ns_ekf_config_default(got, want.max_range_q) == lib.NS_OK
    assert {f: getattr(got, f) for f in FIELDS} == {f: getattr(want, f) for f in FIELDS}
    assert {f: getattr(got.cost, f) for f in COST} == {f: getattr(want.cost, f) for f in COST}
    assert lib.ns_ekf_config_default(got, 0) == lib.NS_ERR_ARG
