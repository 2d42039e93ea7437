"""cffi (API mode) builder of `netsim._medium`, the radio medium's compiled per-frame work.

Simulator code, apart from the robots' code (decision 0990, built as `netsim._meter` is:
0966): it shares nothing with firmware/ and is not part of any robot image. The DCF's
per-station state and arithmetic (nc_dcf.c, decision 1004) is in the same module: it works on
the compiled medium's carrier-sense rows. `pip install -e .` runs it through setup.py's
`cffi_modules` (scripts/setup.sh does that); there is no separate in-place build.
"""

from __future__ import annotations

import os

from cffi import FFI

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(HERE)))
#: The sources, relative to the repo root (setup.py runs from there; setuptools wants them so).
SRC = os.path.relpath(HERE, ROOT).replace(os.sep, "/")

HEADERS = ("nc_medium.h", "nc_walls.h", "nc_dcf.h")
#: How the module is compiled: the medium is integer code and double comparisons; the wall
#: count (nc_walls.c, decision 0989) repeats numpy's float expressions one IEEE operation at a
#: time, so no fused multiply-add may merge two of them (-ffp-contract=off: GCC contracts by
#: default where the target has FMA, e.g. aarch64). Warnings are errors, and only the stable
#: ABI (one abi3 wheel for CPython 3.11+).
COMPILE = {
    "sources": [f"{SRC}/nc_medium.c", f"{SRC}/nc_walls.c", f"{SRC}/nc_dcf.c"],
    "include_dirs": [SRC],
    "extra_compile_args": ["-std=c99", "-O2", "-ffp-contract=off", "-Wall", "-Wextra",
                           "-Werror"],
    "libraries": ["m"],
    "py_limited_api": True,
}

ffibuilder = FFI()
# cdef: the header less its preprocessor lines (what cffi parses), so the binding is the
# header itself and the compiler checks the C against the same declarations.
for header in HEADERS:
    with open(os.path.join(HERE, header), encoding="utf-8") as f:
        ffibuilder.cdef("".join(line for line in f if not line.lstrip().startswith("#")))
ffibuilder.set_source("netsim._medium", "".join(f'#include "{h}"\n' for h in HEADERS),
                      **COMPILE)
