"""RSSI is reported quantised to RSSI_STEP_DB, from the project's own log10 and hypot."""

import numpy as np
from netsim_protocol import detmath as dm

from netsim.engine import ArrayGeometry, LogDistance, UnitDisk
from netsim.engine.links import GeometricLinks
from netsim.engine.loss import RSSI_STEP_DB, quantise_rssi
from netsim.engine.rng import Streams


def _pos(n=40, seed=3):
    return Streams(seed).generator(99, 0).random((n, 2)) * 12.0


def test_unit_disk_rssi_is_the_quantised_free_space_value():
    pos = _pos()
    links = GeometricLinks(UnitDisk(range_m=6.0), ArrayGeometry(pos), Streams(0).generator(99))
    seen = 0
    for s in range(len(pos)):
        ls = links.links(s, 0)
        for r, rssi in zip(ls.rx_list, ls.rssi_list, strict=True):
            d = dm.hypot(pos[r, 0] - pos[s, 0], pos[r, 1] - pos[s, 1])
            exact = -40.0 - 20.0 * dm.log10(max(d, 0.1))
            assert rssi == round(exact * 4.0) / 4.0  # Python's round: ties to even too
            seen += 1
    assert seen > 100


def test_log_distance_rssi_is_on_the_step_and_symmetric():
    pos = _pos(60, 5)
    model = LogDistance(sigma_db=6.0, floor_dbm=-150.0)
    links = GeometricLinks(model, ArrayGeometry(pos), Streams(1).generator(99))
    a, b = links.links(0, 0), links.links(9, 0)
    values = np.array(a.rssi_list)
    assert np.array_equal(values / RSSI_STEP_DB, np.rint(values / RSSI_STEP_DB))
    assert a.rssi_list[a.rx_list.index(9)] == b.rssi_list[b.rx_list.index(0)]


def test_log_distance_decodes_on_the_exact_value_and_reports_the_step():
    pos = _pos(30, 7)
    model = LogDistance(sigma_db=0.0, per50_dbm=-70.0, per_width_db=3.0, floor_dbm=-150.0)
    ls = GeometricLinks(model, ArrayGeometry(pos), Streams(2).generator(99)).links(0, 0)
    assert ls.p_ok is not None and len(ls.rx_list) > 10
    for r, rssi, p in zip(ls.rx_list, ls.rssi_list, ls.p_ok.tolist(), strict=True):
        d = dm.hypot(pos[r, 0] - pos[0, 0], pos[r, 1] - pos[0, 1])
        exact = model.tx_power_dbm - (model.pl_d0_db + 10.0 * model.exponent
                                      * dm.log10(max(d, 0.01) / model.d0_m))
        assert rssi == round(exact * 4.0) / 4.0
        assert p == 1.0 / (1.0 + dm.exp(-(exact - model.per50_dbm) / model.per_width_db))


def test_quantise_rounds_half_to_even_and_keeps_steps():
    x = np.array([-60.125, -60.375, -59.99, -60.0, -0.0625, 12.3])
    assert quantise_rssi(x).tolist() == [-60.0, -60.5, -60.0, -60.0, -0.0, 12.25]
