import math

import numpy as np
import pytest
from netsim_protocol.errors import LocalProtocolError
from netsim_protocol.node import Node, NodeConfig
from netsim_protocol.records import Pose
from netsim_protocol.tfc import PATH_KEEP_CELLS, NeighbourTable, Tfc, TfcConfig

ANGLES = [k * 2 * math.pi / 8 for k in range(8)]
NO_HITS = ([0.3] * 8, [False] * 8)


def room(w=40, h=20):
    cls = np.full((h, w), -1, dtype=np.int8)
    cls[0, :] = cls[-1, :] = 1
    cls[:, 0] = cls[:, -1] = 1
    return cls


def test_nearest_frontier_and_path():
    cls = room()
    cls[:, 30:] = 0  # unknown on the right
    cls[0, 30:] = 1
    t = Tfc()
    t.plan(cls, (5, 10))
    assert t.target == (29, 10)
    # Every path step is 4-connected.
    path = [(5, 10)] + t._path
    steps = zip(path[:-1], path[1:], strict=True)
    assert all(abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1 for a, b in steps)
    v, w = t.command_si(0, (5.5 * 0.02, 10.5 * 0.02, 0.0), cls, *NO_HITS, ANGLES)
    assert v > 0 and abs(w) < 0.2  # straight ahead to the right
    v, w = t.command_si(100, (5.5 * 0.02, 10.5 * 0.02, math.pi / 2), cls, *NO_HITS, ANGLES)
    assert w < 0  # facing up: turn right (clockwise) towards the frontier


def test_done_when_no_frontier_is_left():
    cls = room()
    t = Tfc(TfcConfig(replan_every_ticks=1))
    for tick in range(0, 10, 2):
        v, w = t.command_si(tick, (0.2, 0.2, 0.0), cls, *NO_HITS, ANGLES)
    assert t.done and (v, w) == (0.0, 0.0)


def test_not_done_while_nothing_is_known():
    cls = np.zeros((20, 20), dtype=np.int8)
    t = Tfc(TfcConfig(replan_every_ticks=1))
    for tick in range(0, 20, 2):
        v, w = t.command_si(tick, (0.2, 0.2, 0.0), cls, *NO_HITS, ANGLES)
    assert not t.done and v > 0  # wanders ahead to see something


def test_safety_envelope_scales_speed():
    cls = room()
    cls[:, 30:] = 0
    c = TfcConfig()
    t = Tfc(c)
    ranges = [0.3] * 8
    hits = [False] * 8
    pose = (5.5 * 0.02, 10.5 * 0.02, 0.0)
    v_free, _ = t.command_si(0, pose, cls, ranges, hits, ANGLES)
    ranges[0], hits[0] = c.safety_stop_m, True
    v_stop, _ = t.command_si(1, pose, cls, ranges, hits, ANGLES)
    ranges[0] = (c.safety_stop_m + c.safety_slow_m) / 2
    v_half, _ = t.command_si(2, pose, cls, ranges, hits, ANGLES)
    assert v_stop == 0.0 < v_half < v_free


def test_repulsion_turns_away_from_a_close_obstacle():
    cls = np.zeros((20, 20), dtype=np.int8)
    t = Tfc(TfcConfig(w_frontier=0.0))
    ranges, hits = [0.3] * 8, [False] * 8
    ranges[1], hits[1] = 0.05, True  # 45 degrees to the left
    v, w = t.command_si(0, (0.2, 0.2, 0.0), cls, ranges, hits, ANGLES)
    assert w < 0


def test_cohesion_pulls_towards_far_neighbours():
    cls = np.zeros((20, 20), dtype=np.int8)
    cfg = TfcConfig(w_frontier=0.0, radio_range_m=1.0, cohesion_frac=0.5, k_neighbours=1)
    t = Tfc(cfg)
    v, w = t.command_si(0, (0.2, 0.2, 0.0), cls, *NO_HITS, ANGLES, neighbours_m=[(0.2, 1.0)])
    assert w > 0  # neighbour straight "up": turn left
    near = t.command_si(1, (0.2, 0.2, 0.0), cls, *NO_HITS, ANGLES, neighbours_m=[(0.2, 0.5)])
    assert near == (0.0, 0.0)  # within half the radio range: no pull, nothing else to do


def test_neighbour_table_reads_real_headers():
    node = Node(NodeConfig(7, 2, 2))
    frame = node.on_tick(0, Pose(123, -45, 64), [])[0]
    table = NeighbourTable(own_id=1, max_age_ms=100)
    assert table.note_frame(frame, 10)
    assert table.positions_cm(50) == [(7, 123, -45)]
    assert table.positions_cm(200) == []
    bad = bytearray(frame)
    bad[3] ^= 0xFF
    assert not table.note_frame(bytes(bad), 20)
    assert not table.note_frame(b"\x10", 20)
    own = NeighbourTable(own_id=7)
    own.note_frame(frame, 0)
    assert own.positions_cm(0) == []


def test_config_errors_name_the_field():
    with pytest.raises(LocalProtocolError, match="safety_stop_m"):
        TfcConfig(safety_stop_m=0.5, safety_slow_m=0.1)
    with pytest.raises(LocalProtocolError, match="k_neighbours"):
        TfcConfig(k_neighbours=-1)


# ---- the flat-index search against the list-of-lists search it replaced -------------------
from collections import deque  # noqa: E402

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


