"""SINR capture against the summed interference, received power by hand, walls counted."""

import math

import numpy as np
import pytest

from netsim.engine import ArrayGeometry, LogDistance, WallRaster
from netsim.engine.links import GeometricLinks
from netsim.engine.loss import dbm_to_mw

from .helpers import outcomes, small_sim

# Each test runs on the compiled medium and on the reference (conftest.py, decision 0990).
pytestmark = pytest.mark.usefixtures("both_media")

# Free space at 1 m (40.05 dB), exponent 3, no shadowing, everyone heard, no carrier sense.
LOSS = LogDistance(sigma_db=0.0, floor_dbm=-200.0, cs_threshold_dbm=0.0)
# Receiver 0 at the origin; the wanted sender 1 at 2 m; interferers 2 and 3 at 5 m.
POS = [[0.0, 0.0], [2.0, 0.0], [0.0, 5.0], [0.0, -5.0]]
AIR_50B_US = 192 + 93 * 8  # an interferer's frame; the wanted one (station 1) is 200 B


def _hand_rssi_dbm(d_m, tx_dbm=0.0, walls=0, wall_db=0.0):
    """Received power as the radio reports it: PL(d) = 40.05 + 30 log10 d, quarter-dB steps."""
    exact = tx_dbm - (40.05 + 30.0 * math.log10(d_m)) - walls * wall_db
    return round(exact * 4.0) / 4.0


def test_received_power_and_sinr_by_hand():
    sim = small_sim(POS, loss=LOSS, capture_db=10.0, sensitivity_dbm=-94.0)
    ls = sim.medium.links.links(0, 0)
    assert ls.rx_list == [1, 2, 3]
    # 40.05 + 30 log10 2 = 49.0809 dB; 40.05 + 30 log10 5 = 61.0191 dB.
    assert _hand_rssi_dbm(2.0) == -49.0 and _hand_rssi_dbm(5.0) == -61.0
    wanted = sim.medium.links.links(1, 0)
    assert wanted.rssi_list[wanted.rx_list.index(0)] == -49.0
    for s in (2, 3):
        li = sim.medium.links.links(s, 0)
        assert li.rssi_list[li.rx_list.index(0)] == -61.0
    # Powers in mW: 10^(-4.9) and 10^(-6.1), with the project's exp to the last bits or so.
    p_w = wanted.power_mw_list()[wanted.rx_list.index(0)]
    assert p_w == pytest.approx(10 ** -4.9, rel=1e-14)
    assert sim.medium.noise_mw == pytest.approx(10 ** -10.4, rel=1e-14)  # -94 - 10 dBm
    # SINR with one interferer: 12 dB - 10 log10(1 + 10^-4.3) = 11.9998 dB >= 10: captured.
    # With two: -49 - 10 log10(2 x 10^-6.1 + 10^-10.4) = 8.9896 dB < 10: lost. The strongest
    # interferer alone (the old pairwise rule) would still leave 12 dB.
    p_i, noise = 10 ** -6.1, 10 ** -10.4
    one = 10 * math.log10(10 ** -4.9 / (noise + p_i))
    two = 10 * math.log10(10 ** -4.9 / (noise + 2 * p_i))
    assert one == pytest.approx(11.99978, abs=1e-5) and two == pytest.approx(8.98959, abs=1e-5)


def _run(sends, capture_db=10.0, sensitivity_dbm=-94.0):
    sim = small_sim(POS, loss=LOSS, capture_db=capture_db, sensitivity_dbm=sensitivity_dbm)
    for station, t_us in sends:
        sim.add_traffic(station, np.array([t_us]), bytes(200 if station == 1 else 50))
    sim.run(10_000)
    o = outcomes(sim)
    return [o[(fid, 0)] for fid in range(len(sends))]  # the outcome at receiver 0, by frame


def test_one_interferer_below_the_threshold_is_captured_over():
    # The wanted frame first, the interferer 100 us later: 12 dB of SINR keeps it.
    assert _run([(1, 0), (2, 100)]) == ["delivered", "collided"]


def test_two_interferers_each_below_the_threshold_sum_above_it_lose_the_frame():
    # Each interferer alone is 12 dB under the wanted frame (>= 10 dB: captured over), but
    # their sum is only 9 dB under it: the frame in progress is lost when the second arrives.
    assert _run([(1, 0), (2, 100), (3, 200)]) == ["collided", "collided", "collided"]
    # The interferers one after the other (no overlap between them): captured over both.
    assert _run([(1, 0), (2, 100), (3, 100 + AIR_50B_US)]) == ["delivered", "collided",
                                                              "collided"]


def test_a_late_strong_frame_takes_the_radio_over_the_summed_residue():
    # The interferer first: the wanted frame arriving later captures over one interferer and
    # not over two (each 12 dB under it, together 9 dB).
    assert _run([(2, 0), (1, 100)]) == ["collided", "delivered"]
    assert _run([(2, 0), (3, 50), (1, 100)]) == ["collided", "collided", "collided"]


def test_without_capture_every_overlap_loses_both():
    assert _run([(1, 0), (2, 100)], capture_db=None) == ["collided", "collided"]


def test_the_sensitivity_sets_the_noise_in_the_sinr():
    # Sensitivity -52 dBm with 10 dB capture: noise -62 dBm, so one interferer at -61 dBm
    # leaves -49 - 10 log10(10^-6.1 + 10^-6.2) = 8.47 dB < 10: lost; without noise, captured.
    assert _run([(1, 0), (2, 100)], sensitivity_dbm=-52.0) == ["collided", "collided"]
    assert _run([(1, 0), (2, 100)], sensitivity_dbm=None) == ["delivered", "collided"]


def test_dbm_to_mw_uses_the_project_exp_and_is_close_to_the_power_of_ten():
    x = np.array([-120.0, -94.0, -49.0, 0.0, 20.0])
    got = dbm_to_mw(x)
    np.testing.assert_allclose(got, 10.0 ** (x / 10.0), rtol=1e-14)


def _wall_geometry():
    # 2 m x 2 m at 10 cm: a block three cells thick at x 0.5..0.8 m, a one-cell pole at
    # x 1.2..1.3 m, both over every row.
    walls = np.zeros((20, 20), dtype=bool)
    walls[:, 5:8] = True
    walls[:, 12] = True
    pos = np.array([[0.25, 1.05], [1.05, 1.05], [1.85, 1.05], [0.25, 1.85]])
    return WallRaster(walls, 0.1), pos


def test_walls_are_counted_once_each_however_thick():
    raster, pos = _wall_geometry()
    assert raster.walls_crossed(pos[0], pos[1:]).tolist() == [1, 2, 0]
    assert raster.cells_crossed(pos[0], pos[1:]).tolist() == [3, 4, 0]


def test_per_wall_attenuation_on_the_link():
    raster, pos = _wall_geometry()
    model = LogDistance(sigma_db=0.0, floor_dbm=-200.0, wall_db_per_cell=0.0,
                        wall_db_per_wall=5.0)
    links = GeometricLinks(model, ArrayGeometry(pos, raster), np.random.default_rng(0))
    ls = links.links(0, 0)
    assert ls.rx_list == [1, 2, 3]
    d = np.hypot(*(pos[1:] - pos[0]).T)
    want = [_hand_rssi_dbm(float(d[k]), walls=w, wall_db=5.0) for k, w in enumerate([1, 2, 0])]
    assert ls.rssi_list == want
    # -(40.05 + 30 log10 0.8) - 5 = -42.1427 dB -> -42.25 (quarter-dB report, ties to even).
    assert want[0] == -42.25
