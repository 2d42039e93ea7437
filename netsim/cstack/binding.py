"""The one door to the compiled C firmware (the cffi module `netsim._firmware`).

Every C adapter in `netsim.cstack` and `netsim.agents.firmware` takes `ffi`, `lib` and
`need_lib` from here, so a checkout without a build still imports them and fails only when
the C stack is actually used, with one message saying how to build it.
"""

from __future__ import annotations

from typing import Any

from netsim_protocol.errors import LocalProtocolError

try:  # the compiled binding is optional: a checkout without a build still imports this
    from netsim._firmware import ffi, lib
except ImportError:  # pragma: no cover - exercised only without a build
    ffi = None
    lib = None
else:
    # The CRC-32's slicing-by-8 tables, once, before any call (decision 1010): every CRC is
    # the same with or without them, only faster.
    lib.ns_crc32_tables_init()


def available() -> bool:
    """Return True when the compiled firmware binding can be imported."""
    return lib is not None


def need_lib() -> Any:
    """Return the binding's `lib`, or raise LocalProtocolError saying how to build it."""
    if lib is None:
        raise LocalProtocolError(
            "the firmware binding netsim._firmware is not built: run `pip install -e .` or "
            "`python firmware/binding/build_ffi.py`")
    return lib
