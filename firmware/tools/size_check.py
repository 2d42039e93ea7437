"""Cross-build the firmware core for Xtensa and check its flash and static RAM.

Builds every core module with `xtensa-lx106-elf-gcc -Os -ffreestanding` (no C library: the
ESP8266 toolchain ships none, a close proxy for the ESP32-S3's code size), links them with
tools/size_image.c (one statically held node for the default 4 m x 4 m map at 2 cm, plus the
radio buffers) into firmware/build-xtensa/ns_image.elf, and prints a JSON report:
.text/.data/.bss per module and for the image. Exit status 1 when .text > 32 KiB, static RAM
(.data + .bss) > 64 KiB, `nm` shows malloc or free, or anything but libgcc's integer helpers
is left undefined.

Usage: python firmware/tools/size_check.py [--build-dir DIR]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

FIRMWARE = Path(__file__).resolve().parent.parent
CORE = ["ns_mem", "ns_crc", "ns_codec", "ns_map", "ns_atop", "ns_merge", "ns_pde", "ns_node",
        "ns_sha256", "ns_auth"]
#: The TFC controller (ns_tfc.h).
CORE.append("ns_tfc")
#: libm functions ns_tfc calls: double precision, the functions the host's CPython calls, so
#: the commands equal Python's (docs/decisions/0310-firmware-tfc-doubles.md). ESP-IDF links
#: newlib's libm; this freestanding link has none, so they are listed, not counted.
LIBM = {"cos", "sin", "atan2", "sqrt", "fmod"}
CC = "xtensa-lx106-elf-gcc"
TEXT_LIMIT = 32 * 1024
RAM_LIMIT = 64 * 1024
FLAGS = ["-std=c99", "-Os", "-ffreestanding", "-fno-builtin",
         "-fno-tree-loop-distribute-patterns", "-ffunction-sections",
         "-fdata-sections", "-Wall", "-Wextra", "-Werror", "-Wconversion", "-Wshadow",
         "-mlongcalls", f"-I{FIRMWARE / 'include'}", f"-I{FIRMWARE / 'src'}"]


def run(cmd: list[str]) -> str:
    """Run a tool; raise SystemExit with its output when it fails."""
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.stderr.write(proc.stdout + proc.stderr)
        raise SystemExit(f"size_check: failed: {' '.join(cmd)}")
    return proc.stdout


def berkeley(path: Path) -> dict[str, int]:
    """text/data/bss of an object or ELF as `size` reports them (.rodata counts as text)."""
    line = run(["xtensa-lx106-elf-size", str(path)]).strip().splitlines()[-1].split()
    return {"text": int(line[0]), "data": int(line[1]), "bss": int(line[2])}


def main(argv: list[str] | None = None) -> int:
    """Build, measure, print the JSON report, return 0 when within the limits."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build-dir", type=Path, default=FIRMWARE / "build-xtensa")
    args = ap.parse_args(argv)
    out = args.build_dir
    out.mkdir(parents=True, exist_ok=True)
    modules: dict[str, dict[str, int]] = {}
    objs = []
    for name in CORE + ["size_image"]:
        src = FIRMWARE / ("tools" if name == "size_image" else "src") / f"{name}.c"
        obj = out / f"{name}.o"
        run([CC, *FLAGS, "-c", str(src), "-o", str(obj)])
        objs.append(str(obj))
        if name != "size_image":
            modules[name] = berkeley(obj)
    elf = out / "ns_image.elf"
    # -nostdlib: no C library and no start files; libgcc only for 64-bit shifts and division.
    run([CC, "-nostdlib", "-Wl,--gc-sections", "-Wl,-e,ns_image_entry", "-o", str(elf),
         *objs, "-lgcc"])
    run(["xtensa-lx106-elf-ar", "rcs", str(out / "libns_core.a"), *objs[:-1]])
    image = berkeley(elf)
    undefined = sorted({ln.split()[-1] for o in objs
                        for ln in run(["xtensa-lx106-elf-nm", "-u", o]).splitlines()
                        if ln.strip()})
    external = [s for s in undefined if not s.startswith("ns_")]
    symbols = run(["xtensa-lx106-elf-nm", str(elf)]).split()
    allocators = sorted({s for s in symbols if s in ("malloc", "free", "calloc", "realloc")})
    libgcc = [s for s in external if s.startswith("__")]
    other = [s for s in external if not s.startswith("__") and s not in LIBM]
    text_total = sum(m["text"] for m in modules.values())
    ram = image["data"] + image["bss"]
    fails = []
    if text_total > TEXT_LIMIT:
        fails.append(f"core .text {text_total} B > {TEXT_LIMIT} B")
    if ram > RAM_LIMIT:
        fails.append(f"static RAM {ram} B > {RAM_LIMIT} B")
    if allocators:
        fails.append(f"allocator symbols present: {allocators}")
    if other:
        fails.append(f"C library symbols needed: {other}")
    report = {
        "toolchain": run([CC, "-dumpversion"]).strip(),
        "flags": " ".join(f for f in FLAGS if not f.startswith("-I")),
        "modules": modules,
        "core_text_bytes": text_total,
        "image": {**image, "static_ram_bytes": ram, "elf": elf.name},
        "map": {"tiles": "25x25", "cell_size_m": 0.02, "side_m": 4.0},
        "limits": {"text_bytes": TEXT_LIMIT, "static_ram_bytes": RAM_LIMIT},
        "libgcc_helpers": libgcc,
        "libm_needed_not_counted": sorted(LIBM & set(external)),
        "allocators": allocators,
        "ok": not fails,
        "failures": fails,
    }
    print(json.dumps(report, indent=2))
    return 0 if not fails else 1


if __name__ == "__main__":
    sys.exit(main())
