"""Where the IoU goes: the gap between a run's maps and the paper's 0.89, by measurement.

Issue 18, decision 0959. For each seed, two runs of the scenario on identical trajectories:

- **today**: the scenario as it is (the robots map at their filter's estimate);
- **true pose**: the same recorded commands (`drive`), so the same trajectories and sensor
  noise, with every robot sensing, mapping and sending at its true pose (`run_simulation(...,
  map_at_true_pose=True)`: the agents' pose oracle; robot code is unchanged). The benchmark
  checks that both runs' sampled true positions are identical.

On each robot's final map, the figures of `netsim.metrics.iou_gap`, each a row beside the
frozen IoU (docs/metrics.md): the IoU over the cells the map knows (coverage's share), with
a one-cell tolerance at class borders (the truth's rasterisation against the mapper's cells),
with the ghost cells removed (occupied cells more than one cell from any true obstacle:
double walls), and their combinations. Each row gives its gain over today's frozen IoU and
that gain as a share of the gap to the paper's 0.89 and to 1. The confusion counts inside
the evaluation mask (mean per robot) say which cells the lost IoU is made of.

    PYTHONPATH=. python benchmarks/bench_iou_gap.py --duration 60           # a stand-in
    PYTHONPATH=. python benchmarks/bench_iou_gap.py --duration 600 --seeds 1  # the issue's run

Runs the firmware stack by default (bit-identical to the Python stack and faster). On a
shared machine the two runs of a seed can go in two processes at once (`--stream DIR`): the
`today` process appends every physics step's commands to DIR, the `true_pose` process reads
them as they come (it waits for a step it does not have yet), `--report DIR` prints the table:

    python benchmarks/bench_iou_gap.py --stream out --variant today &
    python benchmarks/bench_iou_gap.py --stream out --variant true_pose; \
        python benchmarks/bench_iou_gap.py --stream out --report

To compare two builds' mapping rules on identical true trajectories (decision 0998), drive the
second build by the commands the first one's finished `--stream` run recorded:

    python benchmarks/bench_iou_gap.py --stream main_out --variant today        # build A
    python benchmarks/bench_iou_gap.py --stream rule_out --drive-from main_out  # build B
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from netsim.metrics import iou_gap as gap
from netsim.metrics.maps import coverage, iou, tfrr
from netsim.metrics.truth import Truth, build_truth
from netsim.runs.engine_run import RunResult, run_simulation
from netsim.runs.swarm import build_world
from netsim.scenario import load_scenario, with_overrides

ROOT = Path(__file__).resolve().parent.parent
PAPER_IOU = 0.89

Figure = Callable[[np.ndarray, Truth], tuple[float, float, float]]


def _mean(xs: list[float]) -> float:
    return math.fsum(xs) / len(xs)


def _rows(maps: list[np.ndarray], truth: Truth) -> dict[str, tuple[float, float, float]]:
    """Per row: (mean IoU, occupied IoU, free IoU), each the mean over robots."""
    figures: dict[str, Figure] = {
        "frozen IoU": iou,
        "observed cells only": gap.iou_observed,
        "1-cell border tolerance": gap.iou_tolerant,
        "ghosts removed": lambda c, t: iou(gap.without_ghosts(c, t), t),
        "ghosts removed + tolerance": lambda c, t: gap.iou_tolerant(
            gap.without_ghosts(c, t), t),
        "observed + tolerance": lambda c, t: gap.iou_tolerant(
            np.where(t.eval_mask & (c == 0), t.cls, c).astype(np.int8), t),
    }
    out = {}
    for name, f in figures.items():
        vals = [f(c, truth) for c in maps]
        out[name] = (_mean([v[0] for v in vals]), _mean([v[1] for v in vals]),
                     _mean([v[2] for v in vals]))
    return out


def _measure_maps(maps: list[np.ndarray], truth: Truth,
                  robot_cells: np.ndarray | None = None) -> dict[str, Any]:
    """Every figure of one variant's maps (means over robots).

    `robot_cells`: the cells a robot's body may have stood on (`near_points` of the
    sampled true positions); then the ghosts are split into those on them and the rest.
    """
    conf = [gap.confusion(c, truth) for c in maps]
    occ_cells = [int(np.count_nonzero(c == 1)) for c in maps]
    ghosts = [gap.ghost_cells(c, truth) for c in maps]
    n_ghosts = [int(np.count_nonzero(g)) for g in ghosts]
    dist = [gap.obstacle_distance_counts(c, truth) for c in maps]
    rows = _rows(maps, truth)
    outer = gap.thin_outer_wall(truth)
    split = [gap.thin_split(c, truth, outer) for c in maps]
    out: dict[str, Any] = {
        "rows": rows,
        "confusion": {k: _mean([float(c[k]) for c in conf]) for k in conf[0]},
        "ghost_cells": _mean([float(g) for g in n_ghosts]),
        "ghost_share_of_occupied": _mean([g / o if o else 0.0
                                          for g, o in zip(n_ghosts, occ_cells, strict=True)]),
        "occupied_by_distance": [_mean([float(d[k]) for d in dist]) for k in range(len(dist[0]))],
        "tfrr": _mean([tfrr(c, truth) for c in maps]),
        "coverage": _mean([coverage(c, truth) for c in maps]),
        # beside the frozen TFRR, never instead of it (decision 1016)
        "thin_split": {k: _mean([d[k] for d in split]) for k in split[0]},
    }
    if robot_cells is not None:
        out["ghosts_on_robot_paths"] = _mean([float(np.count_nonzero(g & robot_cells))
                                              for g in ghosts])
        out["robot_path_share_of_reachable"] = float(
            np.count_nonzero(robot_cells & truth.reachable)) / max(
            1, int(np.count_nonzero(truth.reachable)))
        for name, only in (("path ghosts removed", robot_cells),
                           ("off-path ghosts removed", ~robot_cells)):
            vals = [iou(gap.without_ghosts(c, truth, only=only), truth) for c in maps]
            rows[name] = (_mean([v[0] for v in vals]), _mean([v[1] for v in vals]),
                          _mean([v[2] for v in vals]))
    return out


def _measure(r: RunResult) -> dict[str, Any]:
    out = _measure_maps(r.maps, r.truth)
    out.update({
        "summary_iou": r.summary["iou"], "summary_tfrr": r.summary["tfrr"],
        "pose_error_cm": r.summary["pose_error_cm"],
        "pose_error_cm_mean": r.summary["pose_error_cm_mean"],
        "wall_s": r.summary["wall_s"],
    })
    return out


def _avg(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Mean over seeds of every figure of `_measure`."""
    out: dict[str, Any] = {"rows": {}, "confusion": {}}
    for name in runs[0]["rows"]:
        out["rows"][name] = tuple(_mean([r["rows"][name][k] for r in runs]) for k in range(3))
    for k in runs[0]["confusion"]:
        out["confusion"][k] = _mean([r["confusion"][k] for r in runs])
    for k, v in runs[0].items():
        if k not in ("rows", "confusion") and isinstance(v, (int, float)):
            out[k] = _mean([float(r[k]) for r in runs])
    out["thin_split"] = {k: _mean([r["thin_split"][k] for r in runs])
                         for k in runs[0]["thin_split"]}
    return out


