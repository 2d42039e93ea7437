"""What every dissemination policy offers the node."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from netsim_protocol.grid import Grid
from netsim_protocol.records import TileRecord

if TYPE_CHECKING:
    from netsim_protocol.node import NodeConfig

Entry = tuple[int, int, int]
"""A digest entry as the policies see it: (level, index, hash)."""


class Dissemination:
    """Base of the policies: builds one frame's content per tick, hears digest entries.

    Attributes:
        entries_sent: digest entries put into frames.
        entries_received: digest entries received (in frames that were accepted).
        answers_sent: answer records (full blocks sent because a digest asked) put into frames.
    """

    name = ""
    uses_digest = False

    def __init__(self, config: NodeConfig, grid: Grid) -> None:
        self.budget_bytes = config.budget_bytes
        self.entries_sent = 0
        self.entries_received = 0
        self.answers_sent = 0

    def select(self, grid: Grid, tick_index: int) -> tuple[list[TileRecord], list[Entry]]:
        """Return this tick's records and digest entries; clear the masks of the blocks packed."""
        raise NotImplementedError

    def on_records(self, tiles: Sequence[int]) -> None:
        """Note tiles whose records were merged by a rule that may lower counters."""

    def on_merged(self, grid: Grid, records: Sequence[TileRecord]) -> None:
        """Note a frame's records after they are merged with the SCC join (decision 1018)."""

    def on_frame(self, sender_id: int) -> None:
        """Note an accepted frame from sender_id, after its records are merged (0947)."""

    def on_entries(self, grid: Grid, entries: Sequence[Entry], sender_id: int = 0) -> None:
        """React to a frame's digest entries from sender_id, after its records are merged."""
        if entries:
            raise NotImplementedError(f"policy {self.name!r} does not take digest entries")
