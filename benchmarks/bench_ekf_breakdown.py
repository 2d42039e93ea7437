"""Where the BA-EKF's inconsistency comes from: NEES by motion class, NIS, and update drift.

One run per seed of the Python stack (the filter is wrapped, so the firmware stack cannot be
used), `stack.ekf = consider` with optional EkfConfig tweaks. Every tick of every robot is
classified (in order): `contact<2s` within 40 ticks of a contact with a wall or robot,
`turn` |gyro| > 0.02 rad per tick, `straight` |ds| > 0.05 cm, else `still`; per class the
NEES (mean, median, fractions above chi2(3) 95 % 7.81 and below 5 % 0.352), its position
and heading parts, the mean squared errors against the filter's variances, and the NIS of
the accepted updates; per 10 s window the NEES; per robot the heading error that the beam
updates added (ticks with an accepted update) against what the predict added (ticks
without). Decision 0958 records what it found.

    PYTHONPATH=. python benchmarks/bench_ekf_breakdown.py --robots 8 --duration 120 --seeds 1
    PYTHONPATH=. python benchmarks/bench_ekf_breakdown.py --tweak range_var_cm2=4.0
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from netsim_protocol import fixed as fx
from netsim_protocol.ekf import FixedEkf, nees
from netsim_protocol.errors import LocalProtocolError

import netsim.runs.swarm as swarm
from netsim.runs.engine_run import run_simulation
from netsim.scenario import apply_dotted, load_scenario, with_overrides

ROOT = Path(__file__).resolve().parent.parent
CHI2_3_HI, CHI2_3_LO = 7.81, 0.352  # chi2(3) 95 % and 5 %


class _Recorder(FixedEkf):
    """FixedEkf that records, each tick, the truth it is judged against and its updates."""

    def __init__(self, idx: int, world: Any, origin: tuple[float, float], *a: Any) -> None:
        super().__init__(*a)
        self.idx, self.world, self.origin = idx, world, origin
        self.rows: list[tuple[Any, ...]] = []
        self._contacts = 0
        self._upd: list[tuple[float, float]] = []

    def update_one(self, measured_cm: float, exp: Any) -> bool:
        before = self._nis_sum
        ok = super().update_one(measured_cm, exp)
        nu = measured_cm - fx.to_float(exp.range_cm)
        self._upd.append((fx.to_float(self._nis_sum - before) if ok else -1.0, nu))
        return ok

    def step(self, dl: float, dr: float, dth: float, *rest: Any, **kw: Any) -> int:
        self._upd = []
        n = super().step(dl, dr, dth, *rest, **kw)
        w = self.world
        contacts = int(w.contact_ticks[self.idx])
        p = w.poses_m()[self.idx]
        x, y, th = self.pose()
        e = (x - (p[0] - self.origin[0]) * 100, y - (p[1] - self.origin[1]) * 100,
             ((th - p[2] + math.pi) % (2 * math.pi) - math.pi) * 100)
        try:
            ne = nees(e, self.covariance())
        except LocalProtocolError:
            ne = math.nan
        self.rows.append((w.time_s, (dl + dr) / 2, dth, contacts > self._contacts, ne, e,
                          self.covariance(), self._upd))
        self._contacts = contacts
        return n


def _instrument() -> dict[str, Any]:
    """Patch the world to count contact ticks and remember it; return the shared state."""
    state: dict[str, Any] = {}
    build_world = swarm.build_world

    def patched(cfg: Any, streams: Any = None) -> Any:
        arena, world = build_world(cfg, streams)
        world.contact_ticks = np.zeros(world.n, dtype=np.int64)
        step = world.step

        def counted(dt_s: float, commands: np.ndarray) -> None:
            step(dt_s, commands)
            world.contact_ticks += world._colliding

        world.step = counted
        state.update(world=world, origin=arena.origin_m)
        return arena, world

    swarm.build_world = patched
    return state


def _classify(rows: list[tuple[Any, ...]]) -> list[str]:
    out, since = [], 10**9
    for _t, ds, dth, contact, *_ in rows:
        since = 0 if contact else since + 1
        out.append("contact<2s" if since < 40 else "turn" if abs(dth) > 0.02
                   else "straight" if abs(ds) > 0.05 else "still")
    return out


def report(robots: list[list[tuple[Any, ...]]]) -> None:
    """Print the breakdown of every robot's recorded ticks."""
    by: dict[str, list[tuple[float, ...]]] = collections.defaultdict(list)
    nis: dict[str, list[float]] = collections.defaultdict(list)
    nus: list[float] = []
    for rows in robots:
        for cls, (t, _ds, _dth, _c, ne, e, p, upd) in zip(_classify(rows), rows,
                                                               strict=True):
            pm = np.array(p)
            ep = np.array(e[:2])
            part = (ne, float(ep @ np.linalg.solve(pm[:2, :2], ep)), e[2] * e[2] / pm[2, 2],
                    e[0] * e[0] + e[1] * e[1], pm[0, 0] + pm[1, 1], e[2] * e[2], pm[2, 2], t)
            by[cls].append(part)
            by["all"].append(part)
            for v, nu in upd:
                nis[cls].append(v)
                nis["all"].append(v)
                if v >= 0:
                    nus.append(nu)
    print(f"{'class':11s} {'ticks':>6s} {'NEES':>7s} {'median':>6s} {'>hi':>5s} {'<lo':>5s} "
          f"{'pos':>6s} {'head':>6s} {'e2pos':>6s} {'trPxy':>6s} {'e2th':>6s} {'Pth':>5s} "
          f"{'NIS':>5s} {'gated':>5s}")
    for cls in sorted(by):
        a = np.array(by[cls], dtype=float)
        v = np.array(nis[cls]) if nis[cls] else np.array([-1.0])
        acc = v[v >= 0]
        print(f"{cls:11s} {len(a):6d} {np.nanmean(a[:, 0]):7.2f} {np.nanmedian(a[:, 0]):6.2f} "
              f"{np.nanmean(a[:, 0] > CHI2_3_HI):5.2f} {np.nanmean(a[:, 0] < CHI2_3_LO):5.2f} "
              + " ".join(f"{np.nanmean(a[:, i]):6.2f}" for i in range(1, 6))
              + f" {np.nanmean(a[:, 6]):5.2f} {acc.mean() if acc.size else math.nan:5.2f} "
              f"{np.mean(v < 0):5.2f}")
    a = np.array(by["all"], dtype=float)
    print("NEES per 10 s (mean/median): " + "; ".join(
        f"{lo}-{lo + 10} s {np.nanmean(a[m, 0]):.2f}/{np.nanmedian(a[m, 0]):.2f}"
        for lo in range(0, int(a[:, 7].max()) + 1, 10)
        if (m := (a[:, 7] >= lo) & (a[:, 7] < lo + 10)).any()))
    print("parts per 10 s (position / heading NEES part; e2pos/trPxy; e2th/Pth): " + "; ".join(
        f"{lo}-{lo + 10} s {np.nanmean(a[m, 1]):.2f}/{np.nanmean(a[m, 2]):.2f} "
        f"({np.nanmean(a[m, 3]):.2f}/{np.nanmean(a[m, 4]):.2f}; "
        f"{np.nanmean(a[m, 5]):.2f}/{np.nanmean(a[m, 6]):.2f})"
        for lo in range(0, int(a[:, 7].max()) + 1, 10)
        if (m := (a[:, 7] >= lo) & (a[:, 7] < lo + 10)).any()))
    # Phase: each robot's ticks before its first accepted beam update and after it.
    phase: dict[str, list[tuple[float, ...]]] = collections.defaultdict(list)
    for rows in robots:
        seen = False
        for _t, ds, dth, _c, ne, e, p, upd in rows:
            seen = seen or any(v >= 0 for v, _ in upd)
            pm = np.array(p)
            ep = np.array(e[:2])
            moving = "driving" if abs(ds) > 0.05 or abs(dth) > 0.02 else "standing"
            key = ("after first update" if seen else "before any update") + ", " + moving
            phase[key].append((ne, float(ep @ np.linalg.solve(pm[:2, :2], ep)),
                               e[2] * e[2] / pm[2, 2]))
    for key in sorted(phase):
        b = np.array(phase[key], dtype=float)
        print(f"phase {key:36s} ticks {len(b):6d} NEES {np.nanmean(b[:, 0]):7.2f} "
              f"pos {np.nanmean(b[:, 1]):7.2f} head {np.nanmean(b[:, 2]):7.2f}")
    nu = np.array(nus)
    print(f"accepted innovations: mean {nu.mean():.3f} cm, sd {nu.std():.3f} cm "
          f"(variance {nu.var():.2f} cm^2)")
    for r, rows in enumerate(robots):
        upd = np.array([any(v >= 0 for v, _ in row[7]) for row in rows])[1:]
        d_eth = np.diff([row[5][2] for row in rows])
        print(f"robot {r}: heading error {rows[-1][5][2]:6.2f} crad at the end; changed by "
              f"{np.sum(d_eth[upd]):6.2f} on the {upd.sum()} ticks with an accepted update, "
              f"{np.sum(d_eth[~upd]):6.2f} on the others")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    for flag, kind, default in (("--scenario", str, str(ROOT / "scenarios" / "clutter_40.toml")),
                                ("--robots", int, 8), ("--duration", float, 120.0),
                                ("--seeds", int, 1), ("--tweak", str, "")):
        ap.add_argument(flag, type=kind, default=default)  # --tweak: range_var_cm2=4.0,...
    args = ap.parse_args(argv)
    tweak = {k: float(v) for k, v in (kv.split("=") for kv in args.tweak.split(",") if kv)}
    state = _instrument()
    base = load_scenario(args.scenario, duration=args.duration, robots=args.robots,
                         stack="python")
    robots: list[list[tuple[Any, ...]]] = []
    t0 = time.perf_counter()
    for seed in range(1, args.seeds + 1):
        made: list[_Recorder] = []

        def factory(config: Any, x: float, y: float, th: float,
                    made: list[_Recorder] = made) -> _Recorder:
            made.append(_Recorder(len(made), state["world"], state["origin"],
                                  dataclasses.replace(config, **tweak), x, y, th))
            return made[-1]

        cfg = apply_dotted(with_overrides(base, seed=seed), {"stack.ekf": "consider"},
                           "--seeds")
        run_simulation(cfg, ekf_factory=factory)
        robots.extend(r.rows for r in made)
        print(f"seed {seed} done ({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    report(robots)
    return 0


if __name__ == "__main__":
    sys.exit(main())
