"""SCC: the join-semilattice of maps, applying records, and the naive mean baseline.

The state of a map is (R, cells): R the grow-only set of refined tiles, and per tile either
64 coarse cells or, for the `refine_slots` smallest ids of R (the stored set), 256 fine
cells. Lifting a coarse tile to fine with `up` puts every state in one space; then
  a <= b  iff  R_a is a subset of R_b and lift_a(t) <= lift_b(t) cell- and nibble-wise for
every tile t, and the join is R_a | R_b with, per tile, lift_a | lift_b (nibble max), stored
fine if t is in the stored set of the union, else as down() of that, which equals the
nibble max of the two coarse views. docs/protocol-lattice.md has the proofs.

Merge rules for the CLI and the baselines act on one 64-cell block:
`merge(local: bytes, remote: bytes) -> bytes`, both 64 bytes, cell i = y*8 + x. A record that
covers only some cells is offered as `remote` with the uncovered cells equal to `local`, so a
rule only has to be sensible on equal cells (scc and mean both return them unchanged).
"""

from __future__ import annotations

from collections.abc import Callable

from netsim_protocol._generated import BLOCK_CELLS
from netsim_protocol.cells import (
    COARSE_OF_FINE,
    FINE_OF_COARSE,
    FULL_MASK,
    JOIN,
    block_int,
    cells_rank,
    nibble_planes,
    set_bits,
    swar_rise,
    up,
)
from netsim_protocol.errors import LocalProtocolError
from netsim_protocol.grid import Grid
from netsim_protocol.records import TileRecord

MergeRule = Callable[[bytes, bytes], bytes]


def cell_join(a: int, b: int) -> int:
    """Nibble-wise max of two cell bytes."""
    return JOIN[a << 8 | b]


def block_join(local: bytes, remote: bytes) -> bytes:
    """Merge two 64-cell blocks the SCC way: the cell-wise join."""
    _check_blocks(local, remote)
    return bytes(JOIN[a << 8 | b] for a, b in zip(local, remote, strict=True))


def _mean_cell(a: int, b: int) -> int:
    return (((a >> 4) + (b >> 4)) >> 1) << 4 | (((a & 15) + (b & 15)) >> 1)


_MEAN = bytes(_mean_cell(a, b) for a in range(256) for b in range(256))


def block_mean(local: bytes, remote: bytes) -> bytes:
    """Merge two blocks by naive mean consensus: per cell, each nibble (a + b) // 2.

    Deliberately neither better nor worse than the textbook rule: it is commutative and
    idempotent but not associative, and it lowers counters, so replicas keep chattering.
    """
    _check_blocks(local, remote)
    return bytes(_MEAN[a << 8 | b] for a, b in zip(local, remote, strict=True))


def _check_blocks(local: bytes, remote: bytes) -> None:
    if len(local) != BLOCK_CELLS or len(remote) != BLOCK_CELLS:
        raise LocalProtocolError(
            f"merge blocks must be {BLOCK_CELLS} bytes each, got {len(local)} and {len(remote)}")


MERGES: dict[str, MergeRule] = {"scc": block_join, "mean": block_mean}
"""Merge-rule registry: name -> merge(local: bytes, remote: bytes) -> bytes on 64-cell blocks."""


def get_merge(name: str) -> MergeRule:
    """Return the merge rule named `name`; raise LocalProtocolError naming the choices."""
    if name not in MERGES:
        raise LocalProtocolError(f"merge must be one of {sorted(MERGES)}, got {name!r}")
    return MERGES[name]


# ---- order and join on whole maps ------------------------------------------------------------
def _same_shape(a: Grid, b: Grid) -> None:
    if (a.tiles_x, a.tiles_y, a.refine_slots) != (b.tiles_x, b.tiles_y, b.refine_slots):
        raise LocalProtocolError(
            f"grids differ in shape: {a.tiles_x}x{a.tiles_y}/{a.refine_slots} slots vs "
            f"{b.tiles_x}x{b.tiles_y}/{b.refine_slots}")


def leq(a: Grid, b: Grid) -> bool:
    """Decide the partial order a <= b directly (not via join)."""
    _same_shape(a, b)
    if not set(a.refined) <= set(b.refined):
        return False
    for t in range(a.n_tiles):
        if not (a.stored[t] or b.stored[t]):
            pa = bytes(a.coarse[t * 64:t * 64 + 64])
            pb = bytes(b.coarse[t * 64:t * 64 + 64])
        else:
            pa, pb = a.lifted(t), b.lifted(t)
        for x, y in zip(pa, pb, strict=True):
            if (x >> 4) > (y >> 4) or (x & 15) > (y & 15):
                return False
    return True


