"""Who hears what: half-duplex, collisions at each receiver, hidden terminals, capture."""

import numpy as np
import pytest

from netsim.engine import LogDistance, UnitDisk

from .helpers import outcomes, small_sim

# Each test runs on the compiled medium and on the reference (conftest.py, decision 0990).
pytestmark = pytest.mark.usefixtures("both_media")

LINE = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]  # 0 - 1 - 2 with range 1.5: 0 and 2 hidden


def test_lone_frame_is_delivered_to_everyone_in_range_and_nobody_else():
    sim = small_sim(LINE)
    sim.add_traffic(1, np.array([100]), bytes(50))
    sim.run(10_000)
    assert outcomes(sim) == {(0, 0): "delivered", (0, 2): "delivered"}
    f = sim.frames_df()
    assert f.loc[0, "start_us"] == 100 and f.loc[0, "airtime_us"] == 192 + 93 * 8
    assert f.loc[0, "n_delivered"] == 2


def test_hidden_terminals_collide_at_the_middle_only():
    sim = small_sim(LINE)
    sim.add_traffic(0, np.array([0]), bytes(50))
    sim.add_traffic(2, np.array([300]), bytes(50))
    sim.run(10_000)
    assert outcomes(sim) == {(0, 1): "collided", (1, 1): "collided"}


def test_half_duplex_a_transmitting_radio_receives_nothing():
    sim = small_sim([[0.0, 0.0], [1.0, 0.0], [0.5, 0.5]])
    sim.add_traffic(0, np.array([0]), bytes(50))
    sim.add_traffic(1, np.array([300]), bytes(50))  # starts while receiving frame 0
    sim.run(10_000)
    o = outcomes(sim)
    assert o[(0, 1)] == "rx_busy_tx"  # 1 switched to TX during frame 0
    assert o[(1, 0)] == "rx_busy_tx"  # 0 was still transmitting when frame 1 began
    assert o[(0, 2)] == "collided" and o[(1, 2)] == "collided"


def test_back_to_back_frames_do_not_overlap():
    sim = small_sim(LINE)
    air = 192 + 93 * 8
    sim.add_traffic(0, np.array([0]), bytes(50))
    sim.add_traffic(2, np.array([air]), bytes(50))  # starts exactly when frame 0 ends
    sim.run(10_000)
    assert outcomes(sim)[(0, 1)] == "delivered"
    assert outcomes(sim)[(1, 1)] == "delivered"


def test_capture_the_stronger_frame_survives():
    # Receiver 1 at 1 m from 0 and 30 m from 2: ~44 dB apart with exponent 3, no shadowing.
    pos = [[0.0, 0.0], [1.0, 0.0], [31.0, 0.0]]
    loss = LogDistance(sigma_db=0.0, floor_dbm=-200.0)
    sim = small_sim(pos, loss=loss, capture_db=10.0)
    sim.add_traffic(2, np.array([0]), bytes(50))
    sim.add_traffic(0, np.array([200]), bytes(50))
    sim.run(10_000)
    o = outcomes(sim)
    assert o[(1, 1)] == "delivered"  # strong late frame captures the receiver
    assert o[(0, 1)] == "collided"
    no_cap = small_sim(pos, loss=loss)
    no_cap.add_traffic(2, np.array([0]), bytes(50))
    no_cap.add_traffic(0, np.array([200]), bytes(50))
    no_cap.run(10_000)
    assert outcomes(no_cap)[(1, 1)] == "collided"


def test_log_distance_per_curve_loses_far_frames_as_below_sensitivity():
    pos = [[0.0, 0.0], [2.0, 0.0], [100.0, 0.0]]
    loss = LogDistance(sigma_db=0.0, per50_dbm=-90.0, floor_dbm=-130.0)
    sim = small_sim(pos, loss=loss)
    sim.add_traffic(0, np.arange(200) * 5000, bytes(20))
    sim.run(2_000_000)
    r = sim.receptions_df()
    near = r[r.receiver == 1].outcome.value_counts()
    far = r[r.receiver == 2].outcome.value_counts()
    assert near["delivered"] == 200  # -49 dBm: PER ~ 0
    # -100 dBm, 10 dB under the 50 % point with a 1 dB width: PER 0.99995 per frame.
    assert far["below_sensitivity"] == 200