def _table(today: dict[str, Any], true_pose: dict[str, Any]) -> list[str]:
    base = today["rows"]["frozen IoU"][0]
    lines = ["| variant | row | IoU | occupied IoU | free IoU | gain | share of gap to "
             f"{PAPER_IOU} | share of gap to 1 |", "| --- | --- | --- | --- | --- | --- | --- "
             "| --- |"]
    for label, res in (("today", today), ("true pose", true_pose)):
        for name, (m, o, f) in res["rows"].items():
            gain = m - base
            to_paper = gain / (PAPER_IOU - base) if PAPER_IOU > base else math.nan
            to_one = gain / (1.0 - base) if base < 1 else math.nan
            lines.append(f"| {label} | {name} | {m:.3f} | {o:.3f} | {f:.3f} | {gain:+.3f} | "
                         f"{to_paper:.0%} | {to_one:.0%} |")
    return lines


class StreamDrive:
    """The recorded commands of a run still going, read from its file as they are written.

    Looks like the (steps, N, 2) array `run_simulation(drive=...)` takes; indexing a step the
    file does not hold yet waits for it (a missing step after `patience_s` is an error).
    """

    def __init__(self, path: Path, steps: int, n: int, patience_s: float = 3600.0) -> None:
        self.path, self.steps, self.n, self.patience_s = path, steps, n, patience_s
        self.ndim = 3
        self.shape = (steps, n, 2)
        self._step_bytes = n * 2 * 8

    def __len__(self) -> int:
        return self.steps

    def __getitem__(self, k: int) -> np.ndarray:
        need = (k + 1) * self._step_bytes
        waited = 0.0
        while not self.path.exists() or self.path.stat().st_size < need:
            if waited > self.patience_s:
                raise SystemExit(f"{self.path}: step {k} not written after {waited:.0f} s")
            time.sleep(0.2)
            waited += 0.2
        with self.path.open("rb") as f:
            f.seek(k * self._step_bytes)
            return np.frombuffer(f.read(self._step_bytes), dtype=np.float64).reshape(self.n, 2)


