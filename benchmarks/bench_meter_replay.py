"""Replay a run's update-meter reads into a fresh meter (decision 1006): the meter's own cost.

`record` runs bench_scale's firmware case (clutter_40's density, N robots) and keeps every
read the meter got (robot, time, tiles, views, before/after) in a pickle; `replay` feeds them
to a fresh compiled meter and prints the thread CPU per read (best of --repeat), with the
meter's end state (updates seen, tracked, open) so two builds can be checked to agree. The
replay has the meter's data as its only working set, so it shows what the meter costs warm;
a live run's reads cost more (the robots' work between two reads evicts it). Figures only.

    PYTHONPATH=. python benchmarks/bench_meter_replay.py record 160 3 /tmp/reads160.pkl
    PYTHONPATH=. python benchmarks/bench_meter_replay.py replay /tmp/reads160.pkl --repeat 3
"""

from __future__ import annotations

import argparse
import pickle
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def record(n: int, sim_s: float, out: str) -> None:
    """Run the case and pickle ({n, tiles}, [reads])."""
    from benchmarks import bench_scale
    from netsim.metrics import consensus
    from netsim.runs.engine_run import run_simulation

    reads: list[tuple[int, int, list[int] | None, bytes, bool]] = []
    meta: dict[str, int] = {}
    cls: Any = consensus.CUpdateMeter
    orig_read, orig_init = cls._read, cls.__init__

    def read(self: Any, robot: int, t_us: int, tiles: Any, views: bytes, after: bool) -> None:
        reads.append((robot, t_us, None if tiles is None else list(tiles), bytes(views), after))
        orig_read(self, robot, t_us, tiles, views, after)

    def init(self: Any, n_robots: int, n_tiles: int, *args: Any, **kwargs: Any) -> None:
        meta.update(n=n_robots, tiles=n_tiles)
        orig_init(self, n_robots, n_tiles, *args, **kwargs)

    cls._read, cls.__init__ = read, init
    try:
        run_simulation(bench_scale.scenario(n, "firmware", sim_s))
    finally:
        cls._read, cls.__init__ = orig_read, orig_init
    with open(out, "wb") as f:
        pickle.dump((meta, reads), f)
    print(f"{len(reads)} reads of {meta['n']} robots, {meta['tiles']} tiles -> {out}")


def replay(path: str, repeat: int) -> None:
    """Feed the recorded reads to a fresh compiled meter, best of `repeat`."""
    from netsim.metrics.consensus import UpdateMeter

    with open(path, "rb") as f:
        meta, reads = pickle.load(f)
    best = float("inf")
    m: Any = None
    for _ in range(repeat):
        m = UpdateMeter(meta["n"], meta["tiles"], compiled=True)
        t0 = time.thread_time()
        for robot, t_us, tiles, views, after in reads:
            m._read(robot, t_us, tiles, views, after)
        best = min(best, time.thread_time() - t0)
    print(f"n={meta['n']} tiles={meta['tiles']} reads={len(reads)}: best {best:.3f} s = "
          f"{1e6 * best / max(1, len(reads)):.1f} us a read; updates seen {m.updates_seen}, "
          f"tracked {int(m._m.n_tracked)}, open {m.open_updates}")


def main(argv: list[str] | None = None) -> int:
    """Record or replay (see the module's docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    rec = sub.add_parser("record", help="run a case and keep its meter reads")
    rec.add_argument("n", type=int, help="robots")
    rec.add_argument("sim_s", type=float, help="simulated seconds")
    rec.add_argument("out", help="pickle to write")
    rep = sub.add_parser("replay", help="replay recorded reads into a fresh meter")
    rep.add_argument("path", help="pickle written by record")
    rep.add_argument("--repeat", type=int, default=3, help="replays; the best is printed")
    args = ap.parse_args(argv)
    if args.cmd == "record":
        record(args.n, args.sim_s, args.out)
    else:
        replay(args.path, max(1, args.repeat))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
