"""Measured B on scripted schedules, and connectivity figures against networkx."""

import itertools
import math

import networkx as nx
import numpy as np
import pytest

from netsim.engine import ArrayGeometry, EngineConfig, MacConfig, Simulation
from netsim.engine.connectivity import (
    algebraic_connectivity,
    contact_graphs,
    contact_steps,
    geometric_contacts,
    line_schedule,
    matching_schedule,
    measured_b,
    partition_count,
    partition_heal_schedule,
    ring_schedule,
    to_networkx,
)


def _steps(sched, horizon):
    return [sched.steps[sched.step_at(k * sched.step_us)] for k in range(horizon)]


@pytest.mark.parametrize(("n", "b"), [(6, 1), (6, 3), (10, 5), (12, 4)])
def test_ring_schedule_measures_its_b(n, b):
    assert measured_b(n, _steps(ring_schedule(n, b), 4 * b + 3)) == b


@pytest.mark.parametrize(("n", "b"), [(2, 1), (5, 2), (8, 7), (9, 4)])
def test_line_schedule_measures_its_b(n, b):
    assert measured_b(n, _steps(line_schedule(n, b), 3 * b + 2)) == b


@pytest.mark.parametrize(("n", "b", "seed"), [(6, 2, 0), (10, 3, 1), (15, 6, 2), (20, 9, 3)])
def test_matching_schedule_every_step_a_matching_and_measures_its_b(n, b, seed):
    sched = matching_schedule(n, b, seed)
    for st in sched.steps:
        nodes = [v for e in st for v in e]
        assert len(nodes) == len(set(nodes))
    assert measured_b(n, _steps(sched, 3 * b + 1)) == b


@pytest.mark.parametrize(("n", "heal"), [(4, 1), (8, 5), (11, 9)])
def test_partition_that_heals(n, heal):
    sched = partition_heal_schedule(n, heal, heal + 6)
    steps = _steps(sched, heal + 6)
    assert partition_count(n, steps[0]) == 2
    assert partition_count(n, steps[-1]) == 1
    assert measured_b(n, steps) == heal + 1
    assert measured_b(n, steps[:heal]) is None


def _brute_b(n, steps):
    graphs = [to_networkx(n, s) for s in steps]
    for win in range(1, len(steps) + 1):
        if all(
            nx.is_connected(nx.compose_all(graphs[t : t + win]))
            for t in range(len(steps) - win + 1)
        ):
            return win
    return None


def test_measured_b_agrees_with_networkx_on_random_sequences():
    rng = np.random.default_rng(7)
    for _ in range(60):
        n = int(rng.integers(2, 9))
        t_max = int(rng.integers(1, 9))
        pairs = list(itertools.combinations(range(n), 2))
        steps = [
            [pairs[i] for i in np.flatnonzero(rng.random(len(pairs)) < 0.15)] for _ in range(t_max)
        ]
        assert measured_b(n, steps) == _brute_b(n, steps)


def test_partitions_and_algebraic_connectivity_agree_with_networkx():
    for seed in range(40):
        n = 3 + seed % 12
        g = nx.gnp_random_graph(n, 0.25, seed=seed)
        edges = list(g.edges())
        assert partition_count(n, edges) == nx.number_connected_components(g)
        lam = algebraic_connectivity(n, edges)
        assert (lam > 1e-9) == nx.is_connected(g)
        # Fiedler value bounds: lambda2 <= n / (n - 1) * min degree (Fiedler 1973).
        if nx.is_connected(g):
            assert lam <= n / (n - 1) * min(d for _, d in g.degree()) + 1e-9


@pytest.mark.parametrize("n", [3, 5, 9])
def test_algebraic_connectivity_closed_forms(n):
    cycle = list(nx.cycle_graph(n).edges())
    path = list(nx.path_graph(n).edges())
    full = list(nx.complete_graph(n).edges())
    assert algebraic_connectivity(n, cycle) == pytest.approx(2 - 2 * math.cos(2 * math.pi / n))
    assert algebraic_connectivity(n, path) == pytest.approx(2 - 2 * math.cos(math.pi / n))
    assert algebraic_connectivity(n, full) == pytest.approx(n)