def test_per_rate_matches_the_logistic_curve():
    pos = [[0.0, 0.0], [46.4, 0.0]]  # 40.05 + 30 log10(46.4) = 90.05 dB: rssi = per50
    loss = LogDistance(sigma_db=0.0, per50_dbm=-90.0, floor_dbm=-130.0, per_width_db=2.0)
    sim = small_sim(pos, loss=loss)
    sim.add_traffic(0, np.arange(4000) * 3000, bytes(20))
    sim.run(20_000_000)
    r = sim.receptions_df()
    rssi = float(r.rssi_dbm.iloc[0])
    expected = 1.0 / (1.0 + np.exp(-(rssi + 90.0) / 2.0))
    got = float((r.outcome == "delivered").mean())
    assert abs(got - expected) < 4 * np.sqrt(expected * (1 - expected) / 4000)


def test_walls_cut_unit_disk_links():
    from netsim.engine import ArrayGeometry, EngineConfig, MacConfig, Simulation, WallRaster

    walls = np.zeros((10, 10), dtype=bool)
    walls[:, 5] = True  # a vertical wall at x in [0.5, 0.6)
    pos = np.array([[0.2, 0.5], [0.9, 0.5], [0.2, 0.9]])
    geo = ArrayGeometry(pos, WallRaster(walls, 0.1))
    sim = Simulation(EngineConfig(mac=MacConfig("aloha"), loss=UnitDisk(2.0)), geo, [None] * 3)
    sim.add_traffic(0, np.array([0]), bytes(10))
    sim.run(10_000)
    assert set(outcomes(sim)) == {(0, 2)}


def test_wall_cells_crossed_counts_each_cell_once():
    from netsim.engine import WallRaster

    walls = np.zeros((4, 10), dtype=bool)
    walls[:, 3] = True
    walls[:, 4] = True
    walls[:, 7] = True
    w = WallRaster(walls, 1.0)
    got = w.cells_crossed(np.array([0.5, 1.5]), np.array([[9.5, 1.5], [2.5, 1.5], [5.5, 1.5]]))
    assert got.tolist() == [3, 0, 2]


def test_grid_index_finds_the_same_neighbours_as_brute_force():
    from netsim.engine.geometry import GridIndex

    rng = np.random.default_rng(0)
    pos = rng.uniform(0, 20, (300, 2))
    idx = GridIndex(pos, 3.0)
    for i in range(0, 300, 7):
        d = np.hypot(*(pos - pos[i]).T)
        brute = set(np.flatnonzero(d <= 3.0).tolist())
        cand = set(idx.candidates(i).tolist())
        assert brute <= cand


def test_links_follow_moving_robots_exactly():
    # Link sets must equal a brute-force recomputation after every move, whether or not the
    # spatial index was rebuilt (its cells carry a slack).
    from netsim.engine import ArrayGeometry
    from netsim.engine.links import GeometricLinks

    rng = np.random.default_rng(3)
    pos = rng.uniform(0, 30, (80, 2))
    geo = ArrayGeometry(pos)
    links = GeometricLinks(UnitDisk(3.0, cs_range_m=4.0), geo, rng)
    for step in range(40):
        pos = pos + rng.normal(0, 0.05 if step % 10 else 2.0, pos.shape)
        geo.set_positions(pos)
        for s in range(0, 80, 3):
            d = np.hypot(*(pos - pos[s]).T)
            ls = links.links(s, 0)
            want_rx = [i for i in range(80) if i != s and d[i] <= 3.0]
            want_cs = [i for i in range(80) if i != s and d[i] <= 4.0]
            assert ls.rx_list == want_rx and ls.cs_list == want_cs
    assert 1 < links.index_builds < 40


