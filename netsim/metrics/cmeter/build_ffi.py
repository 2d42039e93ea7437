"""cffi (API mode) builder of `netsim._meter`, the update meter's compiled per-read work.

Measurement code, apart from the robots' code (decision 0966): it shares nothing with
firmware/ and is not part of any robot image. `pip install -e .` runs it through setup.py's
`cffi_modules`; `python netsim/metrics/cmeter/build_ffi.py` builds the module in place (into
netsim/) without pip.
"""

from __future__ import annotations

import os
import sys

from cffi import FFI

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(HERE)))

CDEF = """
typedef enum { NM_OK = 0, NM_ERR_ARG = -1, NM_ERR_TILE = -2 } nm_err_t;
typedef struct {
    uint32_t n_robots; uint32_t n_tiles; uint32_t max_tracked;
    uint64_t updates_seen; uint64_t stride; uint32_t n_differing; uint32_t n_open;
    uint32_t n_tracked; uint8_t agreed; int64_t agreed_since_us;
    int64_t *last_update_us;
    ...;
} nm_meter_t;
size_t nm_meter_arena_bytes(uint32_t n_robots, uint32_t n_tiles, uint32_t max_tracked);
nm_err_t nm_meter_init(nm_meter_t *m, uint32_t n_robots, uint32_t n_tiles, uint32_t max_tracked,
                       uint8_t *views, uint64_t *arena, size_t arena_bytes);
nm_err_t nm_meter_read(nm_meter_t *m, uint32_t robot, int64_t t_us, int after,
                       const uint32_t *tiles, size_t n_given, const char *views);
nm_err_t nm_meter_tracked(const nm_meter_t *m, int64_t *keys, int32_t *slots, int64_t *origin,
                          int64_t *tile, int64_t *t0_us);
nm_err_t nm_meter_reach_rows(const nm_meter_t *m, const int32_t *slots, size_t n,
                             int64_t *out);
"""


def make_builder(absolute: bool) -> FFI:
    """Return the FFI builder; setuptools wants repo-relative sources, compile() absolute ones."""

    def name(*parts: str) -> str:
        path = os.path.join(HERE, *parts)
        return path if absolute else os.path.relpath(path, ROOT).replace(os.sep, "/")

    builder = FFI()
    builder.cdef(CDEF)
    builder.set_source(
        "netsim._meter",
        '#include "nm_meter.h"\n',
        sources=[name("nm_meter.c")],
        include_dirs=[name()],
        # Integer code only; -Werror as the firmware core (the build fails on a warning).
        extra_compile_args=["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror"],
        # The stable ABI only: one abi3 wheel serves CPython 3.11 and later (setup.py).
        py_limited_api=True,
    )
    return builder


# setup.py runs from the repo root, where the relative names resolve.
ffibuilder = make_builder(absolute=False)

if __name__ == "__main__":
    # In-place build for a checkout without `pip install -e .`, under the name pip gives it.
    tmp = os.path.join(ROOT, "build", "cffi-meter")
    out = make_builder(absolute=True).compile(tmpdir=tmp, verbose=False)
    target = os.path.join(ROOT, "netsim", "_meter.abi3.so")
    for old in os.listdir(os.path.join(ROOT, "netsim")):
        if old.startswith("_meter.") and old.endswith(".so"):
            os.remove(os.path.join(ROOT, "netsim", old))
    os.replace(out, target)
    print(target, file=sys.stderr)
