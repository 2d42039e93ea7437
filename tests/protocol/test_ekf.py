"""BA-EKF: fixed vs float, NEES consistency, budget behaviour, pinned Q16.16 results."""

import math

import numpy as np
import pytest
from netsim_protocol import fixed as fx
from netsim_protocol.ekf import (
    LATTICE_TRUTH,
    CostModel,
    EkfConfig,
    FixedEkf,
    FloatEkf,
    GyroCalibration,
    nees,
)
from netsim_protocol.errors import LocalProtocolError

from netsim.metrics.truth import build_truth
from netsim.world.arena import open_arena, randomized_clutter_arena
from netsim.world.world import SensorConfig, World, place_robots

# Gyro bias as left after a stationary start-up calibration (the 3-state filter does not
# estimate bias; see docs/decisions/0401-ba-ekf.md).
SENSOR = SensorConfig(beams=8, slip_p=0.0, gyro_bias_sd_rad_s=0.001,
                      gyro_bias_walk_rad_s2=0.0002)


def chi2_quantile(p_z: float, dof: int) -> float:
    # Wilson-Hilferty; z is the standard normal quantile (1.96 for 97.5 %).
    k = dof
    return k * (1 - 2 / (9 * k) + p_z * math.sqrt(2 / (9 * k))) ** 3


def simulate(seed: int, ticks: int, config: EkfConfig, arena):
    truth = build_truth(arena, np.array([[arena.width_m / 2, arena.height_m / 2]]))
    cls = truth.cls
    h_cells, w_cells = cls.shape

    def occ(cx, cy):
        return int(cls[cy, cx])

    poses = place_robots(arena, 1, seed)
    world = World(arena, poses, seed, sensor=SENSOR)
    angles = list(SENSOR.beam_angles_rad())
    x, y, th = poses[0]
    filters = {"fixed": FixedEkf(config, x * 100, y * 100, th),
               "float": FloatEkf(config, x * 100, y * 100, th)}
    out = {k: {"nees": [], "pos_err_cm": [], "head_err_rad": []} for k in filters}
    rng = np.random.default_rng(seed)
    cmd = np.array([[0.08, 0.0]])
    for k in range(ticks):
        r, h = world.scan(0)
        if k % 40 == 0:
            cmd = np.array([[0.08, rng.uniform(-1.5, 1.5)]])
        if (h[[0, 1, 7]] & (r[[0, 1, 7]] < 0.12)).any():
            cmd = np.array([[0.0, 1.5]])
        world.step(0.05, cmd)
        dl, dr = world.odometry(0)
        g = world.gyro(0)
        r, h = world.scan(0)
        tx, ty, tt = world.poses_m()[0]
        for name, f in filters.items():
            f.step(dl * 100, dr * 100, g, list(r * 100), list(h), angles, occ, w_cells, h_cells)
            px, py, pt = f.pose()
            dth = (pt - tt + math.pi) % (2 * math.pi) - math.pi
            err = [px - tx * 100, py - ty * 100, dth * 100]
            out[name]["nees"].append(nees(err, f.covariance()))
            out[name]["pos_err_cm"].append(math.hypot(err[0], err[1]))
            out[name]["head_err_rad"].append(abs(dth))
    return out, world, filters


def test_nees_within_95_percent_band_fixed_and_float():
    runs, ticks = 6, 300
    arena = randomized_clutter_arena(3)
    per = {"fixed": [], "float": []}
    errors = {"fixed": [], "float": []}
    for seed in range(runs):
        out, world, filters = simulate(seed, ticks, EkfConfig(**LATTICE_TRUTH), arena)
        assert filters["fixed"].updates_applied > 0
        for name in per:
            per[name].append(out[name]["nees"])
            errors[name].append(out[name]["pos_err_cm"])
    lo = chi2_quantile(-1.96, 3 * runs) / runs
    hi = chi2_quantile(1.96, 3 * runs) / runs
    for name in per:
        # Average over runs at each tick, then over time (Bar-Shalom's run-averaged NEES).
        mean_nees = float(np.mean(np.mean(per[name], axis=0)))
        print(f"{name}: mean NEES {mean_nees:.2f} (95 % band {lo:.2f}..{hi:.2f}), "
              f"mean position error {np.mean(errors[name]):.3f} cm")
        assert lo <= mean_nees <= hi
    # The fixed-point filter tracks its float reference to well under a cell.
    diff = np.abs(np.array(errors["fixed"]) - np.array(errors["float"]))
    assert diff.max() < 0.5