def test_shadowing_is_symmetric_normal_and_seeded():
    import warnings

    from netsim.engine import ArrayGeometry
    from netsim.engine.links import GeometricLinks
    from netsim.engine.loss import pair_normals

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        z = np.concatenate([pair_normals(42, i, np.arange(i + 1, 400)) for i in range(400)])
    assert abs(z.mean()) < 0.01 and abs(z.std() - 1.0) < 0.01
    assert abs(np.mean(np.abs(z) > 1.96) - 0.05) < 0.003
    pos = np.random.default_rng(0).uniform(0, 40, (60, 2))
    model = LogDistance(sigma_db=6.0, floor_dbm=-150.0)
    a = GeometricLinks(model, ArrayGeometry(pos), np.random.default_rng(1))
    b = GeometricLinks(model, ArrayGeometry(pos), np.random.default_rng(2))
    la, lb = a.links(0, 0), a.links(9, 0)
    assert la.rssi_list[la.rx_list.index(9)] == lb.rssi_list[lb.rx_list.index(0)]
    assert a.links(0, 0).rssi_list != b.links(0, 0).rssi_list  # another seed, other shadowing
    d = np.hypot(*(pos[la.rx] - pos[0]).T)
    mean_rssi = -(40.05 + 30 * np.log10(d))
    dev = np.asarray(la.rssi_list) - mean_rssi
    # Clipped at 3 sigma, plus half the reported quarter-dB step.
    assert 3.0 < dev.std() < 9.0 and np.abs(dev).max() <= 18.0 + 0.125 + 1e-9


def test_capture_over_the_residue_of_a_collision():
    # Two weak frames collide at receiver 1; a strong frame arriving while their energy is
    # still present captures the radio when capture is on, and collides when it is off.
    pos = [[0.0, 0.0], [1.0, 0.0], [31.0, 0.0], [1.0, 30.0]]
    loss = LogDistance(sigma_db=0.0, floor_dbm=-200.0, cs_threshold_dbm=0.0)
    for capture, want in ((10.0, "delivered"), (None, "collided")):
        sim = small_sim(pos, loss=loss, capture_db=capture)
        sim.add_traffic(2, np.array([0]), bytes(50))
        sim.add_traffic(3, np.array([100]), bytes(50))
        sim.add_traffic(0, np.array([300]), bytes(50))
        sim.run(10_000)
        o = outcomes(sim)
        assert o[(0, 1)] == "collided" and o[(1, 1)] == "collided"
        assert o[(2, 1)] == want


def test_batched_unit_disk_sets_equal_the_per_sender_ones_bit_for_bit():
    # GeometricLinks works out every sender's set at once for a unit disk (one all-pairs pass
    # per geometry version); it must equal _compute (grid index + per-sender wall sampling)
    # to the last bit of every RSSI, with walls cutting some links, as the robots move.
    from netsim.engine import ArrayGeometry
    from netsim.engine.geometry import WallRaster
    from netsim.engine.links import GeometricLinks

    rng = np.random.default_rng(11)
    walls = WallRaster(rng.random((120, 150)) < 0.02, 0.01, (-0.2, -0.1))
    pos = rng.uniform(0, 1.3, (60, 2))
    pos[:3] = pos[3]  # coincident stations (d = 0)
    geo = ArrayGeometry(pos, walls)
    links = GeometricLinks(UnitDisk(0.5, cs_range_m=0.6), geo, rng)
    cut = 0
    for _ in range(8):
        pos = pos + rng.normal(0, 0.02, pos.shape)
        geo.set_positions(pos)
        links.links(0, 0)  # the version's batch
        for s in range(len(pos)):
            got, want = links._cache[s], links._compute(s)
            assert got.rx_list == want.rx_list and got.cs_list == want.cs_list
            assert got.rssi_dbm.tobytes() == want.rssi_dbm.tobytes()
            assert got.rx.dtype == want.rx.dtype and got.cs.dtype == want.cs.dtype
            d = np.hypot(*(pos - pos[s]).T)
            cut += int(np.sum((d <= 0.6) & (np.arange(len(pos)) != s))) - len(want.cs_list)
    assert cut > 0  # the walls did cut links: the crossing count was exercised


