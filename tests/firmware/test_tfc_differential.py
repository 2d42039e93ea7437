"""Differential tests: the C TFC controller and neighbour table against protocol/tfc.py.

Both controllers plan on real maps: a Python `Node` and a `FirmwareNode` get identical beams
(so their merged maps are equal, which is asserted), then the Python `Tfc` and the C one get
the same poses, IR returns and neighbours tick after tick. The commands must be bit-identical
(not close) and so must the plan state: target, path, searches, done, the empty-plan count.
"""

from __future__ import annotations

import dataclasses
import math
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from netsim_protocol import detmath as dm
from netsim_protocol.atop import Beam
from netsim_protocol.codec import encode_packet
from netsim_protocol.crc import crc16
from netsim_protocol.errors import LocalProtocolError
from netsim_protocol.node import Node, NodeConfig
from netsim_protocol.records import Packet, Pose
from netsim_protocol.tfc import NeighbourTable, Tfc, TfcConfig

from netsim.cstack import node as fw

pytestmark = pytest.mark.skipif(
    not fw.available(),
    reason="firmware binding netsim._firmware not built (pip install -e . or "
    "python firmware/binding/build_ffi.py)")

CELL_M = 0.02

if fw.available():
    from netsim._firmware import ffi, lib

    from netsim.cstack.tfc import FirmwareNeighbourTable, FirmwareTfc


def bits(v: float) -> bytes:
    """The IEEE bytes: 0.0 and -0.0 differ, so equality is exact identity."""
    return struct.pack("<d", v)


# ---- hypot -----------------------------------------------------------------------------------
finite = st.floats(allow_nan=False, allow_infinity=False)


@given(finite, finite)
def test_hypot_is_detmaths(x, y):
    out = ffi.new("double *")
    assert lib.ns_tfc_hypot(x, y, out) == lib.NS_OK
    assert bits(out[0]) == bits(dm.hypot(x, y))


def test_hypot_rejects_non_finite_and_null():
    out = ffi.new("double *")
    for x, y in ((math.inf, 1.0), (1.0, -math.inf), (math.nan, 0.0)):
        assert lib.ns_tfc_hypot(x, y, out) == lib.NS_ERR_ARG
    assert lib.ns_tfc_hypot(1.0, 2.0, ffi.NULL) == lib.NS_ERR_ARG


# ---- maps through real nodes ---------------------------------------------------------------
@st.composite
def map_beams(draw, w_fine: int, h_fine: int) -> list[Beam]:
    """Beams that carve free space and place walls: a swept block (the whole map sometimes: a
    fully known map, so "done" can happen), radial scans and random hits."""
    beams = []
    # A swept block from the corner (free, its edge a frontier); the whole map sometimes.
    sweep_w = draw(st.sampled_from([0, w_fine, draw(st.integers(1, w_fine))]))
    sweep_h = draw(st.sampled_from([h_fine, draw(st.integers(1, h_fine))]))
    for y in range(0, sweep_h if sweep_w else 0, 2):
        beams.append(Beam(0, y, sweep_w - 1, y, False))
    for _ in range(draw(st.integers(1, 3))):
        x0, y0 = draw(st.integers(0, w_fine - 1)), draw(st.integers(0, h_fine - 1))
        for _ in range(draw(st.integers(1, 12))):
            beams.append(Beam(x0, y0, x0 + draw(st.integers(-40, 40)),
                              y0 + draw(st.integers(-40, 40)), draw(st.booleans())))
    for _ in range(draw(st.integers(0, 6))):
        x0, y0 = draw(st.integers(-2, w_fine + 2)), draw(st.integers(-2, h_fine + 2))
        beams.append(Beam(x0, y0, x0 + draw(st.integers(-20, 20)),
                          y0 + draw(st.integers(-20, 20)), True))
    return beams


def feed(py: Node, c: fw.FirmwareNode, beams: list[Beam]) -> None:
    """The same beams into both nodes, at most the firmware's per-tick limit at a time."""
    pose = Pose(0, 0, 0)
    step = lib.NS_CFG_MAX_BEAMS
    for k in range(0, max(1, len(beams)), step):
        chunk = beams[k:k + step]
        assert py.on_tick(0, pose, chunk) == c.on_tick(0, pose, chunk)


