"""Instruction count of one 20 Hz firmware tick, measured with callgrind, and its RAM/flash.

One tick = 16 IR beams into the ATOP mapper, one PDE encode (the frame sent), and the merge
of two received frames (a peer's). The driver (firmware/tools/bench_tick.c) runs two robots
circling a 4 m x 4 m room with a pillar; after a warm-up the measured ticks are collected with
`valgrind --tool=callgrind --toggle-collect=bench_one_tick`. The counts are x86-64
instructions of the host build (gcc -O2), a proxy for the ESP32's: Xtensa counts differ.
The BA-EKF and TFC stages are not implemented in the firmware yet, so they are not counted.
Flash per module comes from firmware/tools/size_check.py (Xtensa, -Os), RAM from sizeof.

Usage: python benchmarks/bench_firmware.py [--warmup N] [--ticks N] [--opt -O2]
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
FW = ROOT / "firmware"
GOAL = 120_000
CORE = ["ns_mem", "ns_crc", "ns_codec", "ns_map", "ns_atop", "ns_merge", "ns_pde", "ns_node"]
# Inclusive counts of these functions split the tick into its stages.
STAGES = {
    "atop (mapper, 16 beams)": "ns_mapper_tick",
    "pde (pack + encode 1 frame)": "ns_pde_pack",
    "scc (decode + merge 2 frames)": "ns_node_on_packet",
}
PARTS = {"crc": "ns_crc16", "decode records": "ns_decode_next", "encode records":
         "ns_encode_record", "majority (FULL/MAJ)": "ns_block_majority"}


def inclusive(annotate: str, func: str) -> int:
    """Inclusive Ir of `func` from callgrind_annotate --inclusive=yes output (0 if absent)."""
    for line in annotate.splitlines():
        m = re.match(r"\s*([\d,]+)\s+(?:\([^)]*\)\s+)?\S*:" + re.escape(func) + r"(\s|$)", line)
        if m:
            return int(m.group(1).replace(",", ""))
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--warmup", type=int, default=200)
    ap.add_argument("--ticks", type=int, default=50)
    ap.add_argument("--opt", default="-O2")
    args = ap.parse_args(argv)
    for tool in ("gcc", "valgrind", "callgrind_annotate"):
        if shutil.which(tool) is None:
            print(f"bench_firmware: {tool} not found", file=sys.stderr)
            return 2
    with tempfile.TemporaryDirectory() as tmp:
        exe = Path(tmp) / "bench_tick"
        subprocess.run(["gcc", "-std=c99", args.opt, "-g", f"-I{FW / 'include'}",
                        f"-I{FW / 'src'}", *[str(FW / "src" / f"{m}.c") for m in CORE],
                        str(FW / "tools" / "bench_tick.c"), "-lm", "-o", str(exe)], check=True)
        out = Path(tmp) / "cg.out"
        run = subprocess.run(["valgrind", "--tool=callgrind", "--toggle-collect=bench_one_tick",
                              f"--callgrind-out-file={out}", str(exe), str(args.warmup),
                              str(args.ticks)], capture_output=True, text=True, check=True)
        sizes = json.loads(run.stdout.strip().splitlines()[-1])
        ann = subprocess.run(["callgrind_annotate", "--inclusive=yes", str(out)],
                             capture_output=True, text=True, check=True).stdout
    total = inclusive(ann, "bench_one_tick")
    n = args.ticks
    size = subprocess.run([sys.executable, str(FW / "tools" / "size_check.py"), "--build-dir",
                           str(Path(tempfile.gettempdir()) / "ns-bench-xtensa")],
                          capture_output=True, text=True)
    flash = json.loads(size.stdout)["modules"] if size.stdout.strip() else {}

    print(f"firmware tick: {n} measured ticks after {args.warmup} warm-up ticks, "
          f"x86-64 gcc {args.opt}, callgrind")
    print(f"instructions per tick (mean): {total / n:,.0f}   goal <= {GOAL:,}: "
          f"{'met' if total / n <= GOAL else 'NOT met'}")
    print("  (BA-EKF and TFC are not in the firmware yet: not included)")
    print()
    print(f"{'stage':34s} {'instr/tick':>12s}")
    for name, func in STAGES.items():
        print(f"{name:34s} {inclusive(ann, func) / n:12,.0f}")
    print(f"{'  of which':34s}")
    for name, func in PARTS.items():
        print(f"{'    ' + name:34s} {inclusive(ann, func) / n:12,.0f}")
    print()
    ram = {"ns_map (cells, fine slots, masks, sums)": sizes["sizeof_map"],
           "ns_atop (persist, touched, edge cache)": sizes["sizeof_mapper"],
           "ns_pde (refresh pointer)": sizes["sizeof_pde"],
           "ns_node total (static in the port)": sizes["sizeof_node"]}
    print(f"{'RAM (x86-64 sizeof, 25x25 tiles)':44s} {'bytes':>8s}")
    for name, b in ram.items():
        print(f"{name:44s} {b:8,d}")
    print()
    print(f"{'flash (Xtensa -Os .text, size_check)':44s} {'bytes':>8s}")
    for mod, sec in flash.items():
        print(f"{mod:44s} {sec['text']:8,d}")
    if flash:
        print(f"{'core total':44s} {sum(m['text'] for m in flash.values()):8,d}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