@pytest.mark.parametrize("density", [0.1, 0.003])
def test_cells_crossed_rows_equals_cells_crossed_per_sender(density):
    # Dense walls: most segments are sampled; sparse: most are cleared by their box alone.
    from netsim.engine.geometry import WallRaster

    rng = np.random.default_rng(5)
    walls = WallRaster(rng.random((40, 50)) < density, 0.02, (0.1, -0.3))
    p0s, pts, samples, want = [], [], [], []
    for _ in range(300):
        p0 = rng.uniform(-0.2, 1.2, 2)
        tg = rng.uniform(-0.2, 1.2, (int(rng.integers(1, 6)), 2))
        want.extend(walls.cells_crossed(p0, tg).tolist())
        far = np.hypot(tg[:, 0] - p0[0], tg[:, 1] - p0[1]).max()
        samples.extend([int(WallRaster.samples_for(np.array([far]), 0.02)[0])] * len(tg))
        p0s.extend([p0] * len(tg))
        pts.extend(tg)
    got = walls.cells_crossed_rows(np.array(p0s), np.array(pts), np.array(samples))
    assert got.tolist() == want and sum(want) > 0


class _Heard:
    """A station that logs the frames handed to it one by one."""

    def __init__(self, station, log):
        self.station, self.log = station, log

    def on_frame(self, frame, now_us, rssi_dbm):
        self.log.append((now_us, self.station, frame))


class _Batch:
    """A batch sink that logs every call and the delivered receivers it serves."""

    def __init__(self, served, log):
        self.served, self.log, self.calls = set(served), log, []

    def on_frames(self, frame, now_us, receivers, outcomes):
        self.calls.append((now_us, list(receivers), bytes(outcomes)))
        for r, o in zip(receivers, outcomes, strict=True):
            if o == 0 and r in self.served:
                self.log.append((now_us, r, frame))


def _busy_line(batch_stations=None):
    """Five stations in a line, overlapping traffic: deliveries, collisions, busy radios."""
    log = []
    pos = [[float(i), 0.0] for i in range(5)]
    agents = [_Heard(i, log) for i in range(5)]
    sim = small_sim(pos, agents=agents)
    batch = None
    if batch_stations is not None:
        batch = _Batch(batch_stations, log)
        sim.medium.set_batch_sink(batch, batch_stations)
    for s, times in ((0, [0, 5000, 9000]), (2, [300, 5000, 12000]), (4, [700, 20000])):
        sim.add_traffic(s, np.array(times), bytes([s]) * (40 + s))
    sim.run(100_000)
    return sim, sorted(log), batch


def test_a_batch_sink_gets_one_call_per_frame_and_the_same_deliveries():
    ref, ref_log, _ = _busy_line()
    for served in ([0, 1, 2, 3, 4], [1, 3]):
        sim, log, batch = _busy_line(served)
        assert log == ref_log  # the same frames reach the same stations at the same times
        assert outcomes(sim) == outcomes(ref)
        assert list(sim.medium.delivered_to) == list(ref.medium.delivered_to)
        assert list(sim.medium.outcome_counts) == list(ref.medium.outcome_counts)
        with_rx = [f for f in ref.frames_df().itertuples() if f.n_delivered > 0]
        assert len(batch.calls) == len(with_rx)  # once per frame someone decoded
        assert any(set(o) != {0} for _, _, o in batch.calls)  # failed receivers passed too


def test_set_batch_sink_names_a_bad_station_and_refuses_a_second_sink():
    from netsim.errors import UsageError

    sim = small_sim(LINE)
    with pytest.raises(UsageError, match="station 3"):
        sim.medium.set_batch_sink(_Batch([], []), [3])
    sim.medium.set_batch_sink(_Batch([], []), [0])
    with pytest.raises(UsageError, match="already"):
        sim.medium.set_batch_sink(_Batch([], []), [1])
