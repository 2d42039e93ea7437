"""Build hook for the firmware binding; all other metadata lives in pyproject.toml.

`cffi_modules` has no pyproject.toml spelling, so it stays here: `pip install -e .` compiles
the C firmware core into `netsim._firmware` (see firmware/binding/build_ffi.py).
"""

from setuptools import setup

setup(cffi_modules=["firmware/binding/build_ffi.py:ffibuilder"])
