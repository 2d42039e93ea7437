"""The engine's tests that name `both_media` run once on each medium (decision 0990)."""

import pytest

from netsim.engine import medium as medium_mod


@pytest.fixture(params=["compiled", "python"])
def both_media(request, monkeypatch):
    """Run the test on the compiled medium (the default when built), then on the reference."""
    if request.param == "compiled":
        if medium_mod._medium_lib is None:
            pytest.fail("the compiled medium netsim._medium is not built (pip install -e .)")
    else:
        # `Medium(...)` with compiled=None makes the reference when the module is missing.
        monkeypatch.setattr(medium_mod, "_medium_lib", None)
    return request.param
