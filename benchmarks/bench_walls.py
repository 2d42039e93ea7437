"""Why walls come out a cell too thick at the true pose: each candidate cause, measured.

Issue 18, decision 0979. One run of the scenario (Python stack) with every robot mapping at
its true pose (`run_simulation(..., map_at_true_pose=True)`, decision 0959), recording every
tick's beams in (tick, robot) order. The beams are then replayed into ONE shared grid (all
robots' beams in one map: the merged maps with instant merging; 0959's merged maps at 300 s
hold 35 % border cells among their occupied ones, this model 37 % at 30 s) through the
protocol's own `raycast`, once per rule set, and the cells are counted against the truth
(`netsim.metrics.iou_gap.confusion`):

- **border**: reachable free cells held occupied with a true obstacle within 1 cell;
- which evidence each border cell took: a core endpoint (a hit whose measured point fell in
  front of the face: range noise across a face on a cell boundary) or lobes only;
- its counters: how many were protected (occ >= protect_occ), how many a higher occupied
  threshold or a tie rule would release (the int8 counters' thresholds);
- the truth raster's share: a true-free cell has every sub-sample on free raster cells and
  the world casts on that raster, so a border cell never holds a wall (asserted, not assumed:
  the count of border cells with any wall raster cell is printed).

Table 5's baselines (`bresenham`, `logodds` at OctoMap's defaults) replay the same beams
beside them, unchanged by 0979. Rule sets: `seed` (protection on occ >= protect_occ alone,
lobes on any cell not free-saturated: the rules before 0979), `this` (the protocol as it
is), and counterfactuals of the seed rules (no lobes, no protection, core +1, each 0979 rule
alone). The figures are of one map and one short run: they rank the mechanisms; the merged
maps' figures come from `bench_iou_gap.py`.

    PYTHONPATH=. python benchmarks/bench_walls.py --duration 30     # about 1 min of CPU
"""

from __future__ import annotations

import argparse
import collections
import os
import sys
import time
from typing import Any

import numpy as np
from netsim_protocol import node as pnode
from netsim_protocol._generated import ATOP_OCCUPIED_MIN_OCC, ATOP_PROTECT_OCC
from netsim_protocol.atop import (
    FREE_ADD,
    FREE_ADD_PROTECTED,
    Beam,
    _occ_table,
    raycast,
    refinement_trigger,
)
from netsim_protocol.grid import Grid
from netsim_protocol.mappers import BresenhamMapper, LogOddsMap, LogOddsMapper

from netsim.metrics import iou_gap as gap
from netsim.metrics.maps import iou, tfrr
from netsim.metrics.truth import CELL_M, Truth
from netsim.runs.engine_run import run_simulation
from netsim.runs.swarm import build_world
from netsim.scenario import load_scenario

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# The seed's carve (protected on occ >= protect_occ alone) and the tables of each rule set.
SEED_CARVE = bytes(v if (v >> 4) >= ATOP_PROTECT_OCC else FREE_ADD[v] for v in range(256))
SEED_LOBE = _occ_table(1, freeze=True)
CORE2 = _occ_table(2, freeze=True)
CORE1 = _occ_table(1, freeze=True)
LOBE_0979 = _occ_table(1, freeze=True, lobe=True)
RULES: dict[str, tuple[dict[str, Any], tuple[bytes, bytes, bytes] | None]] = {
    "seed rules (before 0979)": ({}, (SEED_CARVE, CORE2, SEED_LOBE)),
    "seed, no lobes": ({"lobes": False}, (SEED_CARVE, CORE2, SEED_LOBE)),
    "seed, no protection, no freeze": ({}, (FREE_ADD, _occ_table(2), _occ_table(1))),
    "seed, core +1": ({}, (SEED_CARVE, CORE1, SEED_LOBE)),
    "seed + protect only held occupied": ({}, (FREE_ADD_PROTECTED, CORE2, SEED_LOBE)),
    "seed + no lobe on held free": ({}, (SEED_CARVE, CORE2, LOBE_0979)),
    "this branch (both 0979 rules)": ({}, None),
}


def record_run(duration_s: float, robots: int | None, seed: int) -> tuple[list[Any], Truth]:
    """Run the scenario at the true pose (Python stack); return its beams and the truth."""
    log: list[tuple[int, int, tuple[Beam, ...]]] = []
    orig = pnode.Node.tick_content

    def tick_content(self: Any, beams: Any) -> Any:
        if self.observing:
            log.append((self.tick_index, self.config.robot_id, tuple(beams)))
        return orig(self, beams)

    pnode.Node.tick_content = tick_content  # type: ignore[method-assign]
    try:
        cfg = load_scenario(os.path.join(ROOT, "scenarios", "clutter_40.toml"),
                            duration=duration_s, robots=robots, stack="python", seed=seed)
        r = run_simulation(cfg, map_at_true_pose=True)
    finally:
        pnode.Node.tick_content = orig  # type: ignore[method-assign]
    log.sort(key=lambda e: (e[0], e[1]))
    return log, r.truth


