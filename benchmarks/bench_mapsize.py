"""Memory of maps sized at run time (issue 13, issue 15's large floor; decision 0885).

Each case runs `netsim run` in its own child process for a short simulated duration and
prints the child's peak RSS (VmHWM) and the per-robot C state the firmware binding holds
(sizeof ns_node_t + the node's arena for this map + sizeof ns_robot_t). The cases:

- `floor`: a synthetic floor the benchmark writes (a P5 map at 5 cm/px with walls every
  2.5 m, default 39 m x 39 m = 1,521 m^2, 244 x 244 = 59,536 tiles) on `--stack firmware`;
- `clutter_40`: the built-in scenario (40 robots, 4 m x 4 m) on `--stack firmware`.

Figures only, nothing asserted; run it on a quiet machine or give the load next to the figure
(it prints `uptime`'s load average before and after each case).

    PYTHONPATH=. python benchmarks/bench_mapsize.py                 # both cases, 2 s each
    PYTHONPATH=. python benchmarks/bench_mapsize.py --cases floor --robots 40 --duration 1
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

#: The child: run one scenario through the CLI's own entry point, then report VmHWM.
CHILD = r"""
import json, sys
from netsim.cli import main
rc = main(sys.argv[1:])
hwm = next(int(l.split()[1]) for l in open('/proc/self/status') if l.startswith('VmHWM'))
print('BENCH ' + json.dumps({'rc': rc, 'peak_rss_kib': hwm}), file=sys.stderr)
"""


def write_floor(folder: Path, side_m: float, res_m: float = 0.05) -> Path:
    """A square P5 floor of side_m metres: outer walls, a wall every 2.5 m with doorways."""
    import numpy as np

    n = int(round(side_m / res_m))
    img = np.full((n, n), 254, np.uint8)
    img[:2, :] = img[-2:, :] = 0
    img[:, :2] = img[:, -2:] = 0
    step = int(round(2.5 / res_m))
    door = int(round(0.6 / res_m))
    for k in range(step, n - 2, step):
        img[k, :] = 0
        img[:, k] = 0
        for j in range(step // 2, n, step):  # a doorway in every wall segment
            img[k, j:j + door] = 254
            img[j:j + door, k] = 254
    (folder / "floor.pgm").write_bytes(b"P5\n%d %d\n255\n" % (n, n) + img.tobytes())
    yaml = folder / "floor.yaml"
    yaml.write_text(f"image: floor.pgm\nresolution: {res_m}\norigin: [0.0, 0.0, 0.0]\n"
                    "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    return yaml


def per_robot_c_bytes(tiles_x: int, tiles_y: int) -> dict[str, int]:
    """What the firmware binding holds per robot for a map of tiles_x x tiles_y tiles."""
    from netsim._firmware import ffi, lib

    node = ffi.sizeof("ns_node_t")
    # A tree from before decision 0885 has no arena: its node holds every array itself.
    arena = (lib.ns_node_arena_bytes(tiles_x, tiles_y) if hasattr(lib, "ns_node_arena_bytes")
             else 0)
    robot = ffi.sizeof("ns_robot_t")
    return {"sizeof_node": node, "node_arena": arena, "sizeof_robot": robot,
            "total": node + arena + robot}


def load() -> str:
    """uptime's load averages."""
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def run_case(args: list[str]) -> dict[str, object]:
    before = load()
    proc = subprocess.run([sys.executable, "-c", CHILD, *args], capture_output=True, text=True,
                          check=False)
    line = next((ln for ln in proc.stderr.splitlines() if ln.startswith("BENCH ")), None)
    if line is None:
        return {"error": proc.stderr.strip().splitlines()[-1:] or ["no output"],
                "load_before": before, "load_after": load()}
    rep = json.loads(line[len("BENCH "):])
    rep.update(load_before=before, load_after=load())
    return rep


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--cases", nargs="+", default=["floor", "clutter_40"],
                    choices=["floor", "clutter_40"])
    ap.add_argument("--duration", type=float, default=2.0, help="simulated seconds per case")
    ap.add_argument("--robots", type=int, default=8, help="robots on the floor")
    ap.add_argument("--side-m", type=float, default=39.0, help="side of the square floor")
    ns = ap.parse_args()
    from netsim.metrics.truth import TILE_M

    def tiles_of(width_m: float, height_m: float) -> tuple[int, int]:
        # netsim.runs.maplimits.tiles_of, inlined so the script also measures an older tree
        return (max(1, math.ceil(width_m / TILE_M - 1e-9)),
                max(1, math.ceil(height_m / TILE_M - 1e-9)))

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for case in ns.cases:
            if case == "floor":
                yaml = write_floor(folder, ns.side_m)
                args = ["run", "--map", str(yaml), "--robots", str(ns.robots)]
                tx, ty = tiles_of(ns.side_m, ns.side_m)
                what = (f"floor {ns.side_m:g} m x {ns.side_m:g} m = {ns.side_m ** 2:,.0f} m^2 "
                        f"({tx} x {ty} = {tx * ty:,} tiles), {ns.robots} robots")
            else:
                args = ["run", "clutter_40"]
                tx, ty = tiles_of(4.0, 4.0)
                what = f"clutter_40 (4 m x 4 m, {tx * ty} tiles), 40 robots"
            args += ["--stack", "firmware", "--duration", str(ns.duration), "--no-progress",
                     "--out", str(folder / f"out-{case}")]
            rep = run_case(args)
            rep.update(case=what, duration_s=ns.duration,
                       per_robot_c=per_robot_c_bytes(tx, ty))
            print(json.dumps(rep))
            if "peak_rss_kib" in rep:
                print(f"{what}: peak RSS {int(rep['peak_rss_kib']) / 1024 ** 2:.2f} GiB "
                      f"(load {rep['load_before']} -> {rep['load_after']}); per robot in C "
                      f"{rep['per_robot_c']['total'] / 1024:,.0f} KiB", file=sys.stderr)


if __name__ == "__main__":
    main()
