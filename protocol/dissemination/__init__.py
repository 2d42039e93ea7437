"""Dissemination policies: what goes into a tick's frame besides the pose beacon.

A policy turns the map into the records (and digest entries) of one frame per tick, and
reacts to the digest entries it receives. The delta packing every policy shares is
`netsim_protocol.pde`. Adding a policy is one module here and one entry in DISSEMINATIONS.

- `paper`: the deltas only (the design brief's PDE without its refresh).
- `refresh`: v1's behaviour, the rotating refresh record every refresh_every_ticks, then deltas.
- `digest`: decision 0810, hash-tree digests on a Trickle timer, answers, then deltas.
"""

from __future__ import annotations

from netsim_protocol.dissemination.base import Dissemination, Entry
from netsim_protocol.dissemination.digest import DigestPolicy
from netsim_protocol.dissemination.paper import PaperPolicy
from netsim_protocol.dissemination.refresh import RefreshPolicy

DISSEMINATIONS: dict[str, type[Dissemination]] = {
    "paper": PaperPolicy,
    "refresh": RefreshPolicy,
    "digest": DigestPolicy,
}
"""Policy registry: name -> class constructed as cls(config: NodeConfig, grid: Grid)."""

__all__ = ["DISSEMINATIONS", "DigestPolicy", "Dissemination", "Entry", "PaperPolicy",
           "RefreshPolicy"]
