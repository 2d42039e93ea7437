"""Differential tests: the C BA-EKF, sensing and fused robot (ns_ekf, ns_sense, ns_robot)
against netsim_protocol.ekf.FixedEkf, netsim_protocol.sensing and the Python robot loop.

Hypothesis drives both sides with the same inputs (random rooms written into a C node's map
through real frames, random odometry, gyro and ranges near and far from the expected ones,
random neighbours) and the states, beams, masks and frames must be identical ints/bytes;
the sans-IO robot (`netsim_protocol.robot.Robot`, no world) and the C robot (ns_robot, fed by
its agent from scripted inputs) must give the same frames, commands, masks, poses and
neighbours tick by tick; whole seeded runs of `--stack python` and `--stack firmware` must
give identical packets, maps, trajectories, commands and summaries.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from netsim_protocol import fixed as fx
from netsim_protocol.codec import encode_packet
from netsim_protocol.ekf import CELL_CM, CostModel, EkfConfig, FixedEkf
from netsim_protocol.errors import LocalProtocolError
from netsim_protocol.node import NodeConfig
from netsim_protocol.records import Packet, Pose, TileRecord
from netsim_protocol.sensing import beam_angles_crad_q, heading_256, sense

from netsim.cstack import node as fw

pytestmark = pytest.mark.skipif(not fw.available(), reason="firmware binding not built")

if fw.available():
    from netsim._firmware import ffi, lib

    from netsim.cstack.robot import ekf_config_q

FULL = (1 << 64) - 1
OCC, FREE = 0x20, 0x01


# ---- maps -----------------------------------------------------------------------------------
@st.composite
def rooms(draw):
    """A room: occupied border, free inside, a few occupied boxes and unknown holes."""
    tx, ty = draw(st.integers(2, 4)), draw(st.integers(2, 4))
    w, h = tx * 8, ty * 8
    cells = [[FREE] * w for _ in range(h)]
    for x in range(w):
        cells[0][x] = cells[h - 1][x] = OCC
    for y in range(h):
        cells[y][0] = cells[y][w - 1] = OCC
    for _ in range(draw(st.integers(0, 4))):
        x0, y0 = draw(st.integers(1, w - 2)), draw(st.integers(1, h - 2))
        bw, bh = draw(st.integers(1, 6)), draw(st.integers(1, 6))
        v = draw(st.sampled_from([OCC, 0x22, 0x31]))
        for y in range(y0, min(h - 1, y0 + bh)):
            for x in range(x0, min(w - 1, x0 + bw)):
                cells[y][x] = v
    for _ in range(draw(st.integers(0, 6))):
        cells[draw(st.integers(0, h - 1))][draw(st.integers(0, w - 1))] = 0x00
    return tx, ty, cells


def fw_node_with(tx, ty, cells):
    """A FirmwareNode whose coarse map holds `cells`, written by merging one frame per tile."""
    node = fw.FirmwareNode(NodeConfig(robot_id=0, tiles_x=tx, tiles_y=ty))
    for t in range(tx * ty):
        bx, by = (t % tx) * 8, (t // tx) * 8
        block = bytes(cells[by + i // 8][bx + i % 8] for i in range(64))
        rank = sum((c >> 4) + (c & 15) for c in block)
        frame = encode_packet(Packet(1, t, Pose(0, 0, 0),
                                     (TileRecord(t, rank, False, 0, False, FULL, block),)))
        node.on_packet(frame, 0)
    assert node.frames_applied == tx * ty
    return node


def lookup_of(cls):
    h, w = cls.shape
    flat = [int(v) for v in cls.reshape(-1)]

    def occ(cx, cy):
        assert 0 <= cx < w and 0 <= cy < h
        return flat[cy * w + cx]
    return occ, w, h


configs = st.builds(
    EkfConfig,
    range_var_cm2=st.sampled_from([1.0, 4.0, 9.0]),
    surface_offset_cells=st.sampled_from([0.5, 1.5, 0.0]),
    k_max=st.integers(0, 6),
    cycle_budget=st.sampled_from([0, 500, 900, 3000, 6000, 20000]),
    max_range_cm=st.sampled_from([20.0, 30.0, 45.5]),
    cost=st.sampled_from([CostModel(), CostModel(200, 300, 40, 500, 100, 150)]),
    map_follow=st.sampled_from([0.0, 1.0 / 64, 0.1, 0.5]),
    odom_bias_frac=st.sampled_from([0.0, 0.003, 0.2]),
    gyro_bias_var_crad2=st.sampled_from([0.0, 0.84, 50.0]),
    gyro_bias_walk_crad2=st.sampled_from([0.0, 0.00013, 0.5]),
    heading_consider=st.sampled_from([0, 1]),
    contact_range_mm=st.sampled_from([0, 45, 120, 255]))


def c_ekf_like(py: FixedEkf):
    e = ffi.new("ns_ekf_t *")
    err = lib.ns_ekf_init(e, ekf_config_q(py.config), py.x, py.y, py.th, py.P[0][0],
                          py.P[2][2])
    assert err == lib.NS_OK
    return e


def state_py(e: FixedEkf):
    return (e.x, e.y, e.th, [list(r) for r in e.P], [list(r) for r in e.C],
            [list(r) for r in e.M], list(e.U), list(e.W), e.Pbb, e._nis_sum, e.credit,
            e.cycles_used, e.updates_applied, e.updates_rejected)


def state_c(e):
    def m3(a):
        return [[a[i][j] for j in range(3)] for i in range(3)]
    return (e.x_q, e.y_q, e.th_q, m3(e.p), m3(e.c), m3(e.m), list(e.u), list(e.w), e.pbb,
            e.nis_sum_q, e.credit, e.cycles_used, e.updates_applied, e.updates_rejected)


@settings(max_examples=120)
@given(st.data(), rooms(), configs, st.integers(4, 24))
def test_ekf_steps_identical(data, room, config, n_beams):
    tx, ty, cells = room
    node = fw_node_with(tx, ty, cells)
    occ, w, h = lookup_of(node.classify())
    x = data.draw(st.floats(2.0, w * CELL_CM - 2.0))
    y = data.draw(st.floats(2.0, h * CELL_CM - 2.0))
    th = data.draw(st.floats(-4.0, 4.0))
    py = FixedEkf(config, x, y, th, sd_xy_cm=data.draw(st.sampled_from([0.5, 2.0])))
    ce = c_ekf_like(py)
    angles = [2 * math.pi * k / n_beams for k in range(n_beams)]
    angles_q = ffi.new("int32_t[]", [fx.from_float(a * 100) for a in angles])
    r_q = ffi.new("int32_t[]", n_beams)
    h8 = ffi.new("uint8_t[]", n_beams)
    applied = ffi.new("uint32_t *")
    total = 0
    for _ in range(data.draw(st.integers(1, 8))):
        dl = data.draw(st.floats(-2.0, 2.0))
        dr = dl + data.draw(st.floats(-0.5, 0.5))
        dth = data.draw(st.floats(-0.3, 0.3))
        ranges, hits = [], []
        for a in angles:
            exp = py.expected(a, occ, w, h)
            near = exp is not None and data.draw(st.booleans())
            r = (fx.to_float(exp.range_cm) + data.draw(st.floats(-3.0, 3.0)) if near
                 else data.draw(st.floats(0.0, 50.0)))
            ranges.append(r)
            hits.append(data.draw(st.booleans()) or near)
        got = py.step(dl, dr, dth, ranges, hits, angles, occ, w, h)
        r_q[0:n_beams] = [fx.from_float(r) for r in ranges]
        h8[0:n_beams] = [int(b) for b in hits]
        err = lib.ns_ekf_step(ce, fx.from_float(dl), fx.from_float(dr), fx.from_float(dth * 100),
                              r_q, h8, angles_q, n_beams, ffi.addressof(node._node.map), applied)
        assert err == lib.NS_OK
        assert applied[0] == got
        assert state_c(ce) == state_py(py)
        total += got
    # Without a map the filter only predicts, on both sides.
    py.step(1.0, 1.0, 0.01, [], [], [], None)
    assert lib.ns_ekf_step(ce, fx.ONE, fx.ONE, fx.from_float(1.0), ffi.NULL, ffi.NULL,
                           ffi.NULL, 0, ffi.NULL, applied) == lib.NS_OK
    assert state_c(ce) == state_py(py)


def test_ekf_applies_updates_in_a_room():
    """Not vacuous: a fixed room where beams are informative and updates are applied."""
    w_t = h_t = 3
    w = h = 24
    cells = [[OCC if x in (0, w - 1) or y in (0, h - 1) else FREE for x in range(w)]
             for y in range(h)]
    node = fw_node_with(w_t, h_t, cells)
    occ, _, _ = lookup_of(node.classify())
    # The seed's filter: the room is a prior map, not drawn from the robot's own pose (the
    # map-consider filter would rightly learn nothing from a map as uncertain as its pose).
    py = FixedEkf(EkfConfig(map_follow=0.0), 24.0, 20.0, 0.3, sd_xy_cm=2.0)
    ce = c_ekf_like(py)
    angles = [2 * math.pi * k / 16 for k in range(16)]
    applied = ffi.new("uint32_t *")
    for _ in range(10):
        ranges = []
        for a in angles:
            e = py.expected(a, occ, w, h)
            ranges.append(fx.to_float(e.range_cm) + 0.7 if e else 40.0)
        py.step(0.5, 0.6, 0.01, ranges, [True] * 16, angles, occ, w, h)
        err = lib.ns_ekf_step(ce, fx.from_float(0.5), fx.from_float(0.6), fx.from_float(1.0),
                              ffi.new("int32_t[]", [fx.from_float(r) for r in ranges]),
                              ffi.new("uint8_t[]", [1] * 16),
                              ffi.new("int32_t[]", [fx.from_float(a * 100) for a in angles]),
                              16, ffi.addressof(node._node.map), applied)
        assert err == lib.NS_OK
        assert state_c(ce) == state_py(py)
    assert py.updates_applied > 5


def test_ekf_api_errors():
    e = ffi.new("ns_ekf_t *")
    cfg = ekf_config_q(EkfConfig())
    assert lib.ns_ekf_init(ffi.NULL, cfg, 0, 0, 0, 1, 1) == lib.NS_ERR_ARG
    assert lib.ns_ekf_init(e, ffi.NULL, 0, 0, 0, 1, 1) == lib.NS_ERR_ARG
    bad = ffi.new("ns_ekf_config_t *", cfg[0])
    bad.k_max = lib.NS_CFG_EKF_MAX_UPDATES + 1
    assert lib.ns_ekf_init(e, bad, 0, 0, 0, 1, 1) == lib.NS_ERR_ARG
    bad = ffi.new("ns_ekf_config_t *", cfg[0])
    bad.cost.update_cycles = 0
    assert lib.ns_ekf_init(e, bad, 0, 0, 0, 1, 1) == lib.NS_ERR_ARG
    assert lib.ns_ekf_init(e, cfg, 0, 0, 0, 1, 1) == lib.NS_OK
    applied = ffi.new("uint32_t *")
    big = lib.NS_CFG_MAX_BEAMS + 1
    arr, h8 = ffi.new("int32_t[]", big), ffi.new("uint8_t[]", big)
    assert lib.ns_ekf_step(e, 0, 0, 0, arr, h8, arr, big, ffi.NULL, applied) == lib.NS_ERR_ARG
    err = lib.ns_ekf_step(e, 0, 0, 0, ffi.NULL, h8, arr, 1, ffi.NULL, applied)
    assert err == lib.NS_ERR_ARG
    assert lib.ns_ekf_step(e, 0, 0, 0, arr, h8, arr, 1, ffi.NULL, ffi.NULL) == lib.NS_ERR_ARG
    assert e.cycles_used == 0  # refused calls change nothing
    assert lib.ns_ekf_predict(ffi.NULL, 0, 0, 0) == lib.NS_ERR_ARG
    out, usable = ffi.new("ns_ekf_expected_t *"), ffi.new("uint8_t *")
    assert lib.ns_ekf_expected(e, 0, ffi.NULL, out, usable) == lib.NS_ERR_ARG
    acc = ffi.new("uint8_t *")
    assert lib.ns_ekf_update_one(e, 0, ffi.NULL, acc) == lib.NS_ERR_ARG
    # A zero innovation variance is an error on both sides (FixedEkf raises in div).
    zero = ffi.new("ns_ekf_config_t *", cfg[0])
    zero.range_var_q = 0
    assert lib.ns_ekf_init(e, zero, 0, 0, 0, 0, 0) == lib.NS_OK
    out.range_q, out.h = 0, [0, 0, 0]
    assert lib.ns_ekf_update_one(e, fx.ONE, out, acc) == lib.NS_ERR_ARG
    with pytest.raises(LocalProtocolError):
        fx.div(fx.mul(fx.ONE, fx.ONE), 0)


# ---- sensing --------------------------------------------------------------------------------
@st.composite
def scans(draw):
    n = draw(st.integers(1, 24))
    max_mm = draw(st.sampled_from([300, 800, 1, 32767]))
    ranges = draw(st.lists(st.integers(0, max_mm), min_size=n, max_size=n))
    hits = draw(st.lists(st.booleans(), min_size=n, max_size=n))
    return n, max_mm, ranges, hits


q_pose = st.integers(-(1 << 26), 1 << 26)


@given(scans(), q_pose, q_pose, st.integers(fx.INT32_MIN // 2, fx.INT32_MAX // 2),
       st.lists(st.tuples(st.integers(-1200, 1200), st.integers(-1200, 1200)), max_size=6),
       st.integers(0, 30))
def test_sense_identical(scan, x, y, th, neighbours, envelope):
    n, max_mm, ranges, hits = scan
    angles = beam_angles_crad_q(n)
    # Neighbours near the endpoints make masking common.
    want = sense(x, y, th, ranges, hits, angles, max_mm, neighbours, envelope)
    beams = ffi.new("ns_beam_t[]", n)
    masked = ffi.new("uint8_t[]", n)
    n_out = ffi.new("size_t *")
    nb = ffi.new("ns_neighbour_pos_t[]", max(1, len(neighbours)))
    for k, (nx, ny) in enumerate(neighbours):
        nb[k].x_cm, nb[k].y_cm = nx, ny
    err = lib.ns_sense(x, y, th, ffi.new("int32_t[]", ranges), ffi.new("uint8_t[]", hits),
                       ffi.new("int32_t[]", angles), n, max_mm, nb, len(neighbours), envelope,
                       beams, n, n_out, masked)
    assert err == lib.NS_OK
    got = tuple((b.x0, b.y0, b.x1, b.y1, bool(b.hit)) for b in beams[0:n_out[0]])
    assert got == tuple((b.x0, b.y0, b.x1, b.y1, b.hit) for b in want.beams)
    assert tuple(bool(m) for m in masked[0:n]) == want.masked


@settings(max_examples=300)
@given(st.data())
def test_sense_masks_neighbours_on_endpoints(data):
    """Neighbours placed on the endpoints themselves: masking and truncation are exercised."""
    n = data.draw(st.integers(1, 16))
    angles = beam_angles_crad_q(n)
    x, y = fx.from_int(data.draw(st.integers(0, 300))), fx.from_int(data.draw(st.integers(0, 300)))
    th = data.draw(st.integers(-70000000, 70000000))
    ranges = data.draw(st.lists(st.integers(0, 400), min_size=n, max_size=n))
    hits = [True] * n
    plain = sense(x, y, th, ranges, hits, angles, 400)
    ends = [(b.x1, b.y1) for b in plain.beams]
    neighbours = sorted(set(data.draw(st.lists(st.sampled_from(ends), max_size=3))))
    env = data.draw(st.integers(0, 20))
    want = sense(x, y, th, ranges, hits, angles, 400, neighbours, env)
    beams, masked, n_out = ffi.new("ns_beam_t[]", n), ffi.new("uint8_t[]", n), ffi.new("size_t *")
    nb = ffi.new("ns_neighbour_pos_t[]", [{"x_cm": a, "y_cm": b} for a, b in neighbours] or 1)
    assert lib.ns_sense(x, y, th, ffi.new("int32_t[]", ranges), ffi.new("uint8_t[]", hits),
                        ffi.new("int32_t[]", angles), n, 400, nb, len(neighbours), env, beams,
                        n, n_out, masked) == lib.NS_OK
    assert tuple((b.x0, b.y0, b.x1, b.y1, bool(b.hit)) for b in beams[0:n_out[0]]) == \
        tuple((b.x0, b.y0, b.x1, b.y1, b.hit) for b in want.beams)
    assert tuple(bool(m) for m in masked[0:n]) == want.masked


def test_sense_rejects_what_python_rejects():
    angles = ffi.new("int32_t[]", beam_angles_crad_q(2))
    beams, masked, n_out = ffi.new("ns_beam_t[]", 2), ffi.new("uint8_t[]", 2), ffi.new("size_t *")
    h8 = ffi.new("uint8_t[]", [1, 1])

    def c(ranges, max_mm=300, env=5, cap=2):
        return lib.ns_sense(0, 0, 0, ffi.new("int32_t[]", ranges), h8, angles, 2, max_mm,
                            ffi.NULL, 0, env, beams, cap, n_out, masked)
    for ranges, max_mm, env in (([0, 301], 300, 5), ([-1, 0], 300, 5), ([0, 0], 0, 5),
                                ([0, 0], 32768, 5), ([0, 0], 300, -1), ([0, 0], 300, 1001)):
        assert c(ranges, max_mm, env) == lib.NS_ERR_ARG
        with pytest.raises(LocalProtocolError):
            sense(0, 0, 0, ranges, [True, True], beam_angles_crad_q(2), max_mm, (), env)
    assert c([1, 1], cap=1) == lib.NS_ERR_SHORT
    assert lib.ns_sense(0, 0, 0, ffi.NULL, h8, angles, 2, 300, ffi.NULL, 0, 5, beams, 2, n_out,
                        masked) == lib.NS_ERR_ARG
    assert lib.ns_sense(0, 0, 0, ffi.NULL, ffi.NULL, ffi.NULL, 0, 300, ffi.NULL, 3, 5, beams,
                        2, n_out, masked) == lib.NS_ERR_ARG  # neighbours NULL with a count
    assert lib.ns_heading_256(0, ffi.NULL) == lib.NS_ERR_ARG


@given(st.integers(fx.INT32_MIN, fx.INT32_MAX))
def test_heading_256_identical(th):
    out = ffi.new("int32_t *")
    assert lib.ns_heading_256(th, out) == lib.NS_OK
    assert out[0] == heading_256(th)


# ---- the fused robot ------------------------------------------------------------------------
def test_robot_api_errors():
    from netsim_protocol.tfc import TfcConfig

    from netsim.cstack.tfc import tfc_config_c

    node = fw.FirmwareNode(NodeConfig(robot_id=1, tiles_x=2, tiles_y=2))
    rcfg = ffi.new("ns_robot_config_t *")
    rcfg.n_beams, rcfg.max_range_mm, rcfg.envelope_cm = 4, 300, 5
    rcfg.nbr_max_age_ms = 2000
    ecfg, tcfg = ekf_config_q(EkfConfig()), tfc_config_c(TfcConfig())
    r = ffi.new("ns_robot_t *")
    nb = lib.ns_robot_arena_bytes(2, 2)
    assert nb == 4 * 24  # the controller's visited bits and parent steps: 24 B per tile
    ar = ffi.new("uint64_t[]", nb // 8)
    assert lib.ns_robot_init(r, rcfg, ecfg, tcfg, ffi.NULL, ar, nb, 0, 0, 0, 1, 1) == \
        lib.NS_ERR_ARG
    assert lib.ns_robot_init(r, rcfg, ecfg, ffi.NULL, node._node, ar, nb, 0, 0, 0, 1, 1) == \
        lib.NS_ERR_ARG
    # an arena short of the node's map is refused at init, not at the first search
    assert lib.ns_robot_init(r, rcfg, ecfg, tcfg, node._node, ar, nb - 8, 0, 0, 0, 1, 1) == \
        lib.NS_ERR_ARG
    assert lib.ns_robot_init(r, rcfg, ecfg, tcfg, node._node, ffi.NULL, nb, 0, 0, 0, 1, 1) == \
        lib.NS_ERR_ARG
    for field, value in (("n_beams", 0), ("n_beams", lib.NS_CFG_MAX_BEAMS + 1),
                         ("max_range_mm", 0), ("envelope_cm", 1001), ("nbr_max_age_ms", 0)):
        bad = ffi.new("ns_robot_config_t *", rcfg[0])
        setattr(bad, field, value)
        assert lib.ns_robot_init(r, bad, ecfg, tcfg, node._node, ar, nb, 0, 0, 0, 1, 1) == \
            lib.NS_ERR_ARG
    assert lib.ns_robot_init(r, rcfg, ecfg, tcfg, node._node, ar, nb, fx.from_int(8),
                             fx.from_int(8), 0, 1, 1) == lib.NS_OK
    a4, h4, m4 = ffi.new("int32_t[]", 4), ffi.new("uint8_t[]", 4), ffi.new("int32_t[]", 4)
    out, n, cmd = ffi.new("uint8_t[]", 300), ffi.new("size_t *"), ffi.new("int32_t[2]")

    def tick(robot=r, cm=a4, mm=a4, m=m4, hits=h4, cap=300, v=cmd):
        return lib.ns_robot_tick(robot, 0, 0, 0, 0, cm, mm, m, hits, ffi.NULL, out, cap, n, v,
                                 cmd + 1)
    assert tick(robot=ffi.NULL) == lib.NS_ERR_ARG
    assert tick(mm=ffi.NULL) == lib.NS_ERR_ARG
    assert tick(m=ffi.NULL) == lib.NS_ERR_ARG
    assert tick(v=ffi.NULL) == lib.NS_ERR_ARG
    assert tick(cap=10) == lib.NS_ERR_SHORT
    assert r.tick == 0 and r.ekf.cycles_used == 0  # refused calls change nothing
    assert tick() == lib.NS_OK
    assert r.tick == 1
    frame = bytes(ffi.buffer(out, n[0]))
    assert lib.ns_robot_on_packet(ffi.NULL, frame, len(frame), 0) == lib.NS_ERR_ARG
    assert lib.ns_robot_on_packet(r, frame[:-1], len(frame) - 1, 0) != lib.NS_OK
    # A peer's accepted frame lands in the table; our own is ignored by it.
    peer = fw.FirmwareNode(NodeConfig(robot_id=9, tiles_x=2, tiles_y=2))
    pframe = peer.on_tick(0, Pose(11, 12, 13), [])[0]
    assert lib.ns_robot_on_packet(r, frame, len(frame), 0) == lib.NS_OK
    assert lib.ns_robot_on_packet(r, pframe[:-1] + b"x", len(pframe), 0) != lib.NS_OK
    from netsim.cstack.robot import FirmwareTableView
    assert FirmwareTableView(ffi.addressof(r.table)).positions_cm(0) == []
    assert lib.ns_robot_on_packet(r, pframe, len(pframe), 5) == lib.NS_OK
    assert FirmwareTableView(ffi.addressof(r.table)).positions_cm(10) == [(9, 11, 12)]


_AGENTS: list = []


def _digests(cfg):
    import sys
    from pathlib import Path

    from netsim.runs import engine_run as sim

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "netsim" / "runs"))
    try:
        import test_reference_runs as ref
    finally:
        sys.path.pop(0)
    _AGENTS.clear()
    orig = sim.Simulation

    def keep(engine_cfg, world, agents):  # record the agents the run built
        _AGENTS.extend(agents)
        return orig(engine_cfg, world, agents)
    sim.Simulation = keep
    try:
        result = sim.run_simulation(cfg)
    finally:
        sim.Simulation = orig
    d = ref.run_digests(result)
    host = ("stack", "wall_s", "real_time_factor")  # the stack's name and the host's speed
    summary = {k: v for k, v in result.summary.items() if k not in host}
    return d, summary, result


@pytest.mark.parametrize("robots,duration,seed", [(8, 5.0, 1), (5, 4.0, 7), (40, 2.0, 0)])
def test_whole_run_firmware_equals_python(robots, duration, seed):
    """Same seed => identical packets, receptions, ticks, maps, trajectories and commands.

    The 40-robot case is the reference runs' dense room (many neighbours: masking and
    cohesion at work).
    """
    from netsim.agents.firmware import FirmwareRobotAgent
    from netsim.scenario import load_scenario, with_overrides

    if robots == 40:
        import sys
        from pathlib import Path

        sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "netsim" / "runs"))
        try:
            import test_reference_runs as ref
        finally:
            sys.path.pop(0)
        base = ref._dense(robots, duration, seed)
    else:
        base = load_scenario(None, robots=robots, duration=duration, seed=seed)
    d_py, s_py, _ = _digests(with_overrides(base, stack="python"))
    d_fw, s_fw, r_fw = _digests(with_overrides(base, stack="firmware"))
    assert {k: v for k, v in d_fw.items() if k != "summary"} == \
        {k: v for k, v in d_py.items() if k != "summary"}
    assert {k: repr(v) for k, v in s_fw.items()} == {k: repr(v) for k, v in s_py.items()}
    assert r_fw.summary["stack"] == "firmware"
    # the engine drives each agent through the update meter's wrapper (MeteredAgent)
    assert all(type(getattr(a, "wrapped", a)) is FirmwareRobotAgent for a in _AGENTS)


def test_firmware_run_uses_the_c_robot(monkeypatch):
    from netsim.agents import firmware as firmware_robot
    from netsim.runs.engine_run import run_simulation
    from netsim.scenario import load_scenario, with_overrides

    ticks = []
    orig = firmware_robot.FirmwareRobotAgent.on_tick

    def counting(self, now_us):
        frames = orig(self, now_us)
        ticks.append(int(self._robot.ekf_applied))
        return frames
    monkeypatch.setattr(firmware_robot.FirmwareRobotAgent, "on_tick", counting)
    # 5 s: the robots calibrate for 1 s, and the first flat, mapped faces the filter may
    # localise against appear after about 2 s of driving.
    run_simulation(with_overrides(load_scenario(None, robots=4, duration=5.0, seed=2),
                                  stack="firmware"))
    assert len(ticks) == 4 * 100
    assert sum(ticks) > 0  # beam updates were applied by the C filter


# ---- the sans-IO robot against the C robot, tick by tick -------------------------------------
class _Inputs:
    """The C robot agent's stand-in world: this tick's odometry and gyro of each robot."""

    def __init__(self, max_range_m: float) -> None:
        from types import SimpleNamespace

        self.sensor = SimpleNamespace(max_range_m=max_range_m)
        self.odo: dict[int, tuple[float, float]] = {}
        self.gyro_rad: dict[int, float] = {}
        self.scans: dict[int, tuple] = {}

    def odometry(self, i):
        return self.odo[i]

    def gyro(self, i):
        return self.gyro_rad[i]

    def scan(self, i):
        import numpy as np

        ranges, hits = self.scans[i]
        return np.array(ranges, dtype=float), np.array(hits, dtype=bool)


N_BEAMS = 16
MAX_RANGE_M = 0.3


class _Draws:
    """A twin run's inputs, from one seed (Hypothesis draws the seed and the run's shape)."""

    def __init__(self, seed: int) -> None:
        import random

        self._rng = random.Random(seed)

    def floats(self, lo: float, hi: float) -> float:
        return self._rng.uniform(lo, hi)

    def integers(self, lo: int, hi: int) -> int:
        return self._rng.randint(lo, hi)

    def booleans(self) -> bool:
        return self.integers(0, 1) == 1


def _aimed_scan(draw, me, others):
    """Random returns, plus a return on each other robot that lies within reach of a beam."""
    x, y, th = me
    ranges = [draw.floats(0.0, MAX_RANGE_M) for _ in range(N_BEAMS)]
    hits = [draw.booleans() for _ in range(N_BEAMS)]
    for ox, oy in others:
        d_m = math.hypot(ox - x, oy - y) / 100
        if 0.02 < d_m < MAX_RANGE_M and draw.integers(0, 3) > 0:
            bearing = (math.atan2(oy - y, ox - x) - th) % (2 * math.pi)
            k = round(bearing / (2 * math.pi / N_BEAMS)) % N_BEAMS
            ranges[k], hits[k] = d_m, True
    return ranges, hits


def _twin_run(draw, n_robots, calibration_ticks, ticks):
    """Drive netsim_protocol.robot.Robot and ns_robot (through its agent) with the same inputs.

    Robots close together (masking and cohesion at work), random wheel travel, a raw gyro
    with a turn-on bias (each side calibrates it: the Python robot itself, the C robot's
    agent for it), random returns plus returns aimed at the other robots, frames delivered,
    dropped or corrupted at random, on a jittered clock. Every tick: the same frames, the
    same command, masking, header pose, estimate, EKF updates, controller state and
    neighbours; at the end the same maps. Returns (masked returns, EKF updates) in all.
    """
    import numpy as np
    from netsim_protocol.node import Node
    from netsim_protocol.robot import Gyro, Odometry, Robot, RobotConfig, Scan
    from netsim_protocol.tfc import Tfc, TfcConfig

    from netsim.agents.firmware import FirmwareRobotAgent

    angles = [2 * math.pi * k / N_BEAMS for k in range(N_BEAMS)]
    angles_q = beam_angles_crad_q(N_BEAMS)
    world = _Inputs(MAX_RANGE_M)
    commands = np.zeros((n_robots, 2))
    masked_c: dict[int, list[bool]] = {}
    ekf_cfg = EkfConfig(max_range_cm=MAX_RANGE_M * 100)
    tfc_cfg = TfcConfig(radio_range_m=1.0, v_max_m_s=0.08, safety_stop_m=0.05)
    py, fw_agents = [], []
    for i in range(n_robots):
        x, y = draw.floats(24.0, 40.0), draw.floats(24.0, 40.0)
        th = draw.floats(-3.0, 3.0)
        nc = NodeConfig(robot_id=i, tiles_x=4, tiles_y=4)
        py.append(Robot(i, Node(nc), FixedEkf(ekf_cfg, x, y, th), Tfc(tfc_cfg),
                        RobotConfig(tuple(angles), tuple(angles_q), int(MAX_RANGE_M * 1000),
                                    calibration_ticks=calibration_ticks)))
        fw_agents.append(FirmwareRobotAgent(
            i, world, fw.FirmwareNode(nc), FixedEkf(ekf_cfg, x, y, th), Tfc(tfc_cfg),
            commands, angles, angles_q, calibration_ticks=calibration_ticks, scan=world.scan,
            on_masked=lambda i, m, h: masked_c.__setitem__(i, m.tolist())))
    bias = [draw.floats(-0.02, 0.02) for _ in range(n_robots)]
    last_us: list[int | None] = [None] * n_robots
    masked_total = applied_total = 0
    for k in range(ticks):
        frames = {}
        for i in range(n_robots):
            now_us = 50_000 * k + 1_000 * i + draw.integers(0, 999)
            others = [q.ekf.pose()[:2] for j, q in enumerate(py) if j != i]
            ranges, hits = _aimed_scan(draw, py[i].ekf.pose(), others)
            dl = draw.floats(-0.002, 0.006)
            dr = dl + draw.floats(-0.002, 0.002)
            g = bias[i] + draw.floats(-0.01, 0.01)
            world.odo[i], world.gyro_rad[i], world.scans[i] = (dl, dr), g, (ranges, hits)
            prev = last_us[i]
            dt_s = 0.05 if prev is None else (now_us - prev) / 1e6
            last_us[i] = now_us
            f_c = fw_agents[i].on_tick(now_us)
            f_py, cmd = py[i].on_tick(now_us // 1000, Odometry(dl, dr), Gyro(g, dt_s),
                                      Scan(ranges, hits))
            c, p = fw_agents[i], py[i]
            where = f"tick {k} robot {i}"
            assert f_py == f_c, where
            assert cmd == tuple(commands[i]), where
            assert tuple(masked_c[i]) == p.masked, where
            assert c.last_pose == p.header_pose, where
            assert c.ekf.pose_q16() == p.ekf.pose_q16(), where
            assert c.ekf.cycles_used == p.ekf.cycles_used, where
            assert int(c._robot.ekf_applied) == p.ekf_applied, where
            assert int(c._robot.n_neighbours) == p.n_neighbours, where
            assert (c.tfc.target, c.tfc.searches, c.tfc.done) == \
                (p.tfc.target, p.tfc.searches, p.tfc.done), where
            masked_total += sum(p.masked)
            applied_total += p.ekf_applied
            frames[i] = (f_py[0], now_us)
        for i, (frame, sent_us) in frames.items():
            for j in range(n_robots):
                if j == i or draw.integers(0, 3) == 0:
                    continue  # not heard
                if draw.integers(0, 9) == 0:
                    b = bytearray(frame)
                    b[draw.integers(0, len(b) - 1)] ^= 0x10
                    heard = bytes(b)
                else:
                    heard = frame
                rx_us = sent_us + 500
                accepted = py[j].on_packet(heard, rx_us // 1000)
                before = fw_agents[j].node.frames_applied
                fw_agents[j].on_frame(heard, rx_us, -50.0)
                assert fw_agents[j].node.frames_applied - before == int(accepted)
                assert fw_agents[j].table.positions_cm(rx_us // 1000) == \
                    py[j].table.positions_cm(rx_us // 1000)
    for i in range(n_robots):
        assert np.array_equal(fw_agents[i].node.classify(), py[i].node.classify())
    return masked_total, applied_total


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(2, 3), st.integers(0, 4), st.integers(10, 30))
def test_sans_io_robot_equals_the_c_robot_tick_by_tick(seed, n_robots, calibration_ticks,
                                                       ticks):
    _twin_run(_Draws(seed), n_robots, calibration_ticks, ticks)


def test_the_tick_by_tick_comparison_sees_masking_and_updates():
    """Not vacuous: a seeded run where both stacks mask returns and apply EKF updates."""
    masked, applied = _twin_run(_Draws(5), 3, 2, 40)
    assert masked > 0 and applied > 0