def _plan_reference(cfg, cls, start, empty_plans):
    # Tfc.plan as first written (tuples, lists of lists); returns (target, path, empty, done).
    h, w = cls.shape
    sx, sy = start
    if not (0 <= sx < w and 0 <= sy < h):
        return None, [], empty_plans, False
    passable_m, frontier_m = Tfc.masks(cls)
    frontier = frontier_m.tolist()

    def bfs(passable):
        parent = {start: None}
        queue = deque([start])
        while queue and len(parent) <= cfg.bfs_max_cells and len(queue) <= cfg.queue_cells:
            cx, cy = queue.popleft()
            if frontier[cy][cx] and (cx, cy) != start:
                return (cx, cy), parent, False
            for nx, ny in ((cx + 1, cy), (cx, cy + 1), (cx - 1, cy), (cx, cy - 1)):
                if 0 <= nx < w and 0 <= ny < h and passable[ny][nx] and (nx, ny) not in parent:
                    parent[(nx, ny)] = (cx, cy)
                    queue.append((nx, ny))
        return None, parent, not queue

    for mask in (passable_m | frontier_m, (cls == -1) | frontier_m):
        found, parent, exhausted = bfs(mask.tolist())
        if found is not None:
            break
    if found is None:
        done = False
        if exhausted and len(parent) >= cfg.min_known_cells:
            empty_plans += 1
            done = empty_plans >= cfg.done_after_plans
        return None, [], empty_plans, done
    path = [found]
    node = parent[found]
    while node is not None and node != start:
        path.append(node)
        node = parent[node]
    path.reverse()
    return found, path[:PATH_KEEP_CELLS], 0, False


@settings(max_examples=300)
@given(st.integers(1, 30), st.integers(1, 30), st.data())
def test_plan_equals_the_list_of_lists_search(w, h, data):
    cells = data.draw(st.lists(st.sampled_from([-1, -1, -1, 0, 1]), min_size=w * h,
                               max_size=w * h))
    cls = np.array(cells, dtype=np.int8).reshape(h, w)
    start = (data.draw(st.integers(-1, w)), data.draw(st.integers(-1, h)))
    cfg = TfcConfig(bfs_max_cells=data.draw(st.sampled_from([20000, 40, 5])),
                    queue_cells=data.draw(st.sampled_from([1024, 5, 12])),
                    min_known_cells=data.draw(st.sampled_from([1, 50])), done_after_plans=2)
    t = Tfc(cfg)
    empty = 0
    for _ in range(3):  # repeated searches: the empty-plan count and done follow
        want = _plan_reference(cfg, cls, start, empty)
        t.plan(cls, start)
        assert (t.target, t._path, t._empty_plans, t.done) == want
        empty = want[2]


def _naive(xs):
    total = 0.0
    for v in xs:
        total += v
    return total


def test_commands_pinned_on_every_interpreter():
    """Decisions 0801 and 0890: the same commands on every machine and CPython (the
    controller is Q16.16 integers: nothing in it depends on the interpreter's floats). The
    cases are built so that a compensated sum() (CPython 3.12+) of the neighbour coordinates
    differs from the left-to-right one, with beams repelling (sincos), cohesion (hypot) and
    the heading error (atan2, cos) all in play; the inputs come from basic arithmetic only,
    so they too are the same everywhere."""
    import hashlib
    import random
    import struct

    rng = random.Random(801)
    cls = np.zeros((40, 40), dtype=np.int8)  # all unknown: no path
    cfg = TfcConfig(k_neighbours=4, cohesion_frac=0.05, w_frontier=0.0)
    angles = [k * 0.785 for k in range(8)]
    digest = hashlib.sha256()
    n = 0
    while n < 200:
        x, y = rng.uniform(0.2, 0.6), rng.uniform(0.2, 0.6)
        cx, cy = x + rng.uniform(-0.5, 0.5), y + rng.uniform(-0.5, 0.5)
        nbrs = [(cx + rng.uniform(-0.04, 0.04), cy + rng.uniform(-0.04, 0.04)) for _ in range(4)]
        xs, ys = [p[0] for p in nbrs], [p[1] for p in nbrs]
        if math.fsum(xs) == _naive(xs) and math.fsum(ys) == _naive(ys):
            continue
        ranges = [rng.uniform(0.03, 0.3) for _ in angles]
        hits = [rng.random() < 0.5 for _ in angles]
        v, omega = Tfc(cfg).command_si(0, (x, y, rng.uniform(-3.0, 3.0)), cls, ranges, hits,
                                    angles, nbrs)
        digest.update(struct.pack("<2d", v, omega))
        n += 1
    assert digest.hexdigest() == (
        "42940e47e1adc02be481f33a8c2de90ebdf384c04705ee62d13df5f31d787409")


def test_neighbour_table_replaces_the_entry_heard_longest_ago():
    # Decision 0812: a full table replaces the oldest entry, ties to the largest id.
    from netsim_protocol.tfc import NeighbourTable

    t = NeighbourTable(0, max_age_ms=10**6, capacity=3)
    t.note(5, 1, 1, 0, 100)
    t.note(9, 2, 2, 0, 100)
    t.note(7, 3, 3, 0, 200)
    t.note(0, 9, 9, 0, 300)  # our own: ignored, replaces nothing
    t.note(5, 4, 4, 0, 300)  # known: updated in place
    assert [p[0] for p in t.positions_cm(300)] == [5, 7, 9]
    t.note(1000, 5, 5, 0, 400)  # 9 (heard at 100) goes
    assert [p[0] for p in t.positions_cm(400)] == [5, 7, 1000]
    t.note(2, 6, 6, 0, 400)  # 7 (200) is now the oldest
    assert t.positions_cm(400) == [(2, 6, 6), (5, 4, 4), (1000, 5, 5)]
    t2 = NeighbourTable(0, capacity=2)
    t2.note(3, 0, 0, 0, 50)
    t2.note(4, 0, 0, 0, 50)
    t2.note(6, 0, 0, 0, 60)  # 3 and 4 tie at 50: the larger id, 4, goes
    assert [p[0] for p in t2.positions_cm(60)] == [3, 6]