@st.composite
def tfc_configs(draw) -> TfcConfig:
    slow = draw(st.floats(0.02, 0.3))
    return TfcConfig(
        v_max_m_s=draw(st.floats(0.01, 0.5)),
        omega_max_rad_s=draw(st.floats(0.1, 5.0)),
        heading_gain=draw(st.floats(0.1, 10.0)),
        w_frontier=draw(st.floats(0.0, 3.0)),
        w_repulse=draw(st.floats(0.0, 3.0)),
        w_separation=draw(st.floats(0.0, 3.0)),
        w_cohesion=draw(st.floats(0.0, 3.0)),
        repulse_range_m=draw(st.floats(0.01, 0.3)),
        separation_m=draw(st.floats(0.01, 0.5)),
        safety_slow_m=slow,
        safety_stop_m=draw(st.floats(0.0, slow * 0.99)),
        radio_range_m=draw(st.floats(0.05, 2.0)),
        cohesion_frac=draw(st.floats(0.05, 1.0)),
        k_neighbours=draw(st.integers(0, 4)),
        replan_every_ticks=draw(st.integers(1, 12)),
        bfs_max_cells=draw(st.sampled_from([1, 3, 7, 40, 200, 20000])),
        lookahead_cells=draw(st.integers(1, 8)),
        min_known_cells=draw(st.integers(1, 120)),
        done_after_plans=draw(st.integers(1, 4)),
    )


def same_state(py: Tfc, c: FirmwareTfc, where: str) -> None:
    assert c.done == py.done, where
    assert c.target == py.target, where
    assert c.searches == py.searches, where
    assert c.path == py._path, where
    assert c.empty_plans == py._empty_plans, where
    assert c.last_plan == py._last_plan, where


coord = st.floats(-0.1, 1.1)


@st.composite
def messy_neighbours(draw, x: float, y: float) -> list[tuple[float, float]]:
    """3-6 neighbours with random low bits (from a seeded Random: hypothesis's floats()
    favours short values whose sums are exact, so a compensated or reordered sum would hide;
    with three or more terms CPython 3.12's sum() differs from a left-to-right one)."""
    rng = draw(st.randoms(use_true_random=False))
    return [(x + rng.uniform(-0.8, 0.8), y + rng.uniform(-0.8, 0.8))
            for _ in range(draw(st.integers(3, 6)))]


@st.composite
def cell_edges(draw, cells: int) -> float:
    """A coordinate at (or one ulp beside) a multiple of the cell size."""
    k = draw(st.integers(-2, cells + 1))
    v = draw(st.sampled_from([k * CELL_M, k / 50]))
    return draw(st.sampled_from([v, math.nextafter(v, math.inf), math.nextafter(v, -math.inf)]))


