import math

import numpy as np
import pytest

from netsim.errors import UsageError
from netsim.world.arena import Arena, open_arena
from netsim.world.world import (
    BodyConfig,
    SensorConfig,
    World,
    grid_raycast,
    pairs_within,
    place_robots,
)

QUIET = SensorConfig(range_noise_sd_m=0.0, dropout_p=0.0, odom_noise_frac=0.0, slip_p=0.0,
                     gyro_noise_sd_rad_s=0.0, gyro_bias_sd_rad_s=0.0, gyro_bias_walk_rad_s2=0.0)


def test_raycast_hits_wall_at_exact_distance():
    occ = np.zeros((10, 10), dtype=bool)
    occ[:, 7] = True  # wall whose face is at x = 0.07
    r, hit = grid_raycast(occ, 0.01, (0.0, 0.0), np.array([0.025, 0.025]),
                          np.array([0.055, 0.055]), np.array([0.0, math.pi / 4]), 0.2)
    assert hit.all()
    assert r[0] == pytest.approx(0.045)
    assert r[1] == pytest.approx(0.045 * math.sqrt(2))
    r, hit = grid_raycast(occ, 0.01, (0.0, 0.0), np.array([0.025]), np.array([0.055]),
                          np.array([0.0]), 0.03)
    assert not hit[0] and r[0] == pytest.approx(0.03)


def test_raycast_finds_a_one_cell_pole_at_a_glancing_angle():
    occ = np.zeros((50, 50), dtype=bool)
    occ[20, 30] = True
    # A ray that only clips the pole's corner: any sampling raycaster with a step of half a
    # cell can miss this, the exact traversal may not.
    ang = math.atan2(20.95 - 5.5, 30.05 - 5.5)
    r, hit = grid_raycast(occ, 1.0, (0.0, 0.0), np.array([5.5]), np.array([5.5]),
                          np.array([ang]), 100.0)
    assert hit[0]


def test_robots_in_walls_or_overlapping_are_refused():
    arena = open_arena(1.0, 1.0)
    with pytest.raises(UsageError, match=r"robots \[1\]"):
        World(arena, [[0.5, 0.5, 0], [0.01, 0.5, 0]], 0)
    with pytest.raises(UsageError, match=r"overlap: \[\(0, 1\)\]"):
        World(arena, [[0.5, 0.5, 0], [0.52, 0.5, 0]], 0)


def test_pairs_within_matches_brute_force():
    rng = np.random.default_rng(1)
    xy = rng.uniform(0, 1, size=(200, 2))
    ii, jj = pairs_within(xy, 0.1)
    d = np.linalg.norm(xy[:, None] - xy[None], axis=2)
    bi, bj = np.nonzero(np.triu(d < 0.1, 1))
    assert list(zip(ii, jj, strict=True)) == list(zip(bi, bj, strict=True))


def test_kinematics_limits_and_exact_motion():
    arena = open_arena(2.0, 2.0)
    body = BodyConfig(max_speed_m_s=0.1, max_accel_m_s2=0.5)
    w = World(arena, [[0.5, 1.0, 0.0]], 0, body=body, sensor=QUIET)
    for _ in range(20):
        w.step(0.05, np.array([[1.0, 0.0]]))  # asks 1 m/s, gets 0.1 after ramping
    # Ramp 0.025 m/s per step for 4 steps, then 0.1 m/s: 0.05*(0.025+0.05+0.075+0.1*17)
    assert w.poses_m()[0, 0] == pytest.approx(0.5 + 0.05 * (0.025 + 0.05 + 0.075 + 0.1 * 17))
    dl, dr = w.odometry(0)
    assert dl == pytest.approx(dr) == pytest.approx(w.poses_m()[0, 0] - 0.5)
    assert w.odometry(0) == (0.0, 0.0)  # read resets


def test_collision_with_wall_stops_and_counts_once_and_wheels_spin():
    arena = open_arena(1.0, 1.0)
    w = World(arena, [[0.9, 0.5, 0.0]], 0, sensor=QUIET)
    for _ in range(60):
        w.step(0.05, np.array([[0.1, 0.0]]))
    x = w.poses_m()[0, 0]
    assert x < 0.98 - 0.025 + 1e-9  # never into the wall (inner face at 0.98)
    assert w.collision_counts.tolist() == [1]
    assert w.velocities()[0, 0] == 0.0
    dl, _ = w.odometry(0)
    assert dl > (x - 0.9) + 0.05  # odometry keeps counting while blocked: slip


def test_robot_robot_collision():
    arena = open_arena(1.0, 1.0)
    w = World(arena, [[0.40, 0.5, 0.0], [0.60, 0.5, math.pi]], 0, sensor=QUIET)
    for _ in range(80):
        w.step(0.05, np.array([[0.1, 0.0], [0.1, 0.0]]))
    p = w.positions_m()
    assert np.linalg.norm(p[0] - p[1]) >= 0.05 - 1e-12
    assert w.collision_counts.tolist() == [1, 1]