def _record_commands(path: Path) -> None:
    """Make every engine run of this process append each physics step's commands to path."""
    from netsim.runs import engine_run

    orig = engine_run._EngineRun.physics
    out = path.open("wb")

    def physics(self: Any, _ev: object = None) -> None:
        orig(self, _ev)
        out.write(np.ascontiguousarray(self.applied[-1], dtype=np.float64).tobytes())
        out.flush()

    engine_run._EngineRun.physics = physics  # type: ignore[method-assign]


def _checkpoints(d: Path, variant: str, seed: int, at_s: list[float]) -> None:
    """Make the run of this process measure its maps at each sample time of `at_s` (s).

    Writes DIR/<variant>_seed<S>_t<T>.json (the figures of `_measure`, the pose error and
    the wall time so far), DIR/maps_<variant>_seed<S>_t<T>.npz (every robot's classified
    map and the sampled true positions) and DIR/trajectory_seed<S>_t<T>.npy (today's sampled true
    positions, which the true-pose process compares with its own at the same time).
    """
    from netsim.runs import engine_run

    orig = engine_run._EngineRun.sample
    todo = sorted(at_s)
    t0 = time.perf_counter()

    def sample(self: Any, _ev: object = None) -> None:
        orig(self, _ev)
        t_s = int(self.sim.env.now) / 1e6
        if not todo or t_s < todo[0] - 1e-9:
            return
        todo.pop(0)
        tag = f"seed{seed}_t{t_s:g}"
        traj = np.array(self.trajectory)
        traj_path = d / f"trajectory_{tag}.npy"
        if variant == "today":
            np.save(d / f"trajectory_{tag}.tmp.npy", traj)
            (d / f"trajectory_{tag}.tmp.npy").rename(traj_path)
        else:
            while not traj_path.exists():
                time.sleep(1.0)
            if not np.array_equal(np.load(traj_path), traj):
                raise SystemExit(f"{tag}: the true-pose run's trajectories differ from "
                                 f"today's; the comparison is void")
        maps = [a.node.classify() for a in self.agents]
        # the maps and today's sampled positions, for any later look (np.load)
        np.savez_compressed(d / f"maps_{variant}_{tag}.npz", maps=np.array(maps),
                            trajectory=traj)
        out = _measure_maps(maps, self.swarm.truth)
        out.update({"summary_iou": self.maps.iou_mean[-1],
                    "summary_tfrr": self.maps.tfrr_mean[-1],
                    "pose_error_cm": self.pose.pose_error_cm[-1],
                    "pose_error_cm_mean": _mean(self.pose.pose_error_cm),
                    "wall_s": time.perf_counter() - t0,
                    "load": os.getloadavg()[0]})
        (d / f"{variant}_{tag}.json").write_text(json.dumps(out, indent=1))
        print(f"{variant} {tag} measured (wall {out['wall_s']:.0f} s, load "
              f"{out['load']:.1f})", file=sys.stderr, flush=True)

    engine_run._EngineRun.sample = sample  # type: ignore[method-assign]


