"""The engine's tests that name `both_media` run once on each medium (decision 0990), and on
the compiled medium once more with the reference DCF (decision 1004)."""

import pytest

from netsim.engine import mac as mac_mod
from netsim.engine import medium as medium_mod


@pytest.fixture(params=["compiled", "compiled-medium-reference-dcf", "python"])
def both_media(request, monkeypatch):
    """Run the test on the compiled medium and DCF (the default when built), on the compiled
    medium with the reference `DcfMac`, then on the reference medium (and `DcfMac`)."""
    if request.param != "python":
        if medium_mod._medium_lib is None:
            pytest.fail("the compiled medium netsim._medium is not built (pip install -e .)")
        if request.param != "compiled":
            # `make_mac(...)` with compiled=None makes the reference when the DCF is missing.
            monkeypatch.setattr(mac_mod, "dcf_compiled_available", lambda: False)
    else:
        # `Medium(...)` with compiled=None makes the reference when the module is missing.
        monkeypatch.setattr(medium_mod, "_medium_lib", None)
    return request.param
