"""Convergence of SCC replicas under B-connected contact schedules (docs/protocol-lattice.md).

The bound tested (and proved in the doc): after updates stop, with no loss, every replica
equals the join of all states within (n - 1) * B contact steps, where a contact step is

    W = refresh_every_ticks * (3 * 4 * n_tiles + 3)  ticks

during which every edge of that step's contact graph delivers every frame both ways. W does
not depend on the budget: budget >= budget_min_bytes guarantees the refresh record fits, and
the refresh alone carries the proof (dirty deltas only make it faster). With independent loss
and duplication, convergence still happens; the test bounds it by a fixed number of steps for
the seeds drawn, which the repair argument makes overwhelmingly likely (each needed refresh is
retried every lap).
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from netsim_protocol.grid import Grid
from netsim_protocol.lattice import join_states
from netsim_protocol.node import Node, NodeConfig
from netsim_protocol.records import Pose
from test_lattice_laws import beams

TILES_X, TILES_Y = 2, 1
N_TILES = TILES_X * TILES_Y
POSE = Pose(0, 0, 0)


def contact_step_ticks(refresh_every_ticks: int, n_tiles: int) -> int:
    """W: ticks of one contact step in the proved bound."""
    return refresh_every_ticks * (3 * 4 * n_tiles + 3)


@st.composite
def b_connected_schedule(draw, n: int, b: int) -> list[list[tuple[int, int]]]:
    """(n - 1) windows of b steps; each window's union contains a random spanning tree."""
    steps: list[list[tuple[int, int]]] = []
    for _ in range(n - 1):
        window: list[set[tuple[int, int]]] = [set() for _ in range(b)]
        order = draw(st.permutations(range(n)))
        for k in range(1, n):
            parent = order[draw(st.integers(0, k - 1))]
            edge = (min(parent, order[k]), max(parent, order[k]))
            window[draw(st.integers(0, b - 1))].add(edge)
        for _ in range(draw(st.integers(0, n))):  # extra contacts
            i, j = draw(st.integers(0, n - 1)), draw(st.integers(0, n - 1))
            if i != j:
                window[draw(st.integers(0, b - 1))].add((min(i, j), max(i, j)))
        steps.extend(sorted(s) for s in window)
    return steps


def make_nodes(n: int, refresh: int, budget: int, slots: int) -> list[Node]:
    # These are the rotating refresh's proofs, so they name it (digest is the default: 0831;
    # its own convergence is tests/protocol/test_digest_convergence.py).
    return [Node(NodeConfig(i, TILES_X, TILES_Y, budget_bytes=budget,
                            refresh_every_ticks=refresh, refine_slots=slots,
                            dissemination="refresh"))
            for i in range(n)]


def join_all(grids: list[Grid]) -> Grid:
    j = grids[0]
    for g in grids[1:]:
        j = join_states(j, g)
    return j


def run_step(nodes: list[Node], edges: list[tuple[int, int]], ticks: int, tick0: int,
             rng: np.random.Generator | None = None, loss: float = 0.0,
             dup: float = 0.0) -> int:
    """Run `ticks` ticks with the step's contacts; returns the next tick index."""
    neighbours: dict[int, list[int]] = {i: [] for i in range(len(nodes))}
    for i, j in edges:
        neighbours[i].append(j)
        neighbours[j].append(i)
    for k in range(tick0, tick0 + ticks):
        out = [node.on_tick(k, POSE, [])[0] for node in nodes]
        for i, frame in enumerate(out):
            for j in neighbours[i]:
                copies = 1
                if rng is not None:
                    if rng.random() < loss:
                        copies = 0
                    elif rng.random() < dup:
                        copies = 2
                for _ in range(copies):
                    nodes[j].on_packet(frame, k)
    return tick0 + ticks


def updates(nodes: list[Node], data, ticks: int) -> int:
    """Local mapping with every frame lost, until no change is pending anywhere.

    Afterwards no dirty delta is left to carry the initial states: only the refresh can
    (relayed changes still travel as deltas, as they should).
    """
    k = 0
    for k in range(ticks):
        for node in nodes:
            node.on_tick(k, POSE, data.draw(beams(8)))
    while any(node.grid.masks for node in nodes):
        k += 1
        for node in nodes:
            node.on_tick(k, POSE, [])
    return k + 1


@settings(max_examples=60)
@given(st.data(), st.integers(2, 6), st.integers(1, 3), st.sampled_from([1, 2]),
       st.sampled_from([82, 110]), st.sampled_from([1, 2]))
def test_lossless_convergence_within_n_minus_1_times_b_contact_steps(data, n, b, refresh,
                                                                     budget, slots):
    nodes = make_nodes(n, refresh, budget, slots)
    tick = updates(nodes, data, data.draw(st.integers(1, 3)))
    target = join_all([node.grid for node in nodes])
    schedule = data.draw(b_connected_schedule(n, b))
    assert len(schedule) == (n - 1) * b
    w = contact_step_ticks(refresh, N_TILES)
    for edges in schedule:
        tick = run_step(nodes, edges, w, tick)
        for node in nodes:  # never above the join: no invention, no double counting
            assert join_states(node.grid, target) == target
    for node in nodes:
        assert node.grid == target


@settings(max_examples=40)
@given(st.data(), st.integers(2, 5), st.integers(1, 2), st.integers(0, 2**32 - 1),
       st.sampled_from([0.1, 0.3, 0.5]))
def test_convergence_with_loss_and_duplication(data, n, b, seed, loss):
    rng = np.random.default_rng(seed)
    nodes = make_nodes(n, 1, 110, 1)
    tick = updates(nodes, data, 2)
    target = join_all([node.grid for node in nodes])
    schedule = data.draw(b_connected_schedule(n, b))
    w = contact_step_ticks(1, N_TILES)
    # The schedule repeats; 30 rounds of it is far beyond what the loss rates need.
    for step in range(30 * len(schedule)):
        tick = run_step(nodes, schedule[step % len(schedule)], w, tick, rng, loss, 0.2)
        if all(node.grid == target for node in nodes):
            break
    assert all(node.grid == target for node in nodes)


def test_without_refresh_a_lost_delta_is_never_repaired():
    # The negative control: the refresh is what makes the proof work.
    def run(refresh: int) -> bool:
        a, b = make_nodes(2, refresh, 110, 1)
        a.on_tick(1, POSE, [])  # tick 0 passes with an empty map
        from netsim_protocol.atop import Beam
        a.on_tick(1, POSE, [Beam(2, 2, 20, 9, True), Beam(2, 2, 3, 14, True)])  # lost
        tick = 2
        for _ in range(10):
            tick = run_step([a, b], [(0, 1)], contact_step_ticks(1, N_TILES), tick)
        return a.grid == b.grid

    assert run(refresh=1)
    assert not run(refresh=0xFFFF)