def join_states(a: Grid, b: Grid) -> Grid:
    """Return the least upper bound of two same-shape maps (a new grid, no pending masks)."""
    _same_shape(a, b)
    refined = sorted(set(a.refined) | set(b.refined))
    # down(lift_a | lift_b) == coarse_a | coarse_b, because down preserves joins.
    coarse = bytes(JOIN[x << 8 | y] for x, y in zip(a.coarse, b.coarse, strict=True))
    fine = {}
    for t in refined[:a.refine_slots]:
        la, lb = a.lifted(t), b.lifted(t)
        fine[t] = bytes(JOIN[x << 8 | y] for x, y in zip(la, lb, strict=True))
    return Grid.from_state(a.tiles_x, a.tiles_y, a.refine_slots, refined, coarse, fine)


def rank(grid: Grid, t: int) -> int:
    """Tile t's version: its rank, from the grid's cache."""
    return grid.rank(t)


# ---- records -------------------------------------------------------------------------------
# What a record joins into a tile, in each representation, is worked out once per record: a
# decoded record is immutable and shared by every receiver of the frame (the codec memoises
# decode), so receivers after the first reuse it. The memo is keyed by the record's identity
# and holds the record, so no other object can take that id while the entry lives; it starts
# afresh when full. It is invisible except in speed.
_MEMO_RECORDS = 4096


class _Planes:
    """What one record joins into a coarse tile and into a stored tile, each filled on need."""

    __slots__ = ("record", "coarse", "fine")

    def __init__(self, record: TileRecord) -> None:
        self.record = record  # held so that its id is not reused while this entry lives
        self.coarse: tuple[int, int] | None = None
        self.fine: tuple[tuple[int, int, int], ...] | None = None


_memo: dict[int, _Planes] = {}  # id(record) -> its planes


def _memo_entry(record: TileRecord) -> _Planes:
    if len(_memo) >= _MEMO_RECORDS:
        _memo.clear()
    entry = _memo[id(record)] = _Planes(record)
    return entry


def _block_of(record: TileRecord) -> bytearray:
    # Uncovered cells are bottom (0x00), the identity of the join, so a partial record acts
    # as the whole block with zeros where it carries nothing.
    cells = record.cells
    if record.mask == FULL_MASK:
        return bytearray(cells)
    block = bytearray(BLOCK_CELLS)
    for k, i in enumerate(set_bits(record.mask)):
        block[i] = cells[k]
    return block


def _coarse_planes(record: TileRecord, entry: _Planes) -> tuple[int, int]:
    """Return (and memoise) what the record joins into a coarse tile, as nibble planes."""
    block = _block_of(record)
    if record.fine:
        # down() of the quadrant: each carried fine cell joins the coarse cell above it.
        base = record.quadrant * 64
        coarse = bytearray(BLOCK_CELLS)
        for j, c in enumerate(block):
            if c:
                i = COARSE_OF_FINE[base + j]
                coarse[i] = JOIN[coarse[i] << 8 | c]
        block = coarse
    planes = nibble_planes(block_int(block))
    entry.coarse = planes
    return planes


def _fine_quadrants(record: TileRecord, entry: _Planes) -> tuple[tuple[int, int, int], ...]:
    """Return (and memoise) what the record joins into a stored tile.

    (quadrant, low nibble plane, high nibble plane) per quadrant it can raise, ascending.
    """
    block = _block_of(record)
    if record.fine:
        pairs: tuple[tuple[int, int], ...] = ((record.quadrant, block_int(block)),)
    else:
        # up() of the block; quadrants it leaves at bottom cannot change anything.
        fine = up(block)
        quads = ((q, block_int(fine[q * 64:q * 64 + 64])) for q in range(4))
        pairs = tuple((q, x) for q, x in quads if x)
    out = tuple((q, *nibble_planes(x)) for q, x in pairs)
    entry.fine = out
    return out