def test_fixed_and_float_agree_on_a_predict_only_run():
    cfg = EkfConfig()
    a = FixedEkf(cfg, 50.0, 60.0, 0.3)
    b = FloatEkf(cfg, 50.0, 60.0, 0.3)
    for k in range(200):
        for f in (a, b):
            f.predict(0.4, 0.45, 0.01 * math.sin(k / 10))
    pa, pb = a.pose(), b.pose()
    assert pa == pytest.approx(pb, abs=0.05)
    assert np.allclose(a.covariance(), b.covariance(), atol=0.05)
    # The fixed filter's state is raw Q16.16 ints.
    assert all(isinstance(v, int) for v in a.pose_q16())


def test_budget_sets_k_and_update_rate():
    arena = open_arena(0.6, 0.6)
    rich, _, rich_f = simulate(1, 100, EkfConfig(cycle_budget=20000, k_max=8), arena)
    poor, _, poor_f = simulate(1, 100, EkfConfig(cycle_budget=900), arena)
    none, _, none_f = simulate(1, 100, EkfConfig(cycle_budget=0), arena)
    assert rich_f["fixed"].updates_applied > poor_f["fixed"].updates_applied > 0
    assert none_f["fixed"].updates_applied == 0
    # With no budget it is dead reckoning only: the covariance grows.
    assert none_f["fixed"].covariance()[2][2] > rich_f["fixed"].covariance()[2][2]
    # The credit never goes below what one tick's budget can repay.
    assert poor_f["fixed"].credit >= -CostModel().predict_cycles


def test_config_errors_name_the_field():
    with pytest.raises(LocalProtocolError, match="range_var_cm2"):
        EkfConfig(range_var_cm2=0.0)
    with pytest.raises(LocalProtocolError, match="k_max"):
        EkfConfig(k_max=-1)
    with pytest.raises(LocalProtocolError, match="update_cycles"):
        CostModel(update_cycles=0)
    with pytest.raises(LocalProtocolError, match="same length"):
        FixedEkf(EkfConfig(), 0, 0, 0).step(0, 0, 0, [1.0], [], [0.0], None)


def test_nees_of_known_case():
    assert nees([1.0, 0.0, 0.0], [[4.0, 0, 0], [0, 1, 0], [0, 0, 1]]) == pytest.approx(0.25)
    with pytest.raises(LocalProtocolError):
        nees([1, 1, 1], [[0, 0, 0], [0, 0, 0], [0, 0, 0]])


def test_state_is_saturated_not_wrapped():
    f = FixedEkf(EkfConfig(), 30000.0, 0.0, 0.0)
    for _ in range(50):
        f.predict(100.0, 100.0, 0.0)
    assert f.pose_q16()[0] == fx.INT32_MAX


def test_gyro_calibration():
    cal = GyroCalibration()
    assert cal.bias_rad_s == 0.0
    for _ in range(20):
        cal.add(0.002 * 0.05, 0.05)
    assert cal.bias_rad_s == pytest.approx(0.002)
    assert cal.correct(0.01, 0.05) == pytest.approx(0.01 - 0.0001)
    with pytest.raises(LocalProtocolError, match="dt_s"):
        cal.add(0.0, 0.0)


# ---- FixedEkf: pinned results, and its march over bytes and over a lookup alike -----------
import hashlib  # noqa: E402

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from netsim_protocol.ekf import CellMap  # noqa: E402


class _Draws:
    """A 64-bit LCG (Knuth's MMIX constants): the same draws on every machine and Python."""

    def __init__(self, seed: int) -> None:
        self.state = seed

    def below(self, n: int) -> int:
        self.state = (self.state * 6364136223846793005 + 1442695040888963407) % 2**64
        return (self.state >> 33) % n

    def real(self, lo: float, hi: float) -> float:
        return lo + (hi - lo) * self.below(10**6) / 10**6