@settings(max_examples=120)  # each example runs two controllers for up to 40 ticks
@given(st.data())
def test_tfc_commands_identical(data):
    tx, ty = data.draw(st.integers(1, 5)), data.draw(st.integers(1, 4))
    config = NodeConfig(robot_id=3, tiles_x=tx, tiles_y=ty)
    py_node, c_node = Node(config), fw.FirmwareNode(config)
    w_fine, h_fine = tx * 16, ty * 16
    feed(py_node, c_node, data.draw(map_beams(w_fine, h_fine)))
    tcfg = data.draw(tfc_configs())
    if data.draw(st.booleans()):
        # Cohesion over several neighbours in force (every neighbour beyond the keep radius),
        # so the centroid's summation order reaches the command.
        tcfg = dataclasses.replace(tcfg, k_neighbours=data.draw(st.integers(3, 4)),
                                   cohesion_frac=0.05, radio_range_m=1.0)
    py, c = Tfc(tcfg), FirmwareTfc(c_node, tcfg)
    n_beams = data.draw(st.integers(0, 16))
    angles = data.draw(st.lists(st.floats(-7.0, 7.0), min_size=n_beams, max_size=n_beams))
    x = data.draw(st.floats(0.0, tx * 0.16))
    y = data.draw(st.floats(0.0, ty * 0.16))
    th = data.draw(st.floats(-4.0, 4.0))
    tick = data.draw(st.integers(0, 3))
    for k in range(data.draw(st.integers(1, 40))):
        if data.draw(st.integers(0, 4)) == 0:  # the map grows between some ticks
            feed(py_node, c_node, data.draw(map_beams(w_fine, h_fine)))
        cls = py_node.classify()
        assert (c_node.classify() == cls).all()
        move = data.draw(st.sampled_from(["walk"] * 6 + ["jump", "off", "edge"]))
        if move == "walk":  # mostly small steps inside the map, as a robot moves
            x = min(max(x + data.draw(st.floats(-0.03, 0.03)), 0.0), tx * 0.16)
            y = min(max(y + data.draw(st.floats(-0.03, 0.03)), 0.0), ty * 0.16)
        elif move == "jump":  # a pose correction, sometimes just off the map
            x, y = data.draw(coord) * tx * 0.16, data.draw(coord) * ty * 0.16
        elif move == "edge":  # on a cell boundary, where x // 0.02 and floor(x / 0.02) differ
            x, y = data.draw(cell_edges(tx * 8)), data.draw(cell_edges(ty * 8))
        else:
            x, y = data.draw(st.floats(-2.0, 2.0)), data.draw(st.floats(-2.0, 2.0))
        th += data.draw(st.floats(-0.5, 0.5))
        ranges = data.draw(st.lists(st.floats(0.0, 0.4), min_size=n_beams, max_size=n_beams))
        hits = data.draw(st.lists(st.booleans(), min_size=n_beams, max_size=n_beams))
        if data.draw(st.booleans()):
            nbrs = data.draw(messy_neighbours(x, y))
        else:
            nbrs = data.draw(st.lists(st.tuples(st.floats(x - 0.8, x + 0.8),
                                                st.floats(y - 0.8, y + 0.8)), max_size=6))
        if nbrs and data.draw(st.booleans()):
            nbrs.append(nbrs[0])  # equal distances: the sort's tie on the index
        tick += data.draw(st.integers(1, 3))
        a = py.command(tick, (x, y, th), cls, ranges, hits, angles, nbrs)
        b = c.command(tick, (x, y, th), cls, ranges, hits, angles, nbrs)
        where = f"tick {k}"
        assert (bits(b[0]), bits(b[1])) == (bits(a[0]), bits(a[1])), where
        same_state(py, c, where)


@given(st.integers(-64, 64), st.integers(-64, 64), st.integers(1, 3),
       st.lists(st.tuples(st.integers(-40, 40), st.integers(-40, 40)), min_size=1, max_size=4),
       st.permutations(range(8)))
def test_tfc_neighbour_distance_ties(xq, yq, k, offsets, perm):
    """Neighbours at exactly equal distances (dyadic coordinates, mirrored offsets): the sort
    breaks ties by index, which picks the cohesion neighbours and the separation order."""
    scale = 2.0 ** -7
    x, y = 0.5 + xq * scale, 0.5 + yq * scale
    mirrored = []
    for a, b in offsets:
        mirrored += [(a, b), (b, a), (-a, b), (a, -b), (-b, -a), (b, -a), (-a, -b), (-b, a)]
    chosen = [mirrored[i % len(mirrored)] for i in perm]
    nbrs = [(x + a * scale, y + b * scale) for a, b in chosen]
    config = NodeConfig(robot_id=1, tiles_x=8, tiles_y=8)
    py_node, c_node = Node(config), fw.FirmwareNode(config)
    cls = py_node.classify()
    for sep in (0.12, 0.6):
        tcfg = TfcConfig(k_neighbours=k, separation_m=sep, cohesion_frac=0.05)
        py, c = Tfc(tcfg), FirmwareTfc(c_node, tcfg)
        a = py.command(0, (x, y, 0.3), cls, [], [], [], nbrs)
        b = c.command(0, (x, y, 0.3), cls, [], [], [], nbrs)
        assert (bits(b[0]), bits(b[1])) == (bits(a[0]), bits(a[1]))