def test_scan_sees_walls_and_robots_with_truth():
    arena = open_arena(1.0, 1.0)
    w = World(arena, [[0.5, 0.5, 0.0], [0.65, 0.5, 0.0]], 0, sensor=QUIET)
    r, hit = w.scan(0)
    assert hit[0] and r[0] == pytest.approx(0.15 - 0.025)  # robot 1's body
    true_r, who = w.last_scan_truth[0]
    assert who[0] == 1 and (who[1:] == -1).all()
    # Beam 2 (90 degrees) to the top wall's inner face at 0.98: beyond 0.3 m, no hit.
    assert not hit[2] and r[2] == pytest.approx(0.3)
    r_all, hit_all = w.scan_all()
    assert np.allclose(r_all[0], r)


def test_noise_dropouts_and_determinism():
    arena = open_arena(1.0, 1.0)
    sensor = SensorConfig(beams=16, dropout_p=0.2, range_noise_sd_m=0.01)
    poses = place_robots(arena, 5, 3)

    def run(seed):
        w = World(arena, poses, seed, sensor=sensor)
        out = []
        for _ in range(10):
            w.step(0.05, np.tile([0.05, 0.3], (5, 1)))
            out.append(w.scan_all())
            out.append((w.odometry(2), w.gyro(2)))
        return out

    a, b, c = run(1), run(1), run(2)
    assert repr(a) == repr(b)
    assert repr(a) != repr(c)


def test_dropout_rate_and_range_noise():
    arena = open_arena(0.5, 0.5)
    sensor = SensorConfig(beams=8, dropout_p=0.2, range_noise_sd_m=0.01, max_range_m=0.5)
    w = World(arena, [[0.25, 0.25, 0.0]], 4, sensor=sensor)
    errors, dropped = [], []
    for _ in range(500):
        r, hit = w.scan(0)
        true_r, _ = w.last_scan_truth[0]
        dropped.extend(~hit)
        errors.extend((r - true_r)[hit])
    assert np.mean(dropped) == pytest.approx(0.2, abs=0.03)
    assert np.std(errors) == pytest.approx(0.01, rel=0.1)
    assert abs(np.mean(errors)) < 0.002


def test_gyro_bias_and_noise_statistics():
    arena = open_arena(1.0, 1.0)
    sensor = SensorConfig(gyro_noise_sd_rad_s=0.02, gyro_bias_sd_rad_s=0.0,
                          gyro_bias_walk_rad_s2=0.0)
    w = World(arena, [[0.5, 0.5, 0.0]], 5, sensor=sensor)
    reads = []
    for _ in range(2000):
        w.step(0.05, np.array([[0.0, 0.0]]))
        reads.append(w.gyro(0))
    # Integrated white rate noise over a step: sd = 0.02 * 0.05.
    assert np.std(reads) == pytest.approx(0.001, rel=0.1)
    assert abs(np.mean(reads)) < 1e-4


def test_place_robots_refuses_too_many():
    arena = Arena(np.pad(np.zeros((20, 20), bool), 1, constant_values=True), 0.01)
    with pytest.raises(UsageError, match="free spots"):
        place_robots(arena, 50, 0)
    assert place_robots(open_arena(1, 1), 10, 0).shape == (10, 3)


def test_world_is_the_engines_geometry_provider():
    from netsim.engine.geometry import WallRaster

    arena = open_arena(1.0, 1.0)
    w = World(arena, [[0.5, 0.5, 0.0]], 0, sensor=QUIET)
    v0 = w.version
    w.step(0.05, np.array([[0.1, 0.0]]))
    assert w.version != v0
    assert isinstance(w.walls, WallRaster)
    assert w.walls.walls.shape == arena.shape and w.walls.walls[0, 0]
    # A segment across the left wall crosses its 2 cells; one inside crosses none.
    p0 = np.array([0.5, 0.5])
    assert w.walls.cells_crossed(p0, np.array([[-0.1, 0.5], [0.4, 0.5]])).tolist() == [2, 0]


def test_skip_raycast_equals_the_plain_traversal():
    from netsim.world.arena import randomized_clutter_arena
    from netsim.world.world import chebyshev_clearance, skip_raycast

    arena = randomized_clutter_arena(11, 1.5, 1.5, 6, 9)
    blocked = arena.blocked()
    clear = chebyshev_clearance(blocked, 40)
    rng = np.random.default_rng(0)
    free = np.argwhere(~blocked)
    pick = free[rng.integers(0, len(free), size=3000)]
    ox = (pick[:, 1] + rng.random(3000)) * 0.01
    oy = (pick[:, 0] + rng.random(3000)) * 0.01
    ang = rng.uniform(-math.pi, math.pi, size=3000)
    for max_range in (0.05, 0.3, 1.0):
        r0, h0 = grid_raycast(blocked, 0.01, (0.0, 0.0), ox, oy, ang, max_range)
        r1, h1 = skip_raycast(blocked, clear, 0.01, (0.0, 0.0), ox, oy, ang, max_range)
        assert np.array_equal(h0, h1)
        assert np.allclose(r0, r1, rtol=0, atol=1e-9)
    # Clearance: a wall cell is 0, its neighbours 1.
    assert clear[0, 0] == 0 and clear[2, 5] == 1 and clear.max() <= 40