def _pinned_run(case: int, map_follow: float = 0.0) -> tuple[list, int, int]:
    """One seeded room, pose, beam set and motion; the trace of every march and step."""
    d = _Draws(case)
    w, h = 6 + d.below(15), 6 + d.below(15)
    grid = [[-1] * w for _ in range(h)]
    for cx in range(w):
        grid[0][cx] = grid[h - 1][cx] = 1
    for cy in range(h):
        grid[cy][0] = grid[cy][w - 1] = 1
    for _ in range(d.below(7)):  # blocks of occupied or unknown cells: faces and corners
        x0, y0, bw, bh = d.below(w), d.below(h), 1 + d.below(4), 1 + d.below(4)
        v = (1, 1, 0)[d.below(3)]
        for cy in range(y0, min(h, y0 + bh)):
            for cx in range(x0, min(w, x0 + bw)):
                grid[cy][cx] = v
    cmap = CellMap(bytes(v & 0xFF for row in grid for v in row), w, h)
    cfg = EkfConfig(cycle_budget=(6000, 900, 40000)[d.below(3)], k_max=1 + d.below(6),
                    surface_offset_cells=(0.5, 1.5)[d.below(2)], map_follow=map_follow)
    f = FixedEkf(cfg, d.real(2.0, 2.0 * w - 2.0), d.real(2.0, 2.0 * h - 2.0),
                 d.real(-7.0, 7.0), sd_xy_cm=(0.5, 2.0)[d.below(2)])
    n_beams = 1 + d.below(16)
    angles = [2 * math.pi * k / n_beams for k in range(n_beams)]
    trace: list = []
    for _ in range(1 + d.below(10)):
        ranges, hits = [], []
        for a in angles:
            exp = f.expected(a, cmap, w, h)
            trace.append(None if exp is None else (exp.range_cm, exp.h, exp.steps))
            # Most usable beams measure near their expected range (updates are applied, some
            # gated out); the rest are random.
            near = exp is not None and d.below(4) > 0
            ranges.append(fx.to_float(exp.range_cm) + d.real(-3.0, 3.0) if near
                          else d.real(0.0, 45.0))
            hits.append(near or d.below(2) == 1)
        applied = f.step(d.real(-1.0, 1.0), d.real(-1.0, 1.0), d.real(-0.2, 0.2), ranges, hits,
                         angles, cmap, w, h)
        trace.append((applied, f.x, f.y, f.th, tuple(map(tuple, f.P)), f.credit,
                      f.cycles_used))
        if map_follow:
            trace.append((tuple(map(tuple, f.C)), tuple(map(tuple, f.M)), f._nis_sum))
    return trace, f.updates_applied, f.updates_rejected


def _pinned_runs(**kw: float) -> tuple[int, int, str]:
    """The 300 seeded runs: updates applied and rejected, and the SHA-256 of their traces."""
    applied = rejected = 0
    digest = hashlib.sha256()
    for case in range(300):
        trace, a, r = _pinned_run(case, **kw)
        applied += a
        rejected += r
        digest.update(repr(trace).encode())
    return applied, rejected, digest.hexdigest()


def test_fixed_ekf_pinned_results():
    # Recorded when FixedEkf was still checked bit for bit against a second Q16.16 filter
    # (the generic code over the FIXED arithmetic object, removed since): every march, pose,
    # covariance, credit and cycle count of 300 seeded runs. The C twin is compared with
    # FixedEkf in tests/firmware/test_robot_differential.py.
    applied, rejected, digest = _pinned_runs()
    assert (applied, rejected) == (1913, 371)
    assert digest == \
        "5099e642388c84259adc18d423f5c61f8baa6ba37211df160fed1849d2a4df07"


