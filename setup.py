"""Build hook for the firmware binding; all other metadata lives in pyproject.toml.

`cffi_modules` has no pyproject.toml spelling, so it stays here: `pip install -e .` compiles
the C firmware core into `netsim._firmware` (see firmware/binding/build_ffi.py), the update
meter's per-read work into `netsim._meter` (netsim/metrics/cmeter/build_ffi.py, decision 0966),
the world's ray casts into `netsim._world` (netsim/world/cworld/build_ffi.py, decision 0995)
and the radio medium's per-frame work into `netsim._medium` (netsim/engine/cmedium/build_ffi.py,
decision 0990).

The extension uses only the stable ABI (build_ffi.py: `py_limited_api=True`), so the wheel is
tagged `cp311-abi3-<platform>`: one wheel for CPython 3.11 and every later 3.x (decision 0800).
"""

from setuptools import setup

setup(
    cffi_modules=["firmware/binding/build_ffi.py:ffibuilder",
                  "netsim/metrics/cmeter/build_ffi.py:ffibuilder",
                  "netsim/world/cworld/build_ffi.py:ffibuilder",
                  "netsim/engine/cmedium/build_ffi.py:ffibuilder"],
    options={"bdist_wheel": {"py_limited_api": "cp311"}},
)
