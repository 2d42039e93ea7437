"""Ticks to agreement and bytes once agreed, for the dissemination policies (decision 0817).

Run: .venv/bin/python benchmarks/bench_digest_policy.py [--seed N] [--cap TICKS]

A plain loop, no SimPy: a ring of n standing robots (no beams) on a 2 m x 2 m map (13 x 13
tiles), each holding a fixed, different map written with no pending delta (the deltas that
built it are long gone, as for a robot that missed them). A contact step lasts
`--step-ticks` ticks (1: the engine's scripted schedules at step_s = one tick; 20: one second
of contact at 20 Hz); every window of B steps has the ring as its union: `periodic` (edge e
up in the steps s with s % B == e % B) or `random` (in each window each edge is up in one
step drawn uniformly, seeded). Each delivered frame is lost with probability p (Bernoulli,
from a seeded numpy stream here, not in protocol/). Printed per (policy, n, B, p): the tick
at which every map equals every other ("never" past the cap), and the map bytes (records,
plus the digest section) per robot per tick over `--quiet` ticks from `--settle` ticks after
agreement. Figures only; nothing asserts on time.
"""

from __future__ import annotations

import argparse

import numpy as np
from netsim_protocol.cells import FULL_MASK
from netsim_protocol.lattice import apply_record
from netsim_protocol.node import DigestConfig, Node, NodeConfig
from netsim_protocol.records import TileRecord

TILES = 13  # 2 m / (8 cells x 0.02 m), rounded up
CELL_VALUES = np.array([0x01, 0x02, 0x03, 0x10, 0x21, 0x30, 0x13], dtype=np.uint8)


def standing_nodes(n: int, policy: str, digest: DigestConfig, seed: int,
                   tiles_each: int = 12) -> list[Node]:
    rng = np.random.default_rng(seed)
    nodes = []
    for i in range(n):
        node = Node(NodeConfig(i, TILES, TILES, dissemination=policy, digest=digest))
        g = node.grid
        for t in rng.choice(TILES * TILES, size=2, replace=False):
            g.refine(int(t))
        for t in rng.choice(TILES * TILES, size=tiles_each, replace=False):
            t = int(t)
            for key in g.block_keys(t):
                cells = bytes(CELL_VALUES[rng.integers(0, len(CELL_VALUES), 64)].tolist())
                stored = bool(g.stored[t])
                apply_record(g, TileRecord(t, 7681, stored, key & 3, stored, FULL_MASK, cells))
        g.masks.clear()
        g.dirty_since.clear()
        nodes.append(node)
    return nodes


def frame_bytes(records: list, entries: list) -> int:
    """Map bytes of one frame: its records, plus the digest section when present."""
    size = sum(r.wire_size for r in records)  # int sum
    return size + (1 + 7 * len(entries) if entries else 0)


