"""The map-consider BA-EKF (decision 0930): its equations' limits, NIS sums, the filter choice."""

import math

import pytest
from netsim_protocol import fixed as fx
from netsim_protocol.ekf import EKF_FILTERS, CellMap, EkfConfig, FixedEkf, FloatEkf

from netsim.errors import UsageError
from netsim.runs.swarm import build_swarm
from netsim.scenario import apply_dotted, load_scenario

W = H = 24
ROOM = CellMap(bytes(1 if x in (0, W - 1) or y in (0, H - 1) else 255
                     for y in range(H) for x in range(W)), W, H)
CONSIDER = EkfConfig(map_follow=1.0 / 64)
SEED = EkfConfig(map_follow=0.0)


def _usable(f):
    for k in range(16):
        exp = f.expected(2 * math.pi * k / 16, ROOM, W, H)
        if exp is not None:
            return exp
    raise AssertionError("no usable beam in the room")


@pytest.mark.parametrize("cls", [FixedEkf, FloatEkf])
def test_a_map_drawn_from_the_pose_itself_teaches_nothing(cls):
    # Fresh: the map's error is the pose's (C = M = P), so a range to it carries no
    # information about the pose: accepted, yet neither the pose nor P moves.
    f = cls(CONSIDER, 24.0, 20.0, 0.3, sd_xy_cm=2.0)
    exp = _usable(f)
    before = (f.pose(), f.covariance())
    assert f.update_one(fx.to_float(exp.range_cm) + 1.5 if cls is FixedEkf
                        else exp.range_cm + 1.5, exp)
    assert (f.pose(), f.covariance()) == before
    assert f.updates_applied == 1


def test_an_exact_map_gives_the_seed_update_exactly():
    # C = M = 0 (a map without error): the Schmidt update is the seed's, to the last bit.
    a = FloatEkf(CONSIDER, 24.0, 20.0, 0.3, sd_xy_cm=2.0)
    b = FloatEkf(SEED, 24.0, 20.0, 0.3, sd_xy_cm=2.0)
    a.C = [[0.0] * 3 for _ in range(3)]
    a.M = [[0.0] * 3 for _ in range(3)]
    exp = _usable(a)
    z = exp.range_cm + 0.8
    assert a.update_one(z, exp) and b.update_one(z, exp)
    assert (a.x, a.y, a.th, a.P) == (b.x, b.y, b.th, b.P)
    assert a.nis_sum() == b.nis_sum()


def test_the_pose_is_never_claimed_better_than_the_map():
    # Odometry grows P while the map's error M stays where it was drawn: updates bring P
    # back towards M, not to the lattice floor the seed's filter reaches.
    runs = {}
    for name, follow in (("consider", 1.0 / 64), ("seed", 0.0)):
        f = FloatEkf(EkfConfig(map_follow=follow, odom_floor_cm2=0.01), 24.0, 20.0, 0.3,
                     sd_xy_cm=0.5)
        for k in range(400):  # to and fro on the spot: P grows by the odometry floor
            f.predict(0.2 * (-1) ** k, 0.2 * (-1) ** k, 0.0)
        for _ in range(60):
            exp = _usable(f)
            f.update_one(exp.range_cm, exp)
        runs[name] = f
    c, s = runs["consider"], runs["seed"]
    # The first usable beam meets an x-face: x is the axis the updates constrain.
    assert _usable(c).h[1] == 0 and _usable(c).h[0] != 0
    floor = 2.0 * 2.0 / 12
    assert s.covariance()[0][0] == pytest.approx(floor)
    _, m = c.consider_covariances()
    assert c.covariance()[0][0] > 2 * floor
    assert c.covariance()[0][0] >= m[0][0]


@pytest.mark.parametrize("cls", [FixedEkf, FloatEkf])
@pytest.mark.parametrize("cfg", [CONSIDER, SEED])
def test_nis_sum_is_the_sum_of_accepted_innovations(cls, cfg):
    f = cls(cfg, 24.0, 20.0, 0.3, sd_xy_cm=2.0)
    want = 0.0
    for k in range(5):
        f.predict(1.0, 1.0, 0.0)
        exp = _usable(f)
        r = fx.to_float(exp.range_cm) if cls is FixedEkf else exp.range_cm
        # the innovation variance as the filter forms it (reals; the fixed filter rounds)
        P = f.covariance()
        C, M = f.consider_covariances()
        h = [fx.to_float(v) for v in exp.h] if cls is FixedEkf else list(exp.h)
        g = [[P[i][j] - C[i][j] - C[j][i] + M[i][j] for j in range(3)] for i in range(3)]
        s = sum(h[i] * g[i][j] * h[j] for i in range(3) for j in range(3)) + f.config.range_var_cm2
        nu = 0.3 * (k + 1)
        assert f.update_one(r + nu, exp)
        want += nu * nu / s
    assert f.updates_applied == 5
    assert f.nis_sum() == pytest.approx(want, rel=0.02, abs=1e-3)


def test_stack_ekf_chooses_the_filter():
    base = load_scenario(None, robots=2, duration=1.0)
    assert base.stack.ekf == "consider"
    for name, want in (("consider", EkfConfig().map_follow), ("seed", 0.0)):
        swarm = build_swarm(apply_dotted(base, {"stack.ekf": name}, "test"))
        assert {a.ekf.config.map_follow for a in swarm.agents} == {want}
    assert set(EKF_FILTERS) == {"consider", "seed"}
    with pytest.raises(UsageError, match="stack.ekf"):
        apply_dotted(base, {"stack.ekf": "paper"}, "test")


def test_map_follow_is_checked():
    with pytest.raises(Exception, match="map_follow"):
        EkfConfig(map_follow=0.9)
