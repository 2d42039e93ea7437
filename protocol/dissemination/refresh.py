"""`refresh`: v1's PDE exactly (the rotating refresh record, then deltas)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from netsim_protocol.dissemination.base import Dissemination, Entry
from netsim_protocol.grid import Grid
from netsim_protocol.pde import PacketBuilder
from netsim_protocol.records import TileRecord

if TYPE_CHECKING:
    from netsim_protocol.node import NodeConfig


class RefreshPolicy(Dissemination):
    """v1's PDE: pde.PacketBuilder's selection."""

    name = "refresh"

    def __init__(self, config: NodeConfig, grid: Grid) -> None:
        super().__init__(config, grid)
        self.builder = PacketBuilder(config.robot_id, config.budget_bytes,
                                     config.refresh_every_ticks)

    def select(self, grid: Grid, tick_index: int) -> tuple[list[TileRecord], list[Entry]]:
        """Return the refresh record (on its ticks), then the deltas that fit."""
        return self.builder.select(grid, tick_index), []

    def on_entries(self, grid: Grid, entries: Sequence[Entry], sender_id: int = 0) -> None:
        """Count a peer's digest entries and ignore them."""
        # A digest from a peer running another policy: this policy does not answer digests.
        self.entries_received += len(entries)