def run(n: int, b: int, loss: float, policy: str, digest: DigestConfig, seed: int, cap: int,
        quiet: int, settle: int = 0, schedule: str = "random",
        step_ticks: int = 1) -> tuple[int | None, float]:
    nodes = standing_nodes(n, policy, digest, seed)
    rng = np.random.default_rng(seed + 1)
    sched = np.random.default_rng(seed + 2)
    slot = [e % b for e in range(n)]
    agreed = None
    tick = 0
    quiet_bytes = 0
    while True:
        out = [node.tick_content([]) for node in nodes]
        if agreed is not None and tick >= agreed + settle:
            quiet_bytes += sum(frame_bytes(*f) for f in out)  # int sum
        step = tick // step_ticks
        if schedule == "random" and step % b == 0 and tick % step_ticks == 0:
            slot = sched.integers(0, b, n).tolist()
        for e in range(n):
            if step % b != slot[e]:
                continue
            i, j = e, (e + 1) % n
            for src, dst in ((i, j), (j, i)):
                if loss and rng.random() < loss:
                    continue
                nodes[dst].receive(*out[src])
        tick += 1
        if agreed is None:
            if all(node.grid == nodes[0].grid for node in nodes[1:]):
                agreed = tick
            elif tick >= cap or (policy == "paper" and not any(nd.grid.masks for nd in nodes)):
                return None, float("nan")  # paper: nothing left to send, ever
        elif tick >= agreed + settle + quiet:
            break
    return agreed, quiet_bytes / (quiet * n)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--cap", type=int, default=10_000, help="ticks before 'never'")
    ap.add_argument("--quiet", type=int, default=1024, help="ticks measured once agreed")
    ap.add_argument("--settle", type=int, default=1024,
                    help="ticks after agreement before the measurement (pending sets drain, "
                         "Trickle grows to imax)")
    ap.add_argument("--step-ticks", nargs="+", type=int, default=[1, 20])
    ap.add_argument("--schedules", nargs="+", default=["random", "periodic"],
                    choices=["random", "periodic"])
    args = ap.parse_args()
    default = DigestConfig()
    bench_tree()
    print(f"map {TILES}x{TILES} tiles; budget 110 B; refresh every 4 ticks; digest {default}")
    print(f"{'schedule':8} {'step':>4} {'policy':8} {'n':>3} {'B':>2} {'loss':>5} "
          f"{'ticks_to_agree':>15} {'map_B_per_robot_tick':>21}")
    for schedule in args.schedules:
        for step_ticks in args.step_ticks:
            for n in (6, 12):
                for b in (1, 2, 4):
                    if b == 1 and (schedule == "periodic" or step_ticks > 1):
                        continue  # the same as random, one-tick steps
                    for loss in (0.0, 0.2):
                        for policy in ("paper", "refresh", "digest"):
                            agreed, per_tick = run(n, b, loss, policy, default, args.seed,
                                                   args.cap, args.quiet, args.settle,
                                                   schedule, step_ticks)
                            shown = "never" if agreed is None else str(agreed)
                            print(f"{schedule:8} {step_ticks:4} {policy:8} {n:3} {b:2} "
                                  f"{loss:5.1f} {shown:>15} {per_tick:21.2f}", flush=True)
    print("\ndigest variants, n = 12, B = 2, loss 0.2, random, 20-tick steps:")
    for cfg in (DigestConfig(2, 32, 1, 1, 8), DigestConfig(2, 128, 1, 2, 8),
                DigestConfig(2, 128, 2, 1, 8), DigestConfig(2, 512, 1, 1, 8),
                DigestConfig(4, 128, 1, 1, 4)):
        agreed, per_tick = run(12, 2, 0.2, "digest", cfg, args.seed, args.cap, args.quiet,
                              args.settle, "random", 20)
        print(f"  imin {cfg.imin_ticks} imax {cfg.imax_ticks} k {cfg.k} "
              f"answers {cfg.answer_blocks_per_tick} entries {cfg.entries_per_tick}: "
              f"{agreed} ticks, {per_tick:.2f} B/robot/tick", flush=True)


def bench_tree() -> None:
    """The tree's cost: from scratch, a refresh with nothing changed, with one tile changed."""
    import timeit

    from netsim_protocol.digest_tree import DigestTree, tree_hashes
    from netsim_protocol.grid import Grid

    for side in (13, 64):
        g = Grid(side, side)
        for t in range(0, side * side, 3):
            g.join_coarse_cell(t, t % 64, 0x21)
        g.masks.clear()  # packed long ago
        g.dirty_since.clear()
        tree = DigestTree(g)
        scratch = timeit.timeit(lambda g=g: tree_hashes(g), number=5) / 5
        idle = timeit.timeit(tree.refresh, number=200) / 200
        state = {"v": 1}

        def one_change(g: Grid = g, tree: DigestTree = tree,
                       state: dict[str, int] = state) -> None:
            state["v"] = state["v"] % 15 + 1
            g.join_coarse_cell(7, 3, state["v"])
            tree.refresh()
            g.clear_mask(28)  # as packing the delta would

        change = timeit.timeit(one_change, number=15) / 15
        print(f"tree over {side * side} tiles: from scratch {scratch * 1e3:.2f} ms, refresh "
              f"idle {idle * 1e6:.1f} us, refresh after one tile changed {change * 1e6:.1f} us")


if __name__ == "__main__":
    main()