def replay(log: list[Any], truth: Truth, kw: dict[str, Any],
           tables: tuple[bytes, bytes, bytes] | None) -> Grid:
    """All beams into one shared grid, in (tick, robot) order, then the refinement trigger."""
    h, w = truth.cls.shape
    g = Grid(w // 8, h // 8)
    persist: dict[int, int] = {}
    for _tick, _rid, beams in log:
        touched = raycast(g, beams, tables=tables, **kw)
        refinement_trigger(g, touched, persist)
    return g


def replay_baseline(log: list[Any], truth: Truth, name: str) -> Grid | LogOddsMap:
    """The same beams through a baseline mapper (Table 5's `bresenham` or `logodds`)."""
    h, w = truth.cls.shape
    mapper = BresenhamMapper() if name == "bresenham" else LogOddsMapper()
    state = mapper.new_state(w // 8, h // 8, 0)
    for _tick, _rid, beams in log:
        mapper.apply(state, beams)
    return state


def figures(g: Grid | LogOddsMap, truth: Truth) -> dict[str, Any]:
    c = g.classify()
    conf = gap.confusion(c, truth)
    return {"border": conf["free_occ_border"], "ghost": conf["free_occ_ghost"],
            "surface held occupied": conf["occ_occ"], "iou": iou(c, truth)[0],
            "tfrr": tfrr(c, truth)}


def attribution(g: Grid, truth: Truth, log: list[Any], wall_raster: np.ndarray) -> list[str]:
    """What the border cells of a map are made of (lines to print)."""
    c = g.classify()
    h, w = c.shape
    near = gap.dilate(truth.cls == 1, 1)
    border = (truth.cls == -1) & truth.eval_mask & (c == 1) & near
    n = int(np.count_nonzero(border))
    core = np.zeros((h, w), dtype=np.int32)
    for _tick, _rid, beams in log:
        for b in beams:
            x, y = b.x1 >> 1, b.y1 >> 1
            if b.hit and 0 <= x < w and 0 <= y < h:
                core[y, x] += 1
    cells = g.coarse_array()[border]
    occ, free = cells >> 4, cells & 15
    pct = (lambda k: f"{k} ({k / n:.0%})") if n else str
    top = collections.Counter(zip(occ.tolist(), free.tolist(), strict=True)).most_common(6)
    with_core = int(np.count_nonzero(border & (core > 0)))
    return [
        f"  border cells {n}: with a core endpoint {pct(with_core)}, lobes only "
        f"{pct(n - with_core)}",
        f"  counters: occ >= protect_occ {pct(int(np.count_nonzero(occ >= ATOP_PROTECT_OCC)))}, "
        f"occ 15 {pct(int(np.count_nonzero(occ == 15)))}, never carved (free 0) "
        f"{pct(int(np.count_nonzero(free == 0)))}; released by occupied_min_occ 3 / 4 "
        f"(now {ATOP_OCCUPIED_MIN_OCC}): {pct(int(np.count_nonzero(occ < 3)))} / "
        f"{pct(int(np.count_nonzero(occ < 4)))}; by ties free: "
        f"{pct(int(np.count_nonzero(occ == free)))}",
        f"  truth raster: border cells holding a wall raster cell "
        f"{int(np.count_nonzero(border & wall_raster))}",
        f"  (occ, free) most common: {top}",
    ]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=30.0, help="simulated seconds")
    ap.add_argument("--robots", type=int, default=None, help="default: the scenario's")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    log, truth = record_run(args.duration, args.robots, args.seed)
    cfg = load_scenario(os.path.join(ROOT, "scenarios", "clutter_40.toml"),
                        duration=args.duration, robots=args.robots, seed=args.seed)
    arena, _world = build_world(cfg)
    h, w = truth.cls.shape
    occ_r = np.zeros((2 * h, 2 * w), dtype=bool)
    ny, nx = arena.occupancy.shape
    occ_r[:min(ny, 2 * h), :min(nx, 2 * w)] = arena.occupancy[:2 * h, :2 * w]
    if arena.resolution_m * 2 != CELL_M or arena.origin_m != (0.0, 0.0):
        raise SystemExit("bench_walls assumes a 1 cm raster at the map's origin")
    wall_raster = occ_r.reshape(h, 2, w, 2).any(axis=(1, 3))
    print(f"clutter_40, {cfg.swarm.robots} robots, {args.duration:g} s at the true pose, seed "
          f"{args.seed}, Python stack: {len(log)} robot ticks, "
          f"{sum(len(b) for _t, _r, b in log)} beams; one shared grid per rule set")  # int sum
    print("| rules | border | ghost | surface held occupied | IoU | TFRR |")
    print("| --- | --- | --- | --- | --- | --- |")
    details = []
    for name, (kw, tables) in RULES.items():
        g = replay(log, truth, kw, tables)
        f = figures(g, truth)
        print(f"| {name} | {f['border']} | {f['ghost']} | {f['surface held occupied']} | "
              f"{f['iou']:.3f} | {f['tfrr']:.3f} |", flush=True)
        if tables is None or name.startswith("seed rules"):
            details.append(name)
            details.extend(attribution(g, truth, log, wall_raster))
    for name in ("bresenham", "logodds"):
        f = figures(replay_baseline(log, truth, name), truth)
        print(f"| baseline {name} (unchanged) | {f['border']} | {f['ghost']} | "
              f"{f['surface held occupied']} | {f['iou']:.3f} | {f['tfrr']:.3f} |", flush=True)
    print("\n".join(details))
    print(f"(wall {time.perf_counter() - t0:.0f} s, load average {os.getloadavg()[0]:.1f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