class _Beacon:
    def on_tick(self, now_us):
        return [bytes(30)]

    def on_frame(self, frame, now_us, rssi_dbm):
        pass


def test_a_scheduled_run_delivers_only_scheduled_contacts_and_its_trace_measures_b():
    n, b, step_us = 7, 3, 100_000  # two 20 Hz ticks per step: every robot sends in every step
    sched = line_schedule(n, b, step_us)
    cfg = EngineConfig(mac=MacConfig("espnow"), schedule=sched, seed=4)
    sim = Simulation(cfg, ArrayGeometry(np.zeros((n, 2))), [_Beacon() for _ in range(n)])
    horizon = 30 * step_us
    sim.run(horizon)
    frames, rec = sim.frames_df(), sim.receptions_df()
    steps = contact_steps(frames, rec, n, step_us, horizon - step_us)
    for k, st in enumerate(steps):
        assert set(st) <= set(sched.steps[sched.step_at(k * step_us)])
    assert measured_b(n, steps) == b


def test_geometric_contacts_and_graph_series():
    pos = np.array([[0.0, 0.0], [1.0, 0.0], [2.5, 0.0], [10.0, 0.0]])
    edges = geometric_contacts(pos, 1.5)
    assert edges == [(0, 1), (1, 2)]
    g = to_networkx(4, edges)
    assert partition_count(4, edges) == nx.number_connected_components(g) == 2
    sched = ring_schedule(6, 2, 100_000)
    cfg = EngineConfig(mac=MacConfig("espnow"), schedule=sched, seed=1)
    sim = Simulation(cfg, ArrayGeometry(np.zeros((6, 2))), [_Beacon() for _ in range(6)])
    sim.run(1_000_000)
    graphs = contact_graphs(sim.frames_df(), sim.receptions_df(), 6, 100_000, 900_000)
    assert len(graphs) == 9 and all(isinstance(x, nx.Graph) for x in graphs)
    assert nx.is_connected(nx.compose_all(graphs[0:2]))


def _contact_steps_reference(frames, receptions, n, step_us, horizon_us):
    # contact_steps as first written: a set per step, filled row by row.
    t_steps = max(1, -(-horizon_us // step_us))
    out = [set() for _ in range(t_steps)]
    ok = receptions[receptions["outcome"] == "delivered"]
    merged = ok.merge(frames[["frame_id", "sender", "start_us"]], on="frame_id")
    step = (merged["start_us"].to_numpy() // step_us).astype(np.int64)
    for s, a, b in zip(step.tolist(), merged["sender"].tolist(), merged["receiver"].tolist(),
                       strict=True):
        if 0 <= s < t_steps and a < n and b < n and a != b:
            out[s].add((min(a, b), max(a, b)))
    return [sorted(e) for e in out]


@pytest.mark.parametrize("seed", range(6))
def test_contact_steps_equals_the_row_by_row_form(seed):
    import pandas as pd

    rng = np.random.default_rng(seed)
    n, frames_n = int(rng.integers(2, 12)), int(rng.integers(0, 300))
    frames = pd.DataFrame({
        "frame_id": np.arange(frames_n),
        "sender": rng.integers(0, n + 2, frames_n),  # some ids beyond n are dropped
        "start_us": rng.integers(-50_000, 2_000_000, frames_n),  # and some unsent (< 0)
    })
    rows = int(rng.integers(0, 900))
    receptions = pd.DataFrame({
        "frame_id": rng.integers(0, max(frames_n, 1), rows),
        "receiver": rng.integers(0, n + 1, rows),
        "outcome": rng.choice(["delivered", "collided", "lost"], rows),
    })
    step_us = int(rng.choice([50_000, 100_000, 333_333]))
    horizon = int(rng.integers(1, 2_500_000))
    want = _contact_steps_reference(frames, receptions, n, step_us, horizon)
    got = contact_steps(frames, receptions, n, step_us, horizon)
    assert got == want
    assert all(type(v) is int for st in got for e in st for v in e)