def test_tfc_done_after_plans_on_a_known_room():
    """A fully known map has no frontier: done after done_after_plans exhausted searches."""
    config = NodeConfig(robot_id=1, tiles_x=2, tiles_y=2)
    py_node, c_node = Node(config), fw.FirmwareNode(config)
    feed(py_node, c_node, [Beam(0, y, 31, y, False) for y in range(32)])
    tcfg = TfcConfig(replan_every_ticks=1, done_after_plans=3, min_known_cells=50)
    py, c = Tfc(tcfg), FirmwareTfc(c_node, tcfg)
    cls = py_node.classify()
    for tick in range(6):
        a = py.command(tick, (0.15, 0.15, 0.0), cls, [], [], [])
        b = c.command(tick, (0.15, 0.15, 0.0), cls, [], [], [])
        assert a == b
        same_state(py, c, f"tick {tick}")
    assert c.done and c.searches == 3 and b == (0.0, 0.0)


def test_tfc_plan_identical_on_random_maps():
    """Tfc.plan alone from every start cell of a few maps (frontier search and path)."""
    import random
    rng = random.Random(7)
    for _ in range(6):
        config = NodeConfig(robot_id=1, tiles_x=3, tiles_y=2)
        py_node, c_node = Node(config), fw.FirmwareNode(config)
        beams = []
        for _ in range(4):
            x0, y0 = rng.randrange(48), rng.randrange(32)
            beams += [Beam(x0, y0, x0 + rng.randrange(-40, 40), y0 + rng.randrange(-40, 40),
                           rng.random() < 0.5) for _ in range(12)]
        feed(py_node, c_node, beams)
        cls = py_node.classify()
        for limit in (5, 20000):
            py, c = Tfc(TfcConfig(bfs_max_cells=limit)), FirmwareTfc(c_node,
                                                                     TfcConfig(bfs_max_cells=limit))
            for sy in range(-1, 17):
                for sx in range(-1, 25):
                    py.plan(cls, (sx, sy))
                    c.plan(cls, (sx, sy))
                    same_state(py, c, f"start {(sx, sy)} limit {limit}")


def test_tfc_refuses_bad_inputs():
    config = NodeConfig(robot_id=1, tiles_x=1, tiles_y=1)
    c = FirmwareTfc(fw.FirmwareNode(config))
    ok = (0.05, 0.05, 0.0)
    for bad in ((math.nan, 0.0, 0.0), (0.0, math.inf, 0.0), (0.0, 0.0, math.nan),
                (2e9, 0.0, 0.0)):
        with pytest.raises(LocalProtocolError):
            c.command(0, bad, None, [], [], [])
    for ranges, angles in (([-0.1], [0.0]), ([math.nan], [0.0]), ([0.1], [math.inf])):
        with pytest.raises(LocalProtocolError):
            c.command(0, ok, None, ranges, [True], angles)
    n = lib.NS_CFG_MAX_BEAMS + 1
    with pytest.raises(LocalProtocolError):
        c.command(0, ok, None, [0.1] * n, [True] * n, [0.0] * n)
    with pytest.raises(LocalProtocolError):
        c.command(0, ok, None, [], [], [], [(0.0, 0.0)] * (lib.NS_CFG_TFC_MAX_NEIGHBOURS + 1))
    with pytest.raises(LocalProtocolError):
        c.command(0, ok, None, [0.1], [True, False], [0.0])
    assert c.searches == 0  # refused calls change nothing


