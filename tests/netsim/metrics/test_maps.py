import math

import numpy as np
import pytest

from netsim.errors import UsageError
from netsim.metrics.maps import (
    MapSeries,
    consensus_time,
    coverage,
    disagreement,
    iou,
    tfrr,
)
from netsim.metrics.meters import (
    EnergyConfig,
    EnergyMeter,
    MaskMeter,
    TrafficMeter,
    collisions_per_robot_hour,
    espnow_airtime_us,
)
from netsim.metrics.truth import build_truth, lattice_classes, map_tiles

from .walled_arena import walled_arena


def small_arena():
    # 32 x 32 cm at 1 cm: 2 cm walls, one 1 cm pole at (10.5, 10.5) cm, a thick 8 x 8 block.
    return walled_arena(32, 20)


def test_truth_on_the_lattice():
    a = small_arena()
    assert map_tiles(a) == (2, 2)
    cls = lattice_classes(a)
    assert cls.shape == (16, 16)
    assert cls[5, 5] == 1  # the pole's coarse cell
    assert cls[3, 3] == -1
    t = build_truth(a, np.array([[0.05, 0.05]]))
    assert t.thin[5, 5]
    assert not t.thin[12, 12]  # inside the block: not observable, not thin
    assert t.observable_occ[10, 12] and not t.thin[10, 12]  # block face: 4 cells wide
    assert t.thin[0, 5]  # the 2 cm outer wall is a thin feature (1 coarse cell)
    assert not t.reachable[12, 12]


def test_iou_coverage_tfrr_of_perfect_and_empty_maps():
    t = build_truth(small_arena(), np.array([[0.05, 0.05]]))
    perfect = np.where(t.eval_mask, t.cls, 0).astype(np.int8)
    assert iou(perfect, t) == (1.0, 1.0, 1.0)
    assert coverage(perfect, t) == 1.0
    assert tfrr(perfect, t) == 1.0
    empty = np.zeros_like(perfect)
    assert iou(empty, t)[0] == 0.0 and coverage(empty, t) == 0.0 and tfrr(empty, t) == 0.0
    eroded = perfect.copy()
    eroded[5, 5] = -1  # the pole carved away
    assert tfrr(eroded, t) == pytest.approx(1 - 1 / np.count_nonzero(t.thin))
    with pytest.raises(UsageError, match="shape"):
        iou(np.zeros((3, 3), dtype=np.int8), t)


def test_disagreement_and_consensus():
    a = np.array([[-1, 1, 0]], dtype=np.int8)
    b = np.array([[1, 1, -1]], dtype=np.int8)
    mask = np.ones((1, 3), dtype=bool)
    assert disagreement([a, b], mask) == (2, 1)
    assert disagreement([a, a], mask) == (0, 0)
    assert consensus_time([1, 2, 3, 4], [5, 0, 3, 0]) == 4
    assert consensus_time([1, 2, 3], [5, 0, 0]) == 2
    assert consensus_time([1, 2], [0, 1]) is None


def test_map_series_records_changes():
    t = build_truth(small_arena(), np.array([[0.05, 0.05]]))
    s = MapSeries()
    m = np.zeros(t.cls.shape, dtype=np.int8)
    s.sample(1.0, [m, m], t)
    s.sample(2.0, [m, m], t)
    m2 = m.copy()
    m2[3, 3] = -1
    s.sample(3.0, [m2, m], t)
    assert s.changed == [True, False, True]
    assert s.differing_cells == [0, 0, 1]
    assert s.consensus_time_s() is None


def test_traffic_and_collisions():
    tr = TrafficMeter(2)
    tr.sent(0, 100)
    tr.sent(1, 50)
    tr.sent(1, 30)
    assert tr.bytes_per_packet() == 60
    assert tr.bytes_per_s_per_robot(2.0) == 45
    assert collisions_per_robot_hour(np.array([1, 3]), 1800) == 4.0
    with pytest.raises(UsageError, match="duration_s"):
        collisions_per_robot_hour(np.array([1]), 0)


def test_mask_precision_recall():
    m = MaskMeter()
    masked = np.array([True, True, False, False])
    hit = np.array([True, True, True, False])
    who = np.array([3, -1, 2, 4])  # beam 3 hit robot 4 in truth but the return dropped
    m.add(masked, hit, who)
    assert (m.true_pos, m.false_pos, m.false_neg) == (1, 1, 1)
    assert m.precision() == 0.5 and m.recall() == 0.5
    assert math.isnan(MaskMeter().precision())


def test_airtime_matches_the_hand_formula():
    # 110 B at 1 Mbps: 192 us preamble + (43 + 110) * 8 us.
    assert espnow_airtime_us(110) == 192 + 153 * 8


def test_energy_model_accounts_each_component():
    cfg = EnergyConfig(cpu_active_ma=40, cpu_idle_ma=20, tx_ma=300, rx_ma=100, listen_ma=80,
                       motor_ma_at_vmax=100, v_max_m_s=0.1, battery_mah=1.0)
    e = EnergyMeter(1, cfg)
    # 0.05 s tick: 12e6 cycles = 0.05 s busy; 10 ms TX, 5 ms RX; half speed.
    e.tick(0.05, np.array([12e6]), np.array([10_000.0]), np.array([5_000.0]), np.array([0.05]))
    assert e.charge_mas["cpu"][0] == pytest.approx(0.05 * 40)
    assert e.charge_mas["tx"][0] == pytest.approx(0.01 * 300)
    assert e.charge_mas["rx"][0] == pytest.approx(0.005 * 100 + 0.035 * 80)
    assert e.charge_mas["motor"][0] == pytest.approx(0.05 * 50)
    e.sample(0.05)
    total = 2.0 + 3.0 + 3.3 + 2.5
    assert e.soc[-1][0] == pytest.approx(1 - total / 3600 / 1.0)
    with pytest.raises(UsageError, match="battery_mah"):
        EnergyConfig(battery_mah=0)
