"""cffi (API mode) builder of `netsim._world`, the world's compiled ray casts (decision 0995).

Simulator code, apart from the robots' code: it shares nothing with firmware/ and is not part
of any robot image. `pip install -e .` runs it through setup.py's `cffi_modules`. Without the
module, netsim/world/world.py runs its numpy loops (the reference; the same bits).
"""

from __future__ import annotations

import os

from cffi import FFI

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(HERE)))
#: The sources, relative to the repo root (setup.py runs from there; setuptools wants them so).
SRC = os.path.relpath(HERE, ROOT).replace(os.sep, "/")

ffibuilder = FFI()
# The header is the whole binding: cffi reads it without its preprocessor lines.
with open(os.path.join(HERE, "nw_ray.h"), encoding="utf-8") as f:
    ffibuilder.cdef("".join(line for line in f if not line.lstrip().startswith("#")))
ffibuilder.set_source(
    "netsim._world", '#include "nw_ray.h"\n',
    sources=[f"{SRC}/nw_ray.c"],
    include_dirs=[SRC],
    # No fused multiply-add: each product and sum rounds on its own, as numpy's do (0801).
    extra_compile_args=["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-ffp-contract=off"],
    # The stable ABI only: one abi3 wheel serves CPython 3.11 and later (setup.py).
    py_limited_api=True)