def test_tfc_config_ranges_match_python():
    cfg = ffi.new("ns_tfc_config_t *")
    assert lib.ns_tfc_config_default(cfg) == lib.NS_OK
    d = TfcConfig()
    for name in ("v_max_m_s", "omega_max_rad_s", "heading_gain", "w_frontier", "w_repulse",
                 "w_separation", "w_cohesion", "repulse_range_m", "separation_m",
                 "safety_slow_m", "safety_stop_m", "radio_range_m", "cohesion_frac",
                 "k_neighbours", "replan_every_ticks", "bfs_max_cells", "lookahead_cells",
                 "min_known_cells", "done_after_plans"):
        assert getattr(cfg, name) == getattr(d, name), name
    node = fw.FirmwareNode(NodeConfig(robot_id=1, tiles_x=1, tiles_y=1))
    for field, value in (("v_max_m_s", 0.0), ("w_cohesion", -1.0), ("safety_stop_m", 0.12),
                         ("cohesion_frac", 1.5), ("k_neighbours", 255), ("bfs_max_cells", 0),
                         ("replan_every_ticks", 0), ("lookahead_cells", 10001),
                         ("heading_gain", math.nan)):
        kwargs = {field: value}
        with pytest.raises(LocalProtocolError):
            TfcConfig(**kwargs)
        raw = ffi.new("ns_tfc_config_t *")
        assert lib.ns_tfc_config_default(raw) == lib.NS_OK
        setattr(raw, field, value)
        t = ffi.new("ns_tfc_t *")
        assert lib.ns_tfc_init(t, raw) == lib.NS_ERR_ARG, field
    assert node is not None


# ---- the neighbour table -------------------------------------------------------------------
def frame_from(sender: int, x: int, y: int, heading: int) -> bytes:
    return encode_packet(Packet(sender, 0, Pose(x, y, heading), ()))


IDS = st.one_of(st.integers(0, 300), st.integers(0, 65534))


@st.composite
def table_ops(draw):
    ops = []
    for _ in range(draw(st.integers(1, 40))):
        kind = draw(st.sampled_from(["note", "frame", "bad", "raw", "ask"]))
        now = draw(st.integers(0, 10000))
        if kind == "note":
            ops.append(("note", (draw(IDS), draw(st.integers(-32768, 32767)),
                                 draw(st.integers(-32768, 32767)), draw(st.integers(0, 255)),
                                 now)))
        elif kind == "frame":
            ops.append(("frame", (frame_from(draw(IDS),
                                             draw(st.integers(-32768, 32767)),
                                             draw(st.integers(-32768, 32767)),
                                             draw(st.integers(0, 255))), now)))
        elif kind == "bad":
            f = bytearray(frame_from(draw(IDS), 1, 2, 3))
            f[draw(st.integers(0, len(f) - 1))] ^= draw(st.integers(1, 255))
            ops.append(("frame", (bytes(f), now)))
        elif kind == "raw":
            body = draw(st.binary(max_size=14))
            if draw(st.booleans()):
                body += crc16(body).to_bytes(2, "little")  # passes the CRC: sender may be 65535
            ops.append(("frame", (body, now)))
        else:
            ops.append(("ask", now))
    return ops


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 65534), st.lists(st.tuples(st.integers(0, 700), st.integers(0, 3000)),
                                       min_size=250, max_size=600))
def test_neighbour_table_replacement_identical(own, notes):
    """More senders than the C table holds (NS_CFG_TFC_MAX_NEIGHBOURS): both replace alike."""
    py, c = NeighbourTable(own, 10**6), FirmwareNeighbourTable(own, 10**6)
    assert py.capacity == c.capacity
    for k, (sender, now) in enumerate(notes):
        py.note(sender, k, -k, 0, now)
        c.note(sender, k, -k, 0, now)
    assert c.positions_cm(3000) == py.positions_cm(3000)
    assert len(py.positions_cm(3000)) <= py.capacity


@given(st.integers(0, 65534), st.integers(1, 5000), table_ops())
def test_neighbour_table_identical(own, max_age, ops):
    py, c = NeighbourTable(own, max_age), FirmwareNeighbourTable(own, max_age)
    for kind, arg in ops:
        if kind == "note":
            py.note(*arg)
            c.note(*arg)
        elif kind == "frame":
            assert c.note_frame(*arg) == py.note_frame(*arg)
        else:
            assert c.positions_cm(arg) == py.positions_cm(arg)
    for now in (0, 5000, 20000):
        assert c.positions_cm(now) == py.positions_cm(now)


