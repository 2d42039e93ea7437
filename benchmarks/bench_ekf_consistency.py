"""The standard consistency tests of the BA-EKF over independent Monte-Carlo runs (issue 18).

For each filter (`stack.ekf`: `consider`, decision 0930, and `seed`) and each seed, one run of
the scenario; the first filter listed drives and the others replay its recorded commands
(`drive`), so every filter sees identical trajectories and sensor noise. Sampled once per
second (the engine's pose meter):

- **ANEES** per step: the NEES e^T P^-1 e (cm, cm, crad) averaged over the M seeds, against
  its two-sided 95 % band chi2(3 M) / M. Robots of one run share a merged map, so they are
  not independent of each other; the seeds are. So the band is applied per robot (robot r's
  NEES over the M seeds: M independent runs of "robot r"), and the figure is the fraction of
  (step, robot) pairs inside, above and below it; robot 0 alone is the strict
  one-robot-per-run test. The ANEES pooled over robots is printed too, with the band of
  3 M N degrees of freedom it would have if the robots were independent (they are not: that
  band is too narrow, a caveat, not a test).
- **NIS** of the accepted beam updates (1 dof each): per step, the mean nu^2 / S of every
  update accepted in that second over all runs and robots, against chi2(n) / n for its n
  updates. The updates are gated at chi2(1) 99 % (6.63), so a consistent filter's accepted
  NIS has mean E[X | X < 6.63] = F3(6.63) / F1(6.63) = 0.924, not 1; both are printed.
- **RMSE** per step of the position (cm) and heading (crad) over runs and robots.

Quantiles by the Wilson-Hilferty approximation chi2_p(k) = k (1 - 2/(9k) + z_p sqrt(2/(9k)))^3
(scipy is not in the lock); it is within 0.1 % of the exact quantile for k >= 30.

    PYTHONPATH=. python benchmarks/bench_ekf_consistency.py --robots 8 --duration 40 --seeds 4
    PYTHONPATH=. python benchmarks/bench_ekf_consistency.py --seeds 20 --duration 120  # issue 18

Runs the Python stack (`--stack firmware` is bit-identical and faster). Prints a table and,
with --json, writes every per-step series.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from netsim_protocol.ekf import EkfConfig, FixedEkf

from netsim.runs.engine_run import run_simulation
from netsim.scenario import apply_dotted, load_scenario, with_overrides

ROOT = Path(__file__).resolve().parent.parent
Z_975 = 1.959963984540054
NIS_GATED_MEAN = 0.924  # E[chi2(1) | chi2(1) < 6.63] = F3(6.63) / F1(6.63)


def chi2_quantile(p_z: float, dof: int) -> float:
    """Wilson-Hilferty quantile of chi2(dof) at the standard normal quantile p_z."""
    k = float(dof)
    c = 2.0 / (9.0 * k)
    return k * (1.0 - c + p_z * math.sqrt(c)) ** 3


def band(dof: int, runs: int) -> tuple[float, float]:
    """The two-sided 95 % band of a mean of `runs` chi2 values of `dof` dof each."""
    n = dof * runs
    return chi2_quantile(-Z_975, n) / runs, chi2_quantile(Z_975, n) / runs


def _one(cfg: Any, drive: np.ndarray | None,
         tweak: dict[str, float | int]) -> dict[str, np.ndarray]:
    factory = None
    if tweak:  # a study of the filter's parameters (EkfConfig fields)
        def factory(config: EkfConfig, x_cm: float, y_cm: float, th: float) -> FixedEkf:
            return FixedEkf(dataclasses.replace(config, **tweak), x_cm, y_cm, th)
    r = run_simulation(cfg, drive=drive, ekf_factory=factory)
    pose = r.pose
    assert pose is not None
    nis = np.array(pose.nis_robots, dtype=float)  # (K, N, 2): sum, applied
    return {"nees": np.array(pose.nees_robots, dtype=float),
            "err": np.array(pose.error_robots, dtype=float),
            "nis_sum": nis[:, :, 0], "applied": nis[:, :, 1],
            "commands": r.commands,
            "iou": np.array(r.timeseries["iou"], dtype=float)}


def analyse(runs: list[dict[str, np.ndarray]]) -> dict[str, Any]:
    """The per-step tests of one filter over M runs (see the module docstring)."""
    m = len(runs)
    nees = np.stack([r["nees"] for r in runs])  # (M, K, N)
    err = np.stack([r["err"] for r in runs])  # (M, K, N, 3)
    k_steps, n_rob = nees.shape[1], nees.shape[2]
    lo, hi = band(3, m)
    anees_r = np.nanmean(nees, axis=0)  # (K, N)
    inside = float(np.mean((anees_r >= lo) & (anees_r <= hi)))
    above = float(np.mean(anees_r > hi))
    below = float(np.mean(anees_r < lo))
    r0 = anees_r[:, 0]
    r0_in = float(np.mean((r0 >= lo) & (r0 <= hi)))
    pooled = np.nanmean(nees.reshape(m, k_steps, n_rob).transpose(1, 0, 2).reshape(k_steps, -1),
                        axis=1)
    plo, phi = band(3, m * n_rob)
    # NIS per step window: increments of the sums since the previous sample.
    s = np.stack([r["nis_sum"] for r in runs])
    a = np.stack([r["applied"] for r in runs])
    ds = np.diff(s, axis=1, prepend=0.0).sum(axis=(0, 2))
    da = np.diff(a, axis=1, prepend=0.0).sum(axis=(0, 2))
    nis_step = np.where(da > 0, ds / np.maximum(da, 1), np.nan)
    nis_in = []
    for v, n in zip(nis_step.tolist(), da.tolist(), strict=True):
        if n > 0:
            nlo, nhi = band(1, int(n))
            nis_in.append(nlo <= v <= nhi)
    nis_all = float(ds.sum() / da.sum()) if da.sum() else math.nan
    pos2 = err[..., 0] ** 2 + err[..., 1] ** 2
    rmse_pos = np.sqrt(pos2.mean(axis=(0, 2)))  # (K,)
    rmse_th = np.sqrt((err[..., 2] ** 2).mean(axis=(0, 2)))
    iou = np.stack([r["iou"] for r in runs]).mean(axis=0)
    return {
        "runs": m, "robots": n_rob, "steps": k_steps,
        "band_per_robot": [lo, hi], "anees_mean": float(np.nanmean(anees_r)),
        "anees_median": float(np.nanmedian(anees_r)),
        "frac_inside": inside, "frac_above": above, "frac_below": below,
        "robot0_frac_inside": r0_in,
        "pooled_band_if_independent": [plo, phi],
        "pooled_anees_mean": float(np.nanmean(pooled)),
        "nis_mean": nis_all, "nis_steps_inside": float(np.mean(nis_in)) if nis_in else math.nan,
        "updates": int(da.sum()),
        "rmse_pos_cm_mean": float(rmse_pos.mean()), "rmse_pos_cm_final": float(rmse_pos[-1]),
        "rmse_th_crad_mean": float(rmse_th.mean()), "iou_final": float(iou[-1]),
        "anees_robots": np.nanmean(anees_r, axis=0).tolist(),
        "rmse_pos_robots": np.sqrt(pos2.mean(axis=(0, 1))).tolist(),
        "series": {"anees_pooled": pooled.tolist(), "anees_robot0": r0.tolist(),
                   "nis": nis_step.tolist(), "rmse_pos_cm": rmse_pos.tolist(),
                   "rmse_th_crad": rmse_th.tolist()},
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "clutter_40.toml"))
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--first-seed", type=int, default=1)
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--robots", type=int, default=None)
    ap.add_argument("--filters", default="consider,seed",
                    help="stack.ekf values, comma-separated; the first drives")
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="extra scenario overrides (numbers as floats)")
    ap.add_argument("--tweak", default=None,
                    help="EkfConfig fields per filter, ';' between filters, ',' between "
                         "fields, e.g. ';map_follow=0.0625' (a study; empty: as chosen)")
    ap.add_argument("--stack", default="python", choices=("python", "firmware"))
    ap.add_argument("--json", default=None, help="write the results (with series) here")
    ap.add_argument("--save-runs", default=None, metavar="DIR",
                    help="also keep every seed's per-step arrays in DIR (one .npz a filter "
                         "and seed), so seeds run by several processes can be analysed as one")
    ap.add_argument("--analyse-runs", default=None, metavar="DIR",
                    help="run nothing: analyse the .npz files of DIR (written by --save-runs "
                         "with the same --filters/--tweak) as one set of seeds")
    args = ap.parse_args(argv)
    base = load_scenario(args.scenario, duration=args.duration, robots=args.robots,
                         stack=args.stack)
    extra: dict[str, Any] = {}
    for item in args.set:
        key, _, val = item.partition("=")
        extra[key] = float(val) if val.replace(".", "", 1).lstrip("-").isdigit() else val
    if extra:
        base = apply_dotted(base, extra, "--set")
    filters = args.filters.split(",")
    tweaks: list[dict[str, float | int]] = [{} for _ in filters]
    if args.tweak is not None:
        parts = args.tweak.split(";")
        if len(parts) != len(filters):
            ap.error("--tweak: one entry per filter")
        # An integer literal stays an int (k_max, cycle_budget must be ints).
        tweaks = [{k: int(v) if v.lstrip("-").isdigit() else float(v)
                   for k, v in (kv.split("=") for kv in p.split(",") if kv)} for p in parts]
    labels = [f + "".join(f" {k[:6]}={v:g}" for k, v in t.items())
              for f, t in zip(filters, tweaks, strict=True)]
    runs: dict[str, list[dict[str, np.ndarray]]] = {f: [] for f in labels}
    t0 = time.perf_counter()
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    if args.analyse_runs:
        for i, label in enumerate(labels):
            files = sorted(Path(args.analyse_runs).glob(f"{i}-*.npz"),
                           key=lambda q: int(q.stem.split("-")[1]))
            if not files:
                ap.error(f"--analyse-runs: no {i}-<seed>.npz for filter {label!r} in "
                         f"{args.analyse_runs}")
            for q in files:
                with np.load(q) as z:
                    runs[label].append({k: z[k] for k in z.files})
        seeds = range(0)
        args.seeds = len(runs[labels[0]])
    for seed in seeds:
        drive = None
        for f, tweak, label in zip(filters, tweaks, labels, strict=True):
            cfg = apply_dotted(with_overrides(base, seed=seed), {"stack.ekf": f}, "--filters")
            out = _one(cfg, drive, tweak)
            if drive is None:
                drive = out["commands"]
            runs[label].append(out)
            if args.save_runs:
                Path(args.save_runs).mkdir(parents=True, exist_ok=True)
                np.savez_compressed(Path(args.save_runs) / f"{labels.index(label)}-{seed}.npz",
                                    **{k: v for k, v in out.items() if k != "commands"})
        print(f"seed {seed} done ({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
        if args.json:  # the seeds so far, so a run stopped early still leaves its figures
            Path(args.json).write_text(json.dumps(
                {"args": vars(args), "seeds_done": seed - args.first_seed + 1,
                 "result": {f: analyse(r) for f, r in runs.items()}}))
    result = {f: analyse(r) for f, r in runs.items()}
    lo, hi = band(3, args.seeds)
    print(f"{args.seeds} seeds x {base.swarm.robots} robots x {args.duration:g} s; "
          f"per-robot ANEES band (3 dof, M={args.seeds}, 95 %): {lo:.2f} .. {hi:.2f}")
    cols = ("anees_mean", "anees_median", "frac_inside", "frac_above", "frac_below",
            "robot0_frac_inside", "pooled_anees_mean", "nis_mean", "nis_steps_inside",
            "updates", "rmse_pos_cm_mean", "rmse_pos_cm_final", "rmse_th_crad_mean",
            "iou_final")
    for i in range(0, len(labels), 4):
        group = labels[i:i + 4]
        print(f"{'':22s}" + "".join(f"{f:>22s}" for f in group))
        for c in cols:
            print(f"{c:22s}" + "".join(f"{result[f][c]:22.3f}" for f in group))
    print(f"(accepted NIS of a consistent filter: {NIS_GATED_MEAN} after the 99 % gate, 1 "
          f"without it; wall {time.perf_counter() - t0:.0f} s)")
    if args.json:
        Path(args.json).write_text(json.dumps({"args": vars(args), "result": result}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