def apply_record(grid: Grid, record: TileRecord, merge: MergeRule | None = None) -> bool:
    """Merge one record into the grid; return True if the state changed.

    With the default SCC rule this joins the record's state element into the grid (an
    inflation): a `refined` record first adds the tile to R (so a tile that becomes stored
    starts from up() of its coarse cells *before* the record), then the cells are joined
    into the tile's current representation. Changed cells set change-mask bits. `merge`
    selects another block rule (see the module docstring); structure handling is the same.

    Raises:
        LocalProtocolError: the record's tile id is outside the grid.
    """
    t = record.tile_id
    if not 0 <= t < grid.n_tiles:
        raise LocalProtocolError(f"record tile_id must be in 0..{grid.n_tiles - 1}, got {t}")
    changed = False
    if record.refined and not grid.in_r[t]:
        grid.refine(t)
        changed = True
    if merge is not None and merge is not block_join:
        return _apply_with_rule(grid, record, merge) or changed
    try:  # the per-delivery hot path: one dict lookup, a miss once per record
        entry = _memo[id(record)]
    except KeyError:
        entry = _memo_entry(record)
    # The join is decided here and only a rise is handed to the grid to store: most received
    # records are already below the map (duplicates, refreshes) and change nothing.
    if grid.stored[t]:
        quads = entry.fine
        if quads is None:
            quads = _fine_quadrants(record, entry)
        fine = grid.fine[t]
        rises = []
        for q, rlo, rhi in quads:
            local = int.from_bytes(fine[q * 64:q * 64 + 64], "little")
            joined = swar_rise(local, rlo, rhi)
            if joined is not None:
                rises.append((q, local, joined))
        if not rises:
            return changed
        grid.store_quadrants(t, rises)
        return True
    planes = entry.coarse
    if planes is None:
        planes = _coarse_planes(record, entry)
    o = t * 64
    local = int.from_bytes(grid.coarse[o:o + 64], "little")
    rlo, rhi = planes
    joined = swar_rise(local, rlo, rhi)
    if joined is None:
        return changed
    grid.store_block(t, local, joined)
    return True


def _apply_with_rule(grid: Grid, record: TileRecord, merge: MergeRule) -> bool:
    """Apply a record with a user block rule: remote = local with the covered cells replaced."""
    t = record.tile_id
    bits = set_bits(record.mask)
    cells = record.cells
    changed = False
    if grid.stored[t]:
        # Target blocks are fine quadrants; a coarse record covers four fine cells per cell.
        remote: dict[int, dict[int, int]] = {}
        if record.fine:
            remote[record.quadrant] = {j: cells[k] for k, j in enumerate(bits)}
        else:
            for k, i in enumerate(bits):
                for f in FINE_OF_COARSE[i]:
                    remote.setdefault(f >> 6, {})[f & 63] = cells[k]
        fine = grid.fine[t]
        for q in sorted(remote):
            local = bytes(fine[q * 64:q * 64 + 64])
            merged = _merge_block(merge, local, remote[q])
            for j in range(BLOCK_CELLS):
                if merged[j] != local[j]:
                    grid.set_fine(t, q * 64 + j, merged[j])
                    changed = True
    else:
        over: dict[int, int] = {}
        if record.fine:
            # down() of the covered fine cells: a coarse cell takes the join of those it got.
            for k, j in enumerate(bits):
                i = COARSE_OF_FINE[record.quadrant * 64 + j]
                over[i] = JOIN[over.get(i, 0) << 8 | cells[k]]
        else:
            over = {i: cells[k] for k, i in enumerate(bits)}
        local = bytes(grid.coarse[t * 64:t * 64 + 64])
        merged = _merge_block(merge, local, over)
        for i in range(BLOCK_CELLS):
            if merged[i] != local[i]:
                grid.set_coarse(t, i, merged[i])
                changed = True
    return changed


def _merge_block(merge: MergeRule, local: bytes, over: dict[int, int]) -> bytes:
    remote = bytearray(local)
    for i, v in over.items():
        remote[i] = v
    merged = merge(local, bytes(remote))
    if not isinstance(merged, (bytes, bytearray)) or len(merged) != BLOCK_CELLS:
        raise LocalProtocolError(
            f"merge rule {getattr(merge, '__name__', merge)!r} must return {BLOCK_CELLS} bytes")
    return bytes(merged)


def state_record_elements(grid: Grid) -> list[TileRecord]:
    """Every non-bottom block of the grid as a full record (the whole state as records)."""
    out = []
    for t in grid.nonbottom_tiles():
        for key in grid.block_keys(t):
            out.append(block_record(grid, key, FULL_MASK))
    return out