def _print_report(today: dict[str, Any], true_pose: dict[str, Any], head: str) -> None:
    print(head)
    print("\n".join(_table(today, true_pose)))
    print()
    keys = list(today["confusion"])
    print("| cells in the evaluation mask (mean per robot) | " + " | ".join(keys) + " |")
    print("| --- " * (len(keys) + 1) + "|")
    for label, res in (("today", today), ("true pose", true_pose)):
        print(f"| {label} | " + " | ".join(f"{res['confusion'][k]:.0f}" for k in keys) + " |")
    print()
    for label, res in (("today", today), ("true pose", true_pose)):
        print(f"{label}: TFRR {res['tfrr']:.3f} (summary {res['summary_tfrr']:.3f}), IoU "
              f"summary {res['summary_iou']:.3f}, coverage {res['coverage']:.3f}, ghost cells "
              f"{res['ghost_cells']:.0f} per robot ({res['ghost_share_of_occupied']:.1%} of "
              f"its occupied cells), pose error final {res['pose_error_cm']:.2f} cm / mean "
              f"{res['pose_error_cm_mean']:.2f} cm, wall {res['wall_s']:.0f} s")
        ts = res["thin_split"]
        print(f"  TFRR split (beside the frozen TFRR): outer wall {ts['tfrr_outer']:.3f} of "
              f"{ts['thin_outer_cells']:.0f} cells, interior thin features "
              f"{ts['tfrr_interior']:.3f} of {ts['thin_interior_cells']:.0f}; true obstacle "
              f"cells held free: outer wall {ts['outer_held_free']:.1f}, interior thin "
              f"{ts['interior_held_free']:.1f}, other {ts['other_occ_held_free']:.1f}")
        print(f"  occupied cells by distance to the nearest true obstacle (cells 0..6, "
              f"farther): {' '.join(f'{x:.0f}' for x in res['occupied_by_distance'])}")
        if "ghosts_on_robot_paths" in res:
            print(f"  ghosts on robot paths {res['ghosts_on_robot_paths']:.0f} per robot "
                  f"(the paths hold {res['robot_path_share_of_reachable']:.0%} of the "
                  f"reachable free cells)")


def _majority(maps: np.ndarray, label: int) -> np.ndarray:
    """Cells that more than half of the robots' maps hold as `label` (integer counts)."""
    return 2 * np.count_nonzero(maps == label, axis=0) > maps.shape[0]


def _print_variants(args: argparse.Namespace, base: Any) -> int:
    """`--variants`: one row per seed and variant from finished `--stream` runs' saved maps.

    The first variant is the reference: "lost" counts the thin cells a majority of its
    robots hold occupied and a majority of the variant's robots hold free (the cells a rule
    frees; decision 0998 found them on a slanted thin wall).
    """
    named = []
    for item in args.variants.split(","):
        name, sep, path = item.partition("=")
        if not sep or not name or not path:
            raise SystemExit(f"--variants: {item!r}; allowed: NAME=DIR[,NAME=DIR...]")
        named.append((name, Path(path)))
    at = args.at or args.duration
    print(f"{base.name}: {base.swarm.robots} robots, at {at:g} s, stack {args.stack}; means "
          f"over the robots; frozen IoU and TFRR (docs/metrics.md), the rest beside them; "
          f"lost: thin cells occupied in a majority of {named[0][0]}'s robots, free in a "
          f"majority of the variant's (outer / interior)")
    print("| seed | variant | frozen IoU | TFRR | outer TFRR | interior TFRR | occupied mapped "
          "free | outer / interior / other held free | lost outer / interior | coverage | "
          "ghost | border | pose error mean (cm) | load |")
    print("|---|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|")
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        cfg = with_overrides(base, seed=seed)
        arena, world = build_world(cfg)
        truth = build_truth(arena, world.positions_m())
        outer = gap.thin_outer_wall(truth)
        inner = truth.thin & ~outer
        tag = f"seed{seed}_t{at:g}"
        ref: np.ndarray | None = None
        ref_traj: np.ndarray | None = None
        for name, d in named:
            npz, js = d / f"maps_today_{tag}.npz", d / f"today_{tag}.json"
            if not npz.exists() or not js.exists():
                print(f"| {seed} | {name} | not run | | | | | | | | | | | |")
                continue
            saved = np.load(npz)
            maps = np.asarray(saved["maps"])
            if ref is None:
                ref, ref_traj = maps, np.asarray(saved["trajectory"])
            elif not np.array_equal(ref_traj, saved["trajectory"]):
                raise SystemExit(f"{d}: seed {seed}'s sampled true positions differ from "
                                 f"{named[0][1]}'s; the comparison is void")
            m = _measure_maps(list(maps), truth)
            info = json.loads(js.read_text())
            ts, cf = m["thin_split"], m["confusion"]
            lost = _majority(ref, 1) & _majority(maps, -1)
            print(f"| {seed} | {name} | {m['rows']['frozen IoU'][0]:.3f} | {m['tfrr']:.3f} | "
                  f"{ts['tfrr_outer']:.3f} | {ts['tfrr_interior']:.3f} | {cf['occ_free']:.0f} "
                  f"| {ts['outer_held_free']:.1f} / {ts['interior_held_free']:.1f} / "
                  f"{ts['other_occ_held_free']:.1f} | {int(np.count_nonzero(lost & outer))} / "
                  f"{int(np.count_nonzero(lost & inner))} | {m['coverage']:.3f} | "
                  f"{cf['free_occ_ghost']:.0f} | {cf['free_occ_border']:.0f} | "
                  f"{info['pose_error_cm_mean']:.2f} | {info.get('load', math.nan):.1f} |")
    return 0


