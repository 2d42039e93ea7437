"""`digest` converges under fair B-connected contact schedules, with and without loss.

The bound (decisions 0816, 0839, 0865): after updates stop, with no loss, every replica
equals the join of all states within (n - 1) * B contact steps, a contact step being

    W = 2 * imax + (R + 2) * (2 * ceil(N_T / e) + 1) + 2 * (2 * ceil(4 * n_tiles / a_r) + 1)

ticks during which the step's edges deliver every frame both ways; R is the tree's root
level, N_T its node count, e = entries_per_tick, and a_r = 1 the answers a tick the sticky
rest of the answer set is sure of (0865: with answer_blocks_per_tick a >= 2 the hot answers
take up to a - 1 and the rest at least 1; with a = 1 the rest has the stutter ticks and every tick
with no hot answer, so there the bound is expected, not worst case). The factors 2 are the
stutter ticks' (0839). With loss p on every delivery each hop of the exchange needs
1 / (1 - p) sends in expectation, so the expected bound is (n - 1) * B steps of
ceil(W / (1 - p)) ticks; the test allows 3 times that (hypothesis is derandomised in the ci
profile, so the draws are fixed). Only the digest can carry the initial states here: they
are written with no pending delta.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from netsim_protocol.cells import FULL_MASK
from netsim_protocol.codec import decode_packet
from netsim_protocol.digest_tree import level_sizes, tree_hashes
from netsim_protocol.grid import Grid
from netsim_protocol.lattice import apply_record, join_states
from netsim_protocol.node import DigestConfig, Node, NodeConfig
from netsim_protocol.records import Pose, TileRecord
from test_convergence import b_connected_schedule

SHAPES = [(2, 1), (6, 3), (17, 2)]
POSE = Pose(0, 0, 0)


def contact_step_ticks(cfg: DigestConfig, n_tiles: int) -> int:
    """W of the module docstring (0816 with the stutter ticks of 0839 and a_r = 1 of 0865)."""
    sizes = level_sizes(n_tiles)
    e, a_r = cfg.entries_per_tick, 1
    drain_entries = 2 * -(-sum(sizes) // e) + 1  # int sum
    drain_answers = 2 * -(-4 * n_tiles // a_r) + 1
    return 2 * cfg.imax_ticks + (len(sizes) + 1) * drain_entries + 2 * drain_answers


def lossy_step_ticks(cfg: DigestConfig, n_tiles: int, loss: float) -> int:
    """3 x the expected step with loss p: ceil(3 W / (1 - p)) ticks."""
    return -(-3 * contact_step_ticks(cfg, n_tiles) * 10 // round(10 * (1 - loss)))


@st.composite
def initial_maps(draw, n: int, shape: tuple[int, int], cfg: DigestConfig,
                 slots: int) -> list[Node]:
    tx, ty = shape
    nodes = []
    for i in range(n):
        node = Node(NodeConfig(i, tx, ty, dissemination="digest", digest=cfg,
                               refine_slots=slots))
        g = node.grid
        for t in draw(st.lists(st.integers(0, tx * ty - 1), max_size=4)):
            g.refine(t)
        for _ in range(draw(st.integers(0, 4))):
            t = draw(st.integers(0, tx * ty - 1))
            q = draw(st.integers(0, 3)) if g.stored[t] else 0
            cells = bytes(draw(st.lists(st.sampled_from([0, 0x01, 0x10, 0x21, 0x3f]),
                                        min_size=64, max_size=64)))
            apply_record(g, TileRecord(t, 64 * 30 + 1, bool(g.stored[t]), q,
                                       bool(g.stored[t]), FULL_MASK, cells))
        g.masks.clear()
        g.dirty_since.clear()
        nodes.append(node)
    return nodes


def join_all(grids: list[Grid]) -> Grid:
    j = grids[0]
    for g in grids[1:]:
        j = join_states(j, g)
    return j


def run_step(nodes: list[Node], edges: list[tuple[int, int]], ticks: int,
             rng: np.random.Generator | None = None, loss: float = 0.0) -> None:
    neighbours: dict[int, list[int]] = {i: [] for i in range(len(nodes))}
    for i, j in edges:
        neighbours[i].append(j)
        neighbours[j].append(i)
    for _ in range(ticks):
        # Over the wire: each node's one frame, encoded, decoded by every receiver.
        out = [node.on_tick(0, POSE, [])[0] for node in nodes]
        for i, frame in enumerate(out):
            assert len(frame) <= nodes[i].config.budget_bytes
            records = decode_packet(frame).records
            for j in neighbours[i]:
                if rng is not None and rng.random() < loss:
                    continue
                receiver = nodes[j]
                # A digest changes a map only through the frame's records.
                want = receiver.grid.copy()
                for r in records:
                    apply_record(want, r)
                applied = receiver.frames_applied
                receiver.on_packet(frame, 0)
                assert receiver.frames_applied == applied + 1
                assert receiver.grid == want


# difference_answers: decision 1018's masked answers go before the whole blocks and share
# their bytes; the same bounds must hold with them on.
configs = st.builds(
    lambda imin, d, k, a, e, diff: DigestConfig(imin, imin << d, k, a, e, diff),
    st.sampled_from([1, 2]), st.integers(0, 4), st.sampled_from([1, 2, 255]),
    st.sampled_from([1, 2]), st.sampled_from([1, 8]), st.booleans())


@settings(max_examples=100)
@given(st.data(), st.integers(2, 5), st.integers(1, 3), st.sampled_from(SHAPES), configs,
       st.sampled_from([0, 1, 2]))
def test_lossless_digest_convergence_within_n_minus_1_times_b_contact_steps(
        data, n, b, shape, cfg, slots):
    nodes = data.draw(initial_maps(n, shape, cfg, slots))
    target = join_all([node.grid for node in nodes])
    schedule = data.draw(b_connected_schedule(n, b))
    w = contact_step_ticks(cfg, shape[0] * shape[1])
    for edges in schedule:
        if all(node.grid == target for node in nodes):
            break  # maps only rise and never pass the join: agreement is final
        run_step(nodes, edges, w)
        for node in nodes:  # never above the join
            assert join_states(node.grid, target) == target
    for node in nodes:
        assert node.grid == target
        tree = node.policy.tree
        tree.refresh()
        assert tree.hashes == tree_hashes(node.grid)  # the cache never went stale


@settings(max_examples=30)
@given(st.data(), st.integers(2, 4), st.integers(1, 2), st.sampled_from(SHAPES[:2]), configs,
       st.integers(0, 2**32 - 1), st.sampled_from([0.2, 0.5]))
def test_digest_convergence_with_loss(data, n, b, shape, cfg, seed, loss):
    rng = np.random.default_rng(seed)
    nodes = data.draw(initial_maps(n, shape, cfg, 1))
    target = join_all([node.grid for node in nodes])
    schedule = data.draw(b_connected_schedule(n, b))
    w = lossy_step_ticks(cfg, shape[0] * shape[1], loss)
    for edges in schedule:  # (n - 1) B steps, once
        if all(node.grid == target for node in nodes):
            break
        run_step(nodes, edges, w, rng, loss)
    for node in nodes:
        assert node.grid == target


@settings(max_examples=30)
@given(st.data(), st.integers(2, 4), st.integers(2, 4), st.sampled_from(SHAPES), configs,
       st.integers(0, 2**32 - 1), st.sampled_from([0.0, 0.2]))
def test_digest_converges_with_one_tick_contacts(data, n, b, shape, cfg, seed, loss):
    """Contact steps of one tick (a link up one tick in every window of B, the engine's
    scripted schedules at step_s = one tick), the schedule repeated: periodic links, where
    a fixed rotation of the pending sets could alias with the link's period (0839), with and
    without loss. Expected, not worst case: the cap is generous (decision 0839), and the
    schedule and the loss draws are fixed by hypothesis' data and seed. Precondition
    imax_ticks >= 2 B (0839): at I = imax the root fires at s + [I/2, I) with s a multiple of
    I, so a smaller imax can put every fire on a tick the link is down (imin = imax = 2,
    B = 2: every fire on an odd tick, the link up on even ones)."""
    if cfg.imax_ticks < 2 * b:
        cfg = DigestConfig(cfg.imin_ticks, cfg.imin_ticks << (2 * b - 1).bit_length(), cfg.k,
                           cfg.answer_blocks_per_tick, cfg.entries_per_tick,
                           cfg.difference_answers)
    rng = np.random.default_rng(seed)
    nodes = data.draw(initial_maps(n, shape, cfg, 1))
    target = join_all([node.grid for node in nodes])
    schedule = data.draw(b_connected_schedule(n, b))
    w = contact_step_ticks(cfg, shape[0] * shape[1])
    for step in range(8 * w * len(schedule)):
        if all(node.grid == target for node in nodes):
            break
        run_step(nodes, schedule[step % len(schedule)], 1, rng, loss)
    for node in nodes:
        assert node.grid == target
