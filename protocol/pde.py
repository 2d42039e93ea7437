"""PDE: which blocks go into this tick's packet, in which encoding, in what order.

Implements docs/design-brief.md "PDE (exact)". Per tick exactly one packet is built:
1. on ticks with tick_index % refresh_every_ticks == 0, first one refresh record: the next
   block, in cyclic (tile_id, quadrant) order after the last one refreshed, of a tile with
   rank > 0, carrying all 64 cells (FULL or MAJ); its change mask is cleared, since the
   record carries every cell;
2. then the dirty blocks, oldest first (dirty_since, tile_id, quadrant), each as the smaller
   of RLE over its changed cells and the full block (tie: full), while they fit the budget;
   packing stops at the first record that does not fit;
3. version = the tile's rank when packed; seq counts packets mod 2^16 from 0.
"""

from __future__ import annotations

from itertools import groupby

from netsim_protocol._generated import (
    BLOCK_MASK_BYTES,
    LIMITS_BUDGET_DEFAULT_BYTES,
    LIMITS_BUDGET_MIN_BYTES,
    LIMITS_MAX_FRAME_BYTES,
    LIMITS_MAX_RECORDS,
    LIMITS_REFRESH_EVERY_TICKS,
    PACKET_OVERHEAD_BYTES,
    RECORD_HEADER_BYTES,
    SENDER_ID_MAX,
)
from netsim_protocol.cells import FULL_MASK
from netsim_protocol.errors import LocalProtocolError
from netsim_protocol.grid import Grid
from netsim_protocol.lattice import block_record
from netsim_protocol.records import Packet, Pose, TileRecord, run_count

# The smallest a full-block record can be: MAJ with no exceptions. An RLE record smaller than
# this wins without looking at the block's values.
MIN_FULL_RECORD_BYTES = RECORD_HEADER_BYTES + 1 + BLOCK_MASK_BYTES


def rle_record_bytes(mask: int) -> int:
    """Wire bytes of an RLE record over the cells of `mask` (not the full mask)."""
    return RECORD_HEADER_BYTES + 1 + 2 * run_count(mask) + mask.bit_count()


def _since(item: tuple[int, int]) -> int:
    return item[1]


def dirty_order(grid: Grid) -> list[int]:
    """Dirty block keys oldest first: by dirty_since, then tile_id, then quadrant."""
    # dirty_since is kept in insertion order, which is non-decreasing tick order; only ties
    # within one tick need sorting.
    out: list[int] = []
    for _, keys in groupby(grid.dirty_since.items(), key=_since):
        out.extend(sorted(k for k, _ in keys))
    return out


def delta_record(grid: Grid, key: int) -> TileRecord:
    """Return dirty block `key`'s record: RLE over its changed cells, or the full block."""
    mask = grid.masks[key]
    if mask != FULL_MASK:
        rle = rle_record_bytes(mask)
        if rle < MIN_FULL_RECORD_BYTES:
            return block_record(grid, key, mask)
        full = block_record(grid, key, FULL_MASK)
        if rle < full._wire_size:
            return block_record(grid, key, mask)
        return full
    return block_record(grid, key, FULL_MASK)


def pack_deltas(grid: Grid, records: list[TileRecord], left: int) -> int:
    """Append the dirty blocks' delta records, oldest first, while they fit; return `left`.

    The step every dissemination policy shares (design brief "PDE (exact)" step 2): packing
    stops at the first record that does not fit `left` bytes or the record limit; the masks of
    the blocks packed are cleared.
    """
    if not grid.masks:
        return left
    # Walk the dirty blocks in order one tick-group at a time (the backlog can be long and
    # only a few records fit); masks are cleared after the walk, because clearing edits the
    # dict being walked.
    packed: list[int] = []
    full = False
    for _, group in groupby(grid.dirty_since.items(), key=_since):
        for key in sorted(k for k, _ in group):
            rec = delta_record(grid, key)
            if rec._wire_size > left or len(records) >= LIMITS_MAX_RECORDS:
                full = True
                break
            records.append(rec)
            left -= rec._wire_size
            packed.append(key)
        if full:
            break
    for key in packed:
        grid.clear_mask(key)
    return left


def next_refresh_key(grid: Grid, after: int) -> int | None:
    """Return the next block key after `after`, cyclically, of a tile with rank > 0, or None."""
    ranks = grid.ranks
    n = grid.n_tiles
    t0 = after >> 2 if after >= 0 else -1
    if t0 >= 0 and ranks[t0] and grid.stored[t0] and (after & 3) < 3:
        return after + 1
    for t in range(t0 + 1, n):
        if ranks[t]:
            return t * 4
    for t in range(0, min(t0, n - 1) + 1):
        if ranks[t]:
            return t * 4
    return None


class PacketBuilder:
    """One robot's PDE state: the refresh pointer and the packet counter.

    Args:
        sender_id: robot id 0..65534.
        budget_bytes: frame budget, budget_min_bytes..max_frame_bytes.
        refresh_every_ticks: a refresh record on every N-th tick, N >= 1.
    """

    __slots__ = ("sender_id", "budget_bytes", "refresh_every_ticks", "refresh_after", "seq")

    def __init__(self, sender_id: int, budget_bytes: int = LIMITS_BUDGET_DEFAULT_BYTES,
                 refresh_every_ticks: int = LIMITS_REFRESH_EVERY_TICKS) -> None:
        if type(sender_id) is not int or not 0 <= sender_id <= SENDER_ID_MAX:
            raise LocalProtocolError(f"sender_id must be an int in 0..{SENDER_ID_MAX}, "
                                     f"got {sender_id!r}")
        if not LIMITS_BUDGET_MIN_BYTES <= budget_bytes <= LIMITS_MAX_FRAME_BYTES:
            raise LocalProtocolError(
                f"budget_bytes must be in {LIMITS_BUDGET_MIN_BYTES}..{LIMITS_MAX_FRAME_BYTES}, "
                f"got {budget_bytes}")
        if refresh_every_ticks < 1:
            raise LocalProtocolError(
                f"refresh_every_ticks must be >= 1, got {refresh_every_ticks}")
        self.sender_id = sender_id
        self.budget_bytes = budget_bytes
        self.refresh_every_ticks = refresh_every_ticks
        self.refresh_after = -1  # block key last refreshed; -1: start at the first block
        self.seq = 0

    def build(self, grid: Grid, tick_index: int, pose: Pose) -> Packet:
        """Select and pack this tick's records; clears the masks of the blocks packed."""
        records = self.select(grid, tick_index)
        packet = Packet(self.sender_id, self.seq, pose, tuple(records))
        self.seq = (self.seq + 1) & 0xFFFF
        return packet

    def select(self, grid: Grid, tick_index: int) -> list[TileRecord]:
        """Return this tick's records (refresh, then deltas); clear the packed blocks' masks."""
        left = self.budget_bytes - PACKET_OVERHEAD_BYTES
        records: list[TileRecord] = []
        if tick_index % self.refresh_every_ticks == 0:
            key = next_refresh_key(grid, self.refresh_after)
            if key is not None:
                # budget_min_bytes guarantees header + CRC + one FULL record fit.
                rec = block_record(grid, key, FULL_MASK)
                records.append(rec)
                left -= rec._wire_size
                grid.clear_mask(key)
                self.refresh_after = key
        pack_deltas(grid, records, left)
        return records