def _streamed(args: argparse.Namespace, base: Any) -> int:
    d = Path(args.stream)
    d.mkdir(parents=True, exist_ok=True)
    seed = args.first_seed
    if args.report:
        at = args.at or args.duration
        tag = f"seed{seed}_t{at:g}"
        cfg = with_overrides(base, seed=seed)
        arena, world = build_world(cfg)
        truth = build_truth(arena, world.positions_m())
        per = {}
        for v in ("today", "true_pose"):
            saved = np.load(d / f"maps_{v}_{tag}.npz")
            traj = saved["trajectory"] - np.array(arena.origin_m)
            # a body stands within its radius of its centre; between two 1 s samples a
            # robot (<= 8 cm/s) is within 4 cm of one of them; one cell of tolerance
            paths = gap.near_points(truth.cls.shape, traj, cfg.swarm.diameter_m / 2 + 0.06)
            per[v] = json.loads((d / f"{v}_{tag}.json").read_text())
            per[v].update(_measure_maps(list(saved["maps"]), truth, paths))
        _print_report(per["today"], per["true_pose"],
                      f"{base.name}: {base.swarm.robots} robots, at {at:g} s of a "
                      f"{args.duration:g} s run, seed {seed}, stack {args.stack}; streamed "
                      f"runs, trajectories checked (load at the sample: today "
                      f"{per['today'].get('load', math.nan):.1f})")
        return 0
    _checkpoints(d, args.variant, seed,
                 [float(x) for x in args.checkpoints.split(",") if x] + [args.duration])
    cfg = with_overrides(base, seed=seed)
    cmd_path, traj_path = d / f"commands_seed{seed}.bin", d / f"trajectory_seed{seed}.npy"
    if args.variant == "today" and args.drive_from:
        # the commands of another build's finished run: identical true trajectories, so the
        # maps differ only by what the build maps (decision 0998); the estimates still differ
        src = Path(args.drive_from)
        steps = int(round(cfg.run.duration_s * 1e6)) // 50_000
        recorded = src / f"commands_seed{seed}.bin"
        need = steps * cfg.swarm.robots * 2 * 8
        if not recorded.exists() or recorded.stat().st_size < need:
            raise SystemExit(f"--drive-from {src}: {recorded.name} is missing or holds fewer "
                             f"than the {steps} steps of {cfg.swarm.robots} robots this run "
                             f"needs (a finished --stream run of seed {seed}, same duration)")
        # duck-typed as below: the run reads only ndim, shape, len() and [k] of its drive
        replay: Any = StreamDrive(recorded, steps, cfg.swarm.robots, patience_s=0.0)
        r = run_simulation(cfg, drive=replay)
        np.save(traj_path, r.trajectory)
        if not np.array_equal(np.load(src / f"trajectory_seed{seed}.npy"), r.trajectory):
            raise SystemExit(f"seed {seed}: the replayed trajectories differ from those of "
                             f"{src}; the comparison is void")
    elif args.variant == "today":
        _record_commands(cmd_path)
        r = run_simulation(cfg)
        np.save(traj_path, r.trajectory)
    else:
        steps = int(round(cfg.run.duration_s * 1e6)) // 50_000
        # duck-typed: the run reads only ndim, shape, len() and [k] of its drive
        drive: Any = StreamDrive(cmd_path, steps, cfg.swarm.robots)
        r = run_simulation(cfg, drive=drive, map_at_true_pose=True)
        waited = 0.0
        while not traj_path.exists() and waited < 3600:
            time.sleep(1.0)
            waited += 1.0
        time.sleep(2.0)  # np.save may still be writing
        if not np.array_equal(np.load(traj_path), r.trajectory):
            raise SystemExit(f"seed {seed}: the true-pose run's trajectories differ from "
                             f"today's; the comparison is void")
    (d / f"{args.variant}_seed{seed}.json").write_text(json.dumps(_measure(r), indent=1))
    print(f"{args.variant} seed {seed} done (load {os.getloadavg()[0]:.1f})", file=sys.stderr)
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=600.0, help="simulated seconds")
    ap.add_argument("--stack", default="firmware", choices=("python", "firmware"))
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "clutter_40.toml"))
    ap.add_argument("--robots", type=int, default=None, help="default: the scenario's")
    ap.add_argument("--first-seed", type=int, default=1)
    ap.add_argument("--seeds", type=int, default=1, help="seeds from --first-seed on")
    ap.add_argument("--json", default=None, help="write every figure here")
    ap.add_argument("--stream", default=None, metavar="DIR",
                    help="run one variant of --first-seed in this process (--variant), or "
                         "print the table of both (--report)")
    ap.add_argument("--variant", default="today", choices=("today", "true_pose"))
    ap.add_argument("--report", action="store_true")
    ap.add_argument("--drive-from", default=None, metavar="DIR",
                    help="with --stream --variant today: drive the robots by the commands a "
                         "finished --stream run recorded in DIR (same seed), so that builds "
                         "with different mapping rules follow identical true trajectories")
    ap.add_argument("--at", type=float, default=None,
                    help="with --report or --variants: the checkpoint to print (default the "
                         "duration)")
    ap.add_argument("--variants", default=None, metavar="NAME=DIR,...",
                    help="print one row per seed (--first-seed, --seeds) and variant from the "
                         "saved maps of finished --stream runs (the first is the reference), "
                         "with the TFRR split into outer wall and interior (decision 1016)")
    ap.add_argument("--checkpoints", default="",
                    help="with --stream: also measure the maps at these times (s, commas)")
    args = ap.parse_args(argv)
    base = load_scenario(args.scenario, duration=args.duration, robots=args.robots,
                         stack=args.stack)
    if args.variants:
        return _print_variants(args, base)
    if args.stream:
        return _streamed(args, base)
    t0 = time.perf_counter()
    per: dict[str, list[dict[str, Any]]] = {"today": [], "true pose": []}
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        cfg = with_overrides(base, seed=seed)
        a = run_simulation(cfg)
        b = run_simulation(cfg, drive=a.commands, map_at_true_pose=True)
        if not np.array_equal(a.trajectory, b.trajectory):
            raise SystemExit(f"seed {seed}: the true-pose run's trajectories differ from "
                             f"today's; the comparison is void")
        per["today"].append(_measure(a))
        per["true pose"].append(_measure(b))
        print(f"seed {seed} done ({time.perf_counter() - t0:.0f} s wall, load "
              f"{os.getloadavg()[0]:.1f})", file=sys.stderr)
    today, true_pose = _avg(per["today"]), _avg(per["true pose"])
    _print_report(today, true_pose,
                  f"{base.name}: {base.swarm.robots} robots, {args.duration:g} s, seeds "
                  f"{args.first_seed}..{args.first_seed + args.seeds - 1}, stack {args.stack}; "
                  f"identical trajectories checked")
    print(f"(wall {time.perf_counter() - t0:.0f} s; load average now "
          f"{os.getloadavg()[0]:.1f})")
    if args.json:
        Path(args.json).write_text(json.dumps({"args": vars(args), "today": per["today"],
                                               "true_pose": per["true pose"]}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
