"""Check that the TFC links for Xtensa without any floating-point helper.

Builds the controller's units (ns_tfc, ns_tfc_plan, with ns_fixed and ns_nbr they call, and
ns_robot, which calls the controller) with size_check.py's compiler and flags, links them
with libgcc into one relocatable object, and lists the undefined and defined symbols with
`nm`: any libgcc soft-float helper (`__adddf3`, `__muldf3`, `__divdf3`, `__fixdfsi`,
`__floatsidf`, `__extendsfdf2`, the single-precision `...sf...` ones, comparisons such as
`__ltdf2`) or libm function (sqrt, fmod, sin, ...) fails the check. The lx106 has no FPU at
all, so even a single-precision operation would show up as an `sf` helper: the check proves
the controller is integer-only (decision 0890), which the ESP32-S3 then runs without its
software double emulation.

Usage: python firmware/tools/tfc_float_check.py [--build-dir DIR]; prints one JSON object,
exit 1 when a helper is found.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from size_check import CC, FIRMWARE, FLAGS, run  # noqa: E402

UNITS = ["ns_tfc", "ns_tfc_plan", "ns_fixed", "ns_nbr", "ns_robot"]
#: libgcc's floating-point helpers: arithmetic, conversions and comparisons in single (sf),
#: double (df) and wider precision, e.g. __adddf3, __fixsfsi, __floatunsidf, __ledf2.
FLOAT_HELPER = re.compile(r"^__\w*(sf|df|tf|xf)\w*$")
LIBM = {"sqrt", "sqrtf", "fmod", "fmodf", "sin", "sinf", "cos", "cosf", "atan2", "atan2f",
        "hypot", "hypotf", "floor", "floorf", "lround", "pow", "exp", "log"}


def check(build_dir: Path) -> dict[str, object]:
    """Compile UNITS into build_dir, link them with libgcc, return the report."""
    build_dir.mkdir(parents=True, exist_ok=True)
    objs = [str(build_dir / f"tfc_check_{name}.o") for name in UNITS]
    for name, obj in zip(UNITS, objs, strict=True):
        run([CC, *FLAGS, "-c", str(FIRMWARE / "src" / f"{name}.c"), "-o", obj])
    linked = build_dir / "tfc_check.o"
    # -r: one relocatable object with whatever libgcc members the units pull in resolved in.
    run([CC, "-nostdlib", "-r", "-o", str(linked), *objs, "-lgcc"])

    def names(*opts: str) -> list[str]:
        text = run(["xtensa-lx106-elf-nm", *opts, str(linked)])
        return sorted({ln.split()[-1] for ln in text.splitlines() if ln.strip()})

    undefined = names("-u")
    helpers = sorted({s for s in undefined + names("--defined-only") if FLOAT_HELPER.match(s)})
    libm = sorted(set(undefined) & LIBM)
    return {"units": UNITS, "float_helpers": helpers, "libm": libm,
            "undefined": [s for s in undefined if not s.startswith("ns_")],
            "ok": not helpers and not libm}


def main(argv: list[str] | None = None) -> int:
    """Parse --build-dir, check, print the JSON report; 0 when no helper is needed."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build-dir", type=Path, default=FIRMWARE / "build-xtensa",
                    help="where the objects go (default firmware/build-xtensa)")
    report = check(ap.parse_args(argv).build_dir)
    print(json.dumps(report, indent=2))
    return 0 if report["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