def test_fixed_ekf_pinned_results_consider():
    # The same 300 runs with the map-consider filter (decision 0930), recorded when it was
    # written (its C twin is held to it bit for bit in test_robot_differential.py).
    applied, rejected, digest = _pinned_runs(map_follow=1.0 / 64)
    assert (applied, rejected) == (1724, 308)
    assert digest == \
        "f7371598b796ca593a6302cdfc9e2ea5358ba959477aa504886948df53322128"


@st.composite
def _map_and_motion(draw):
    w = draw(st.integers(6, 20))
    h = draw(st.integers(6, 20))
    # A walled room with blocks, free space and unknown patches: flat faces, corners and
    # unknown cells all occur, so every branch of the march is reached.
    cells = np.full((h, w), -1, dtype=np.int8)
    cells[0, :] = cells[-1, :] = cells[:, 0] = cells[:, -1] = 1
    for _ in range(draw(st.integers(0, 6))):
        x0, y0 = draw(st.integers(0, w - 1)), draw(st.integers(0, h - 1))
        bw, bh = draw(st.integers(1, 4)), draw(st.integers(1, 4))
        cells[y0:y0 + bh, x0:x0 + bw] = draw(st.sampled_from([1, 1, 0]))
    pose = (draw(st.floats(0.0, 2.0 * w)), draw(st.floats(0.0, 2.0 * h)),
            draw(st.floats(-7.0, 7.0)))
    beams = draw(st.integers(1, 12))
    angles = [2 * math.pi * k / beams for k in range(beams)]
    steps = draw(st.lists(st.tuples(
        st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-0.2, 0.2),
        st.lists(st.tuples(st.floats(0.0, 40.0), st.booleans()), min_size=beams,
                 max_size=beams)), min_size=1, max_size=8))
    budget = draw(st.sampled_from([6000, 900, 40000]))
    # A lookup may return any int: only its sign is the class.
    scale = draw(st.sampled_from([1, 3]))
    return cells, pose, angles, steps, budget, scale


def _state(f):
    return (f.x, f.y, f.th, [list(r) for r in f.P], f.credit, f.cycles_used,
            f.updates_applied, f.updates_rejected)


@settings(max_examples=300)
@given(_map_and_motion())
def test_fixed_ekf_marches_a_cell_map_and_a_lookup_alike(case):
    cells, (x, y, th), angles, steps, budget, scale = case
    h_cells, w_cells = cells.shape
    cfg = EkfConfig(cycle_budget=budget, max_range_cm=30.0)
    on_bytes = FixedEkf(cfg, x, y, th)
    on_lookup = FixedEkf(cfg, x, y, th)
    cmap = CellMap(cells.tobytes(), w_cells, h_cells)
    reads: list[tuple[int, int]] = []

    def lookup(cx, cy):
        reads.append((cx, cy))
        return int(cells[cy, cx]) * scale

    for dl, dr, dth, beams in steps:
        ranges = [r for r, _ in beams]
        hits = [hit for _, hit in beams]
        a = on_bytes.step(dl, dr, dth, ranges, hits, angles, cmap, w_cells, h_cells)
        b = on_lookup.step(dl, dr, dth, ranges, hits, angles, lookup, w_cells, h_cells)
        assert a == b
        assert _state(on_bytes) == _state(on_lookup)
        for ang in angles:  # every beam's march, also those the budget did not pay for
            assert on_bytes.expected(ang, cmap, w_cells, h_cells) == \
                on_lookup.expected(ang, lookup, w_cells, h_cells)
    # The lookup is read inside the map only (the march checks bounds first).
    assert all(0 <= cx < w_cells and 0 <= cy < h_cells for cx, cy in reads)


def test_cell_map_lookup_and_bounds():
    cells = np.array([[-1, 0, 1], [1, 1, -1]], dtype=np.int8)
    m = CellMap(cells.tobytes(), 3, 2)
    assert [m(cx, cy) for cy in range(2) for cx in range(3)] == [-1, 0, 1, 1, 1, -1]
    with pytest.raises(LocalProtocolError, match="outside"):
        m(3, 0)
    with pytest.raises(LocalProtocolError, match="width"):
        CellMap(b"\x00" * 5, 3, 2)
