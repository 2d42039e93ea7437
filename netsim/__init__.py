"""The netsim discrete-event engine: robot tasks, the radio medium, the world and metrics."""

from __future__ import annotations

from importlib import metadata

try:
    #: The installed distribution's version (pyproject.toml's [project] version), recorded in
    #: every output beside the stack that produced it (decision 0800).
    __version__ = metadata.version("netsim")
except metadata.PackageNotFoundError:  # a bare checkout on sys.path, never pip-installed
    __version__ = "0+unknown"


def provenance(stack: str | None) -> dict[str, str | None]:
    """Return the keys every output carries: `netsim_version` and `stack`.

    Args:
        stack: "python" or "firmware", the protocol implementation that produced the output;
            None for outputs no protocol stack took part in (the channel-only experiment).
    """
    return {"netsim_version": __version__, "stack": stack}
