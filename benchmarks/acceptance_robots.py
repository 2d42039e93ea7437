"""The robots issue's acceptance figures, measured: 40 robots in the randomized-clutter room.

Per seed, ATOP + SCC drives (its recorded commands are replayed by every other variant, so
trajectories and sensor noise are identical, decision 0504):

- ATOP / log-odds (OctoMap defaults) / Bresenham with SCC, and ATOP with mean consensus;
- ATOP + SCC with the float reference EKF (`FloatEkf`) instead of the Q16.16 one, for the
  fixed-point and float pose errors side by side;
- then SCC and mean with the robots standing still and all in radio range (the merge alone).

ATOP and Bresenham with SCC run on the C stack (`--stack firmware`): it is bit-identical to
the Python stack (tests/firmware/test_robot_differential.py) and several times faster.
Log-odds, mean and the float filter exist only in Python.

Prints each figure beside its target; nothing is asserted. The coverage curve's shape is
judged by a least-squares logistic fit (R^2) against a saturating exponential (R^2): a
sigmoid has a slow start the exponential cannot follow.

    PYTHONPATH=. python benchmarks/acceptance_robots.py                # 2 seeds x 600 s
    PYTHONPATH=. python benchmarks/acceptance_robots.py --seeds 1 --duration 120 --robots 12
    PYTHONPATH=. python benchmarks/acceptance_robots.py --seeds 1 --first-seed 2 --only float
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from netsim_protocol.ekf import FloatEkf

from netsim.runs.engine_run import RunResult, run_simulation
from netsim.scenario import apply_dotted, load_scenario, with_overrides

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "clutter_40.toml"


def _fit_r2(t: np.ndarray, y: np.ndarray, model: str) -> float:
    """R^2 of the best least-squares fit of a logistic or a saturating exponential."""
    best = -math.inf
    ss_tot = float(np.sum((y - y.mean()) ** 2)) or 1e-12
    top = max(float(y.max()), 1e-6)
    for a in np.linspace(top, min(1.0, top * 1.3), 7):
        for k in np.geomspace(1e-3, 1.0, 60):
            if model == "logistic":
                for t0 in np.linspace(t.min(), t.max(), 40):
                    f = a / (1 + np.exp(-k * (t - t0)))
                    best = max(best, 1 - float(np.sum((y - f) ** 2)) / ss_tot)
            else:
                f = a * (1 - np.exp(-k * (t - t.min())))
                best = max(best, 1 - float(np.sum((y - f) ** 2)) / ss_tot)
    return best


def _first_time(ts: Any, col: str, level: float) -> float | None:
    hit = ts[ts[col] >= level]
    return None if hit.empty else float(hit["t_s"].iloc[0])


def _run(cfg: Any, label: str, **kw: Any) -> RunResult:
    t0 = time.perf_counter()
    r = run_simulation(cfg, **kw)
    s = r.summary
    print(f"  {label:<28} {time.perf_counter() - t0:7.1f} s wall  iou {s['iou']:.3f}  "
          f"tfrr {s['tfrr']:.3f}  coverage {s['coverage']:.3f}  "
          f"disagreement {s['disagreement_final']}  consensus {s['consensus_time_s']}",
          file=sys.stderr, flush=True)
    return r


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=2, help="how many seeds (default 2)")
    ap.add_argument("--first-seed", type=int, default=1, help="the first seed (default 1)")
    ap.add_argument("--duration", type=float, default=600.0, help="simulated seconds")
    ap.add_argument("--robots", type=int, default=None, help="override the scenario's 40")
    ap.add_argument("--standing-duration", type=float, default=120.0,
                    help="simulated seconds of the standing-robot merge runs")
    ap.add_argument("--only", default="mappers,mean,float,standing",
                    help="which runs beside the driving one, comma-separated from mappers "
                         "(log-odds, Bresenham), mean, float, standing (default: all)")
    ap.add_argument("--json", type=Path, default=None, help="also write the figures here")
    ap.add_argument("--out", type=Path, default=None,
                    help="also write each variant's time series (CSV) and acceptance.png here")
    args = ap.parse_args(argv)
    only = set(args.only.split(","))
    if not only <= {"mappers", "mean", "float", "standing"}:
        ap.error(f"--only: got {args.only!r}; allowed: mappers, mean, float, standing")

    base = load_scenario(str(SCENARIO), duration=args.duration, robots=args.robots)
    report: dict[str, Any] = {"scenario": base.name, "robots": base.robots,
                              "duration_s": args.duration, "seeds": []}
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    for seed in seeds:
        print(f"seed {seed}:", file=sys.stderr)
        drive_cfg = with_overrides(base, seed=seed, stack="firmware")
        ref = _run(drive_cfg, "atop+scc (C stack, drives)")
        drive = ref.commands
        runs = {("atop", "scc"): ref}
        for mapper, merge, stack, part in (("logodds", "scc", "python", "mappers"),
                                           ("bresenham", "scc", "firmware", "mappers"),
                                           ("atop", "mean", "python", "mean")):
            if part in only:
                cfg = with_overrides(base, seed=seed, mapper=mapper, merge=merge, stack=stack)
                runs[(mapper, merge)] = _run(cfg, f"{mapper}+{merge} ({stack})", drive=drive)
        flt = (_run(with_overrides(base, seed=seed, stack="python"), "atop+scc, float EKF",
                    drive=drive, ekf_factory=FloatEkf) if "float" in only else None)
        same = all(np.array_equal(r.trajectory, ref.trajectory) for r in runs.values())
        same = same and (flt is None or np.array_equal(flt.trajectory, ref.trajectory))
        still = apply_dotted(with_overrides(base, seed=seed, duration=args.standing_duration),
                             {"swarm.speed_mps": 0.0, "radio.range_m": 6.0}, "acceptance")
        standing = {m: _run(with_overrides(still, merge=m,
                                           stack="firmware" if m == "scc" else "python"),
                            f"standing, {m}") for m in ("scc", "mean")
                    if "standing" in only}
        ts = ref.timeseries
        t = ts["t_s"].to_numpy()
        cov = ts["coverage"].to_numpy()
        row = {
            "seed": seed,
            "trajectories_identical": bool(same),
            "variants": {f"{m}+{g}": {k: r.summary[k] for k in (
                "iou", "tfrr", "coverage", "coverage_union", "disagreement_final",
                "consensus_time_s", "pose_error_cm", "nees_mean")}
                for (m, g), r in runs.items()},
            "float_ekf": {k: flt.summary[k] if flt is not None else None
                          for k in ("pose_error_cm", "pose_error_cm_mean", "nees_mean", "iou")},
            "fixed_ekf": {k: ref.summary[k] for k in ("pose_error_cm", "pose_error_cm_mean",
                                                       "nees_mean")},
            "coverage_logistic_r2": _fit_r2(t, cov, "logistic"),
            "coverage_exponential_r2": _fit_r2(t, cov, "exponential"),
            "coverage_t50_s": _first_time(ts, "coverage", 0.5),
            "coverage_t90_s": _first_time(ts, "coverage", 0.9),
            "coverage_t95_s": _first_time(ts, "coverage", 0.95),
            "disagreement_min_last_quarter": {
                f"{m}+{g}": int(r.timeseries["disagreement"].iloc[3 * len(t) // 4:].min())
                for (m, g), r in runs.items() if m == "atop"},
            "standing": {m: {"consensus_time_s": r.summary["consensus_time_s"],
                             "disagreement_final": r.summary["disagreement_final"],
                             "disagreement_min_second_half": int(
                                 r.timeseries["disagreement"].iloc[
                                     len(r.timeseries) // 2:].min())}
                         for m, r in standing.items()},
            "mask_precision": ref.summary["mask_precision"],
            "mask_recall": ref.summary["mask_recall"],
            "collisions_per_robot_hour": ref.summary["robot_collisions_per_hour"],
            "sim_s_per_wall_s": ref.summary["real_time_factor"],
        }
        report["seeds"].append(row)
        if args.out is not None:
            series = {f"{m}+{g}": r for (m, g), r in runs.items()}
            series.update({f"standing-{m}": r for m, r in standing.items()})
            if flt is not None:
                series["float-ekf"] = flt
            _write_series(args.out, seed, series)

    print(f"acceptance: {report['scenario']}, {report['robots']} robots, "
          f"{args.duration:g} s, seeds {seeds.start}..{seeds.stop - 1}")

    def mean(path: list[str]) -> float | None:
        vals = []
        for row in report["seeds"]:
            v: Any = row
            for p in path:
                v = v.get(p) if isinstance(v, dict) else None
            if v is not None:
                vals.append(float(v))
        return float(np.mean(vals)) if vals else None

    def fmt(v: float | None, pct: bool = False) -> str:
        if v is None:
            return "-"
        return f"{100 * v:.1f}%" if pct else f"{v:.3f}"

    atop_tfrr = mean(["variants", "atop+scc", "tfrr"])
    lo_tfrr = mean(["variants", "logodds+scc", "tfrr"])
    lines = [
        ("ATOP TFRR (target >= 95 %)", fmt(atop_tfrr, True)),
        ("log-odds TFRR (paper 58.4 %)", fmt(lo_tfrr, True)),
        ("Bresenham TFRR", fmt(mean(["variants", "bresenham+scc", "tfrr"]), True)),
        ("ATOP - log-odds (target >= 25 points)",
         "-" if atop_tfrr is None or lo_tfrr is None else f"{100 * (atop_tfrr - lo_tfrr):.1f}"),
        ("final IoU, ATOP+SCC (target >= 0.89)", fmt(mean(["variants", "atop+scc", "iou"]))),
        ("final IoU, log-odds / Bresenham",
         f"{fmt(mean(['variants', 'logodds+scc', 'iou']))} / "
         f"{fmt(mean(['variants', 'bresenham+scc', 'iou']))}"),
        ("coverage per robot (target >= 95 %)",
         fmt(mean(["variants", "atop+scc", "coverage"]), True)),
        ("coverage, union of robots", fmt(mean(["variants", "atop+scc", "coverage_union"]),
                                          True)),
        ("coverage t50 / t90 / t95 (s)",
         " / ".join(fmt(mean([k])) for k in ("coverage_t50_s", "coverage_t90_s",
                                            "coverage_t95_s"))),
        ("coverage fit R^2: logistic / exponential",
         f"{fmt(mean(['coverage_logistic_r2']))} / {fmt(mean(['coverage_exponential_r2']))}"),
        ("SCC disagreement, final (target 0)",
         fmt(mean(["variants", "atop+scc", "disagreement_final"]))),
        ("SCC consensus time (s)", ", ".join(
            str(r["variants"]["atop+scc"]["consensus_time_s"]) for r in report["seeds"])),
        ("SCC / mean: min disagreement, last quarter", ", ".join(
            f"{r['disagreement_min_last_quarter'].get('atop+scc')} / "
            f"{r['disagreement_min_last_quarter'].get('atop+mean')}" for r in report["seeds"])),
        ("mean-consensus disagreement, final (target > 0)",
         fmt(mean(["variants", "atop+mean", "disagreement_final"]))),
        ("standing, SCC consensus time (s)", ", ".join(
            str(r["standing"].get("scc", {}).get("consensus_time_s")) for r in report["seeds"])),
        ("standing, mean: min disagreement, 2nd half", ", ".join(
            str(r["standing"].get("mean", {}).get("disagreement_min_second_half"))
            for r in report["seeds"])),
        ("pose error final, Q16.16 / float (cm)",
         f"{fmt(mean(['fixed_ekf', 'pose_error_cm']))} / "
         f"{fmt(mean(['float_ekf', 'pose_error_cm']))}"),
        ("pose error mean over run, Q16.16 / float (cm)",
         f"{fmt(mean(['fixed_ekf', 'pose_error_cm_mean']))} / "
         f"{fmt(mean(['float_ekf', 'pose_error_cm_mean']))}"),
        (f"mean NEES in the run, Q16.16 / float (95 % band for {base.robots} robots: "
         f"{_band(base.robots)})",
         f"{fmt(mean(['fixed_ekf', 'nees_mean']))} / {fmt(mean(['float_ekf', 'nees_mean']))}"),
        ("neighbour masking precision / recall",
         f"{fmt(mean(['mask_precision']))} / {fmt(mean(['mask_recall']))}"),
        ("collisions per robot-hour", fmt(mean(["collisions_per_robot_hour"]))),
        ("trajectories identical across variants",
         str(all(r["trajectories_identical"] for r in report["seeds"]))),
        ("driving run, sim s per wall s (C stack)", fmt(mean(["sim_s_per_wall_s"]))),
    ]
    width = max(len(k) for k, _ in lines)
    for k, v in lines:
        print(f"  {k:<{width}}  {v}")
    if args.json is not None:
        args.json.write_text(json.dumps(report, indent=2, sort_keys=True, default=str) + "\n")
    return 0


def _write_series(out: Path, seed: int, results: dict[str, RunResult]) -> None:
    """Write every variant's time series and a figure of coverage and disagreement."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    for name, r in results.items():
        r.timeseries.to_csv(out / f"seed{seed}-{name}.csv", index=False)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    for name in ("atop+scc", "logodds+scc", "bresenham+scc", "atop+mean"):
        if name not in results:
            continue
        ts = results[name].timeseries
        ax1.plot(ts["t_s"], ts["coverage"], label=f"{name} coverage")
        ax2.plot(ts["t_s"], ts["disagreement"], label=name)
    ax1.plot(results["atop+scc"].timeseries["t_s"], results["atop+scc"].timeseries["iou"],
             "k--", label="atop+scc IoU")
    ax1.axhline(0.95, color="grey", lw=0.8)
    ax1.set_xlabel("time (s)")
    ax1.set_ylabel("share")
    ax1.legend(fontsize=7)
    ax2.set_yscale("symlog", linthresh=10)
    ax2.set_xlabel("time (s)")
    ax2.set_ylabel("cells differing between robots")
    ax2.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / f"acceptance-seed{seed}.png", dpi=100)
    plt.close(fig)


def _band(m: int) -> str:
    """95 % band of a mean of m NEES values of a consistent 3-state filter (Wilson-Hilferty)."""
    def q(p_z: float) -> float:
        k = 3 * m
        return k * (1 - 2 / (9 * k) + p_z * math.sqrt(2 / (9 * k))) ** 3 / m
    return f"{q(-1.959964):.2f}..{q(1.959964):.2f}"


if __name__ == "__main__":
    sys.exit(main())
