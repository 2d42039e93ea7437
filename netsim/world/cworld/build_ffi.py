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
#: The module's sources: the ray casts (0995) and the physics step's wall test (1008).
UNITS = ("nw_ray", "nw_step")
# The headers are the whole binding: cffi reads them without their preprocessor lines.
for unit in UNITS:
    with open(os.path.join(HERE, f"{unit}.h"), encoding="utf-8") as f:
        ffibuilder.cdef("".join(line for line in f if not line.lstrip().startswith("#")))
ffibuilder.set_source(
    "netsim._world", "".join(f'#include "{unit}.h"\n' for unit in UNITS),
    sources=[f"{SRC}/{unit}.c" for unit in UNITS],
    include_dirs=[SRC],
    # No fused multiply-add: each product and sum rounds on its own, as numpy's do (0801).
    extra_compile_args=["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-ffp-contract=off"],
    # The stable ABI only: one abi3 wheel serves CPython 3.11 and later (setup.py).
    py_limited_api=True)
