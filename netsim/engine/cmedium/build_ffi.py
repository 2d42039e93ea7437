"""cffi (API mode) builder of `netsim._medium`, the radio medium's compiled per-frame work.

Simulator code, apart from the robots' code (decision 0990, built as `netsim._meter` is:
0966): it shares nothing with firmware/ and is not part of any robot image. `pip install -e .`
runs it through setup.py's `cffi_modules` (scripts/setup.sh does that); there is no separate
in-place build.
"""

from __future__ import annotations

import os

from cffi import FFI

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(HERE)))
#: The sources, relative to the repo root (setup.py runs from there; setuptools wants them so).
SRC = os.path.relpath(HERE, ROOT).replace(os.sep, "/")

ffibuilder = FFI()
# The header is the whole binding: cffi reads it without its preprocessor lines, so the
# declarations cannot drift from the C (the compiler checks the struct against them).
HEADERS = ("nc_medium.h",)
for header in HEADERS:
    with open(os.path.join(HERE, header), encoding="utf-8") as f:
        ffibuilder.cdef("".join(line for line in f if not line.lstrip().startswith("#")))
ffibuilder.set_source(
    "netsim._medium", "".join(f'#include "{h}"\n' for h in HEADERS),
    sources=[f"{SRC}/{h[:-2]}.c" for h in HEADERS],
    include_dirs=[SRC],
    # Integer code and double comparisons only (no arithmetic on floats); warnings are errors.
    extra_compile_args=["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror"],
    # The stable ABI only: one abi3 wheel serves CPython 3.11 and later (setup.py).
    py_limited_api=True)
