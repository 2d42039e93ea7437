"""`paper`: deltas only; a missed delta is repaired only by a later change of the same block."""

from __future__ import annotations

from collections.abc import Sequence

from netsim_protocol._generated import PACKET_OVERHEAD_BYTES
from netsim_protocol.dissemination.base import Dissemination, Entry
from netsim_protocol.grid import Grid
from netsim_protocol.pde import pack_deltas
from netsim_protocol.records import TileRecord


class PaperPolicy(Dissemination):
    """Deltas only."""

    name = "paper"

    def select(self, grid: Grid, tick_index: int) -> tuple[list[TileRecord], list[Entry]]:
        """Return the deltas that fit."""
        records: list[TileRecord] = []
        pack_deltas(grid, records, self.budget_bytes - PACKET_OVERHEAD_BYTES)
        return records, []

    def on_entries(self, grid: Grid, entries: Sequence[Entry], sender_id: int = 0) -> None:
        """Count a peer's digest entries and ignore them."""
        # A digest from a peer running another policy: this policy does not answer digests.
        self.entries_received += len(entries)