def block_record(grid: Grid, key: int, mask: int) -> TileRecord:
    """Return the record of block `key` carrying the cells of `mask`, version = rank."""
    t, q = key >> 2, key & 3
    fine = bool(grid.stored[t])
    block = grid.block(key)
    if mask == FULL_MASK:
        cells = block
    else:
        cells = bytes(block[i] for i in set_bits(mask))
    return TileRecord(t, grid.ranks[t], fine, q if fine else 0, bool(grid.in_r[t]), mask, cells)


__all__ = [
    "MERGES", "MergeRule", "apply_record", "block_join", "block_mean",
    "block_record", "cell_join", "get_merge", "join_states", "leq", "rank",
    "state_record_elements", "tile_merge_cases",
]


# ---- shared test vectors -------------------------------------------------------------------
def _state_json(g: Grid) -> dict[str, object]:
    cells = {}
    for t in range(g.n_tiles):
        data = bytes(g.fine[t]) if g.stored[t] else bytes(g.coarse[t * 64:t * 64 + 64])
        if any(data):
            cells[str(t)] = data.hex()
    return {"refined": list(g.refined), "cells": cells}


def _record_json(r: TileRecord) -> dict[str, object]:
    return {"tile_id": r.tile_id, "version": r.version, "fine": r.fine, "quadrant": r.quadrant,
            "refined": r.refined, "mask": f"{r.mask:016x}", "cells": r.cells.hex()}


def tile_merge_cases() -> list[dict[str, object]]:
    """Return tile-level merge vectors (kind "tile"): a state, records, the state after.

    For `protocol/vectors/merge_cases.json` (refinement, eviction, coarse into fine and fine
    into coarse). A state is {"refined": R ascending, "cells": {tile id: hex}} where the hex
    is 256 fine cells (quadrant-major) for a stored tile, else 64 coarse cells; absent tiles
    are bottom. Records use the valid_packets.json record format, applied in order.
    """
    full = FULL_MASK
    ramp = bytes((i * 0x11) & 0xFF for i in range(64))
    cases: list[tuple[str, int, int, Grid, list[TileRecord]]] = []

    def rec(t: int, cells: bytes, mask: int = full, fine: bool = False, q: int = 0,
            refined: bool = False) -> TileRecord:
        carried = bytes(cells[i] for i in set_bits(mask))
        version = cells_rank(carried) + (1 if refined else 0)
        return TileRecord(t, min(version, 7681), fine, q, refined, mask, carried)

    stored = Grid.from_cells(2, 1, 1, [0], {0: bytes(up(bytes([0x01]) * 64))})
    cases.append(("coarse_record_into_stored_tile", 2, 1, stored,
                  [rec(0, bytes([0x20]) * 64, mask=0xFF)]))
    r0 = Grid.from_cells(2, 1, 1, [0], {1: bytes([0x01]) * 64})
    cases.append(("fine_record_into_refined_unstored_tile", 2, 1, r0,
                  [rec(1, ramp, mask=0x8000_0000_0000_0001, fine=True, q=3, refined=True)]))
    plain = Grid.from_cells(2, 1, 1, [], {0: bytes([0x01]) * 64})
    cases.append(("fine_record_makes_tile_stored_from_coarse_before", 2, 1, plain,
                  [rec(0, bytes([0x20]) * 64, mask=1, fine=True, refined=True)]))
    one = Grid.from_cells(2, 1, 1, [1], {1: bytes(range(256))})
    cases.append(("refining_a_smaller_id_evicts", 2, 1, one,
                  [rec(0, ramp, refined=True)]))
    cases.append(("refined_bit_on_bottom_cells_grows_r", 2, 1, Grid(2, 1, 1),
                  [rec(1, bytes(64), mask=0b11, refined=True)]))
    eq = Grid.from_cells(2, 1, 2, [], {0: bytes([0x10] * 32 + [0x01] * 32)})
    cases.append(("equal_rank_different_content_then_refine", 2, 1, eq,
                  [rec(0, bytes([0x01] * 32 + [0x10] * 32)),
                   rec(0, bytes([0x30]) * 64, mask=0xF0, fine=True, q=2, refined=True)]))
    out = []
    for name, tx, ty, a, recs in cases:
        g = a.copy()
        for r in recs:
            apply_record(g, r)
        out.append({"kind": "tile", "name": name, "tiles_x": tx, "tiles_y": ty,
                    "refine_slots": a.refine_slots, "a": _state_json(a),
                    "records": [_record_json(r) for r in recs], "join": _state_json(g)})
    return out