def test_neighbour_table_null_and_sizes():
    t = ffi.new("ns_nbr_table_t *")
    n = ffi.new("size_t *")
    out = ffi.new("ns_nbr_pos_t[]", 1)
    assert lib.ns_nbr_init(ffi.NULL, 0, 10) == lib.NS_ERR_ARG
    assert lib.ns_nbr_init(t, 0, 0) == lib.NS_ERR_ARG
    assert lib.ns_nbr_init(t, 0, 10**9 + 1) == lib.NS_ERR_ARG
    assert lib.ns_nbr_init(t, 0, 100) == lib.NS_OK
    assert lib.ns_nbr_note(ffi.NULL, 1, 0, 0, 0, 0) == lib.NS_ERR_ARG
    assert lib.ns_nbr_note_frame(t, ffi.NULL, 5, 0) == lib.NS_ERR_ARG
    assert lib.ns_nbr_note_frame(t, b"\x00" * 11, 11, 0) == lib.NS_ERR_SHORT
    assert lib.ns_nbr_positions(t, 0, ffi.NULL, 1, n) == lib.NS_ERR_ARG
    for s in (1, 2):
        assert lib.ns_nbr_note(t, s, s, s, 0, 0) == lib.NS_OK
    assert lib.ns_nbr_positions(t, 0, out, 1, n) == lib.NS_ERR_SHORT
    assert n[0] == 2 and out[0].id == 1


# ---- the centroid's summation order (CPython 3.12's compensated sum) ----------------------

def _naive(xs: list[float]) -> float:
    total = 0.0
    for v in xs:
        total += v
    return total


def summation_cases(n_cases: int, k: int = 4) -> list[tuple[tuple[float, float, float],
                                                            list[tuple[float, float]]]]:
    """Poses and k neighbours whose coordinate sums differ between a correctly rounded
    (math.fsum; CPython 3.12+'s sum() is compensated, nearly always the same) and a plain
    left-to-right sum, placed so the cohesion pull alone sets the command: it lies 0.2-0.6 m
    away (outside separation and cohesion_frac * radio range = 0.05 m) and within 0.3 rad
    of the heading (omega is not clamped, cos(err) > 0)."""
    import random
    rng = random.Random(3120)
    cases = []
    while len(cases) < n_cases:
        x, y = rng.uniform(0.3, 1.0), rng.uniform(0.3, 1.0)
        bearing, dist = rng.uniform(-math.pi, math.pi), rng.uniform(0.2, 0.6)
        cx, cy = x + dist * math.cos(bearing), y + dist * math.sin(bearing)
        nbrs = [(cx + rng.uniform(-0.04, 0.04), cy + rng.uniform(-0.04, 0.04))
                for _ in range(k)]
        xs, ys = [p[0] for p in nbrs], [p[1] for p in nbrs]
        if math.fsum(xs) == _naive(xs) and math.fsum(ys) == _naive(ys):
            continue
        cases.append(((x, y, bearing + rng.uniform(-0.3, 0.3)), nbrs))
    return cases


def test_centroid_sum_order_identical():
    """Regression (decision 0801): the centroid used Python's sum(), compensated on CPython
    3.12+ while C adds left to right; on main this failed under 3.12 (1,503 of 20,001 random
    cases with k_neighbours = 4) and passed under 3.11. Every case here has a naive sum that
    differs from the correctly rounded one, and the cohesion pull alone sets the command."""
    config = NodeConfig(robot_id=1, tiles_x=8, tiles_y=8)
    py_node, c_node = Node(config), fw.FirmwareNode(config)
    cls = py_node.classify()  # all unknown: no path, so no frontier force
    tcfg = TfcConfig(k_neighbours=4, cohesion_frac=0.05, w_frontier=0.0, w_cohesion=1.0)
    moved = 0
    for pose, nbrs in summation_cases(300):
        py, c = Tfc(tcfg), FirmwareTfc(c_node, tcfg)
        a = py.command(0, pose, cls, [], [], [], nbrs)
        b = c.command(0, pose, cls, [], [], [], nbrs)
        assert (bits(b[0]), bits(b[1])) == (bits(a[0]), bits(a[1])), (pose, nbrs)
        moved += a[0] > 0.0 and a[1] != 0.0
    assert moved == 300  # the pull reached the command in every case
