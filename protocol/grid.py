"""The tiled occupancy map a robot holds: coarse cells, refined tiles, change masks and ranks.

`Grid` is the only writer of map state: every write goes through its methods, so the sums,
ranks, change masks and the coarse view of stored tiles stay true. The one exception is
`atop.raycast`, which carves coarse cells of unstored tiles in place (its hot path) and then
hands each tile's changed cells to `settle_coarse` once. The cell algebra (join, up/down,
the SWAR join) is `netsim_protocol.cells`; the laws on whole maps are `netsim_protocol.lattice`.

Layout (chosen for speed in pure Python and for records that are plain slices):
- `coarse` is one bytearray, tile-major: tile t's 64 cells are `coarse[t*64 : t*64+64]`, cell
  index `y*8 + x` inside the tile. For a tile stored fine it holds the coarse view `down(fine)`,
  kept in step with every fine write, so `classify()` never looks at the fine store.
- `fine[t]` (only for tiles in the stored set) is a bytearray of 256 fine cells, quadrant-major:
  quadrant q = qy*2 + qx occupies `[q*64 : q*64+64]`, index `y*8 + x` inside the quadrant.
  A quadrant is therefore exactly the 64-cell body of a fine record.
- A block key is `tile_id * 4 + quadrant` (quadrant 0 for a coarse tile), so sorting keys is
  the brief's (tile_id, quadrant) order.

The lattice state is (R, coarse cells of the tiles not stored, fine cells of the stored ones);
masks, `dirty_since` and `tick` are bookkeeping for PDE and not part of it.
"""

from __future__ import annotations

import bisect
from collections.abc import Iterator, Mapping, Sequence

import numpy as np
from netsim_protocol._generated import (
    ATOP_REFINE_SLOTS,
    BLOCK_CELLS,
    FINE_TILE_CELLS,
    GEOMETRY_CELL_SIZE_M,
    GEOMETRY_FINE_FACTOR,
    GEOMETRY_MAX_TILES,
    GEOMETRY_TILE_SIDE_CELLS,
    QUADRANTS,
    VERSION_REFINE_RANK_BONUS,
)
from netsim_protocol.cells import (
    CLASS_BYTES,
    COARSE_OF_FINE,
    FINE_OF_COARSE,
    FULL_MASK,
    JOIN,
    RANK_OF_CELL,
    VALUE_LUT,
    cells_rank,
    changed_bits,
    down,
    down_cell,
    swar_join,
    up,
)
from netsim_protocol.errors import LocalProtocolError

SIDE = GEOMETRY_TILE_SIDE_CELLS
FINE_CELL_SIZE_M = GEOMETRY_CELL_SIZE_M / GEOMETRY_FINE_FACTOR


class Grid:
    """A robot's map: `tiles_x * tiles_y` tiles of 8 x 8 coarse cells, some refined 2x.

    Args:
        tiles_x: tiles along x, >= 1.
        tiles_y: tiles along y, >= 1; tiles_x * tiles_y <= 65535 (tile ids are u16).
        refine_slots: how many refined tiles are stored fine (the smallest ids of R), >= 0.

    Raises:
        LocalProtocolError: a size out of range, naming the argument.
    """

    __slots__ = (
        "tiles_x", "tiles_y", "n_tiles", "refine_slots", "width_cells", "height_cells",
        "coarse", "fine", "csum", "fsum", "ranks", "in_r", "stored", "refined",
        "masks", "dirty_since", "tick", "changed", "marked_tiles", "rank_writes",
    )

    def __init__(self, tiles_x: int, tiles_y: int, refine_slots: int = ATOP_REFINE_SLOTS):
        for name, value in (("tiles_x", tiles_x), ("tiles_y", tiles_y)):
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise LocalProtocolError(f"{name} must be an int >= 1, got {value!r}")
        if tiles_x * tiles_y > GEOMETRY_MAX_TILES:
            raise LocalProtocolError(
                f"tiles_x * tiles_y must be <= {GEOMETRY_MAX_TILES} (u16 tile ids), "
                f"got {tiles_x} * {tiles_y} = {tiles_x * tiles_y}")
        if (not isinstance(refine_slots, int) or isinstance(refine_slots, bool)
                or not 0 <= refine_slots <= GEOMETRY_MAX_TILES):
            raise LocalProtocolError(
                f"refine_slots must be an int in 0..{GEOMETRY_MAX_TILES}, got {refine_slots!r}")
        self.tiles_x = tiles_x
        self.tiles_y = tiles_y
        self.n_tiles = tiles_x * tiles_y
        self.refine_slots = refine_slots
        self.width_cells = tiles_x * SIDE
        self.height_cells = tiles_y * SIDE
        self.coarse = bytearray(self.n_tiles * 64)
        self.fine: dict[int, bytearray] = {}
        # Sums of occ + free: csum over the coarse view, fsum over the fine store.
        self.csum = [0] * self.n_tiles
        self.fsum: dict[int, int] = {}
        self.ranks = [0] * self.n_tiles
        self.in_r = bytearray(self.n_tiles)
        self.stored = bytearray(self.n_tiles)
        self.refined: list[int] = []  # R, ascending
        self.masks: dict[int, int] = {}
        # Insertion order is dirty_since order: keys are added with the current tick, which
        # never decreases, and removed when their mask is cleared.
        self.dirty_since: dict[int, int] = {}
        self.tick = 0
        # The changed set (decision 0910): tiles whose coarse view rose since the last
        # `take_changed`, added by every write below that changes a coarse byte. Observers
        # (the simulator's meters) read what moved from it; no protocol rule reads it.
        self.changed: set[int] = set()
        # Tiles of the blocks marked since the digest tree last drained this set
        # (`take_marked`): a hint that lets `DigestTree.refresh` look at the few tiles written
        # since its last call instead of every dirty block (decision 0996). Bookkeeping only:
        # the tree still checks the whole grid's ranks afterwards, so a write that bypasses
        # `mark` (or a second tree draining the same grid) costs time, never a wrong hash.
        self.marked_tiles: set[int] = set()
        # Counts the re-rankings (`_rerank`), which every write of ranks, in_r or stored ends
        # with: a digest tree that saw this count at its last refresh knows that nothing it
        # hashes has moved since, without comparing the whole grid (decision 1012).
        self.rank_writes = 0

    # ---- geometry --------------------------------------------------------------------------
    def tile_id(self, tx: int, ty: int) -> int:
        """Row-major tile id of tile column tx, row ty."""
        return ty * self.tiles_x + tx

    def cell_of_m(self, x_m: float, y_m: float) -> tuple[int, int]:
        """Coarse cell (cx, cy) containing the world point (x_m, y_m); may lie off the map."""
        return int(np.floor(x_m / GEOMETRY_CELL_SIZE_M)), int(np.floor(y_m / GEOMETRY_CELL_SIZE_M))

    def fine_of_m(self, x_m: float, y_m: float) -> tuple[int, int]:
        """Fine cell (fx, fy), the unit of `Beam` coordinates, containing (x_m, y_m)."""
        return int(np.floor(x_m / FINE_CELL_SIZE_M)), int(np.floor(y_m / FINE_CELL_SIZE_M))

    def center_m(self, cx: int, cy: int) -> tuple[float, float]:
        """World coordinates of the centre of coarse cell (cx, cy)."""
        return (cx + 0.5) * GEOMETRY_CELL_SIZE_M, (cy + 0.5) * GEOMETRY_CELL_SIZE_M

    def in_map(self, cx: int, cy: int) -> bool:
        """Return True if coarse cell (cx, cy) lies on the map."""
        return 0 <= cx < self.width_cells and 0 <= cy < self.height_cells

    def coarse_cell(self, cx: int, cy: int) -> int:
        """Byte of coarse cell (cx, cy) (the coarse view for stored tiles)."""
        t = (cy >> 3) * self.tiles_x + (cx >> 3)
        return self.coarse[t * 64 + (cy & 7) * 8 + (cx & 7)]

    # ---- views for observers ---------------------------------------------------------------
    def _rows(self, tile_major: bytes | bytearray, dtype: type) -> np.ndarray:
        # Tile-major cells -> [cy, cx]. One tile row is 8 bytes, so the transposition moves
        # uint64 words (tile row r of tile (tx, ty) goes to cell row ty * 8 + r, word tx):
        # the same bytes as transposing int8 cells, in an eighth of the element copies.
        words = np.frombuffer(tile_major, dtype=np.uint64)
        a = words.reshape(self.tiles_y, self.tiles_x, SIDE).transpose(0, 2, 1).copy()
        return a.view(dtype).reshape(self.height_cells, self.width_cells)

    def coarse_array(self) -> np.ndarray:
        """Return the coarse view as a uint8 array indexed [cy, cx] (a copy)."""
        return self._rows(bytes(self.coarse), np.uint8)

    def classify(self) -> np.ndarray:
        """Int8 array [cy, cx]: -1 free, 0 unknown, +1 occupied (occupied wins ties)."""
        # One C-level byte translate, then a single transposing copy (of 8-cell words).
        return self._rows(self.coarse.translate(CLASS_BYTES), np.int8)

    def occupancy_value(self) -> np.ndarray:
        """Int8 array [cy, cx] of occ - free, in -15..15."""
        return VALUE_LUT[self.coarse_array()]

    # ---- lattice state ---------------------------------------------------------------------
    def rank(self, t: int) -> int:
        """Version of tile t: its rank (see docs/design-brief.md), cached."""
        return self.ranks[t]

    def _rerank(self, t: int) -> None:
        self.rank_writes += 1
        if not self.in_r[t]:
            self.ranks[t] = self.csum[t]
        elif self.stored[t]:
            self.ranks[t] = self.fsum[t] + VERSION_REFINE_RANK_BONUS
        else:
            self.ranks[t] = 4 * self.csum[t] + VERSION_REFINE_RANK_BONUS

    def recount(self, t: int) -> None:
        """Recount tile t's sums from its cells and re-rank it (after a wholesale write)."""
        o = t * 64
        self.csum[t] = cells_rank(self.coarse[o:o + 64])
        if self.stored[t]:
            self.fsum[t] = cells_rank(self.fine[t])
        self._rerank(t)

    def rank_from_cells(self, t: int) -> int:
        """Tile t's rank recounted from its cells, leaving this grid alone (to test the cache)."""
        g = self.copy()
        g.recount(t)
        return g.ranks[t]

    def lifted(self, t: int) -> bytes:
        """Tile t as 256 fine cells: the fine store, or up(coarse) for a coarse tile."""
        if self.stored[t]:
            return bytes(self.fine[t])
        return bytes(up(self.coarse[t * 64:t * 64 + 64]))

    def block_keys(self, t: int) -> range:
        """Block keys of tile t: four quadrants when stored fine, else the coarse block."""
        return range(t * 4, t * 4 + (QUADRANTS if self.stored[t] else 1))

    def block(self, key: int) -> bytes:
        """Return the 64 cells of block `key` (tile_id * 4 + quadrant)."""
        t, q = key >> 2, key & 3
        if self.stored[t]:
            return bytes(self.fine[t][q * 64:q * 64 + 64])
        if q:
            raise LocalProtocolError(f"block {key}: tile {t} is coarse, quadrant must be 0")
        return bytes(self.coarse[t * 64:t * 64 + 64])

    def state(self) -> tuple[tuple[int, ...], bytes, tuple[tuple[int, bytes], ...]]:
        """Return the lattice state as a hashable (R, coarse of unstored tiles, fine stores).

        The coarse view of stored tiles is derived (down(fine)), so it is left out.
        """
        coarse = bytearray(self.coarse)
        for t in self.fine:
            coarse[t * 64:t * 64 + 64] = bytes(64)
        return (tuple(self.refined), bytes(coarse),
                tuple((t, bytes(self.fine[t])) for t in sorted(self.fine)))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Grid):
            return NotImplemented
        return ((self.tiles_x, self.tiles_y, self.refine_slots)
                == (other.tiles_x, other.tiles_y, other.refine_slots)
                and self.state() == other.state())

    __hash__ = None  # type: ignore[assignment]  # mutable

    def __repr__(self) -> str:
        return (f"Grid({self.tiles_x}x{self.tiles_y}, slots={self.refine_slots}, "
                f"R={self.refined}, rank_sum={sum(self.ranks)})")  # int sum

    def copy(self) -> Grid:
        """Return a deep copy, bookkeeping (masks, dirty_since, tick) included."""
        g = Grid.__new__(Grid)
        for name in ("tiles_x", "tiles_y", "n_tiles", "refine_slots", "width_cells",
                     "height_cells", "tick"):
            setattr(g, name, getattr(self, name))
        g.coarse = bytearray(self.coarse)
        g.fine = {t: bytearray(f) for t, f in self.fine.items()}
        g.csum = list(self.csum)
        g.fsum = dict(self.fsum)
        g.ranks = list(self.ranks)
        g.in_r = bytearray(self.in_r)
        g.stored = bytearray(self.stored)
        g.refined = list(self.refined)
        g.masks = dict(self.masks)
        g.dirty_since = dict(self.dirty_since)
        g.changed = set(self.changed)
        g.marked_tiles = set(self.marked_tiles)
        g.rank_writes = self.rank_writes
        return g

    def nonbottom_tiles(self) -> Iterator[int]:
        """Tile ids with rank > 0, ascending."""
        return (t for t, r in enumerate(self.ranks) if r)

    # ---- change masks ----------------------------------------------------------------------
    def mark(self, key: int, bits: int) -> None:
        """Set change bits of block `key`; a block going dirty records `tick`."""
        m = self.masks.get(key, 0)
        if not m:
            self.dirty_since[key] = self.tick
        self.masks[key] = m | bits
        self.marked_tiles.add(key >> 2)

    def take_marked(self) -> set[int]:
        """Return and empty the tiles marked since the last take (the digest tree's hint)."""
        out = self.marked_tiles
        self.marked_tiles = set()
        return out

    def clear_mask(self, key: int) -> None:
        """Forget block `key`'s pending changes (it has been packed)."""
        if self.masks.pop(key, 0):
            del self.dirty_since[key]

    def _drop_masks(self, t: int) -> None:
        for key in range(t * 4, t * 4 + 4):
            self.clear_mask(key)

    # ---- cell writes (every write goes through these so sums, masks and views stay true) ----
    def set_coarse(self, t: int, i: int, v: int) -> None:
        """Write coarse cell i of a tile that is NOT stored fine."""
        o = t * 64 + i
        old = self.coarse[o]
        if v != old:
            self.coarse[o] = v
            self.csum[t] += RANK_OF_CELL[v] - RANK_OF_CELL[old]
            self.changed.add(t)
            self._rerank(t)
            self.mark(t * 4, 1 << i)

    def set_fine(self, t: int, f: int, v: int) -> None:
        """Write fine cell at offset f (quadrant-major) of a stored tile; keeps down() true."""
        fine = self.fine[t]
        old = fine[f]
        if v == old:
            return
        fine[f] = v
        self.fsum[t] += RANK_OF_CELL[v] - RANK_OF_CELL[old]
        self.mark(t * 4 + (f >> 6), 1 << (f & 63))
        i = COARSE_OF_FINE[f]
        cv = down_cell(fine, i)
        o = t * 64 + i
        cold = self.coarse[o]
        if cv != cold:
            self.coarse[o] = cv
            self.csum[t] += RANK_OF_CELL[cv] - RANK_OF_CELL[cold]
            self.changed.add(t)
        self._rerank(t)

    def join_coarse_cell(self, t: int, i: int, v: int) -> None:
        """Join byte v into coarse cell i of tile t: the cell, or its four fine cells if stored."""
        if self.stored[t]:
            fine = self.fine[t]
            for f in FINE_OF_COARSE[i]:
                new = JOIN[fine[f] << 8 | v]
                if new != fine[f]:
                    self.set_fine(t, f, new)
        else:
            old = self.coarse[t * 64 + i]
            new = JOIN[old << 8 | v]
            if new != old:
                self.set_coarse(t, i, new)

    def map_fine_of_coarse(self, t: int, i: int, table: bytes, occ_below: int) -> None:
        """Map the four fine cells under coarse cell i of stored tile t through `table`.

        Only cells whose occ is below `occ_below` are mapped (the raycast's protection). The
        four share a quadrant, so the coarse view, sums, rank and mask are settled once.
        """
        fine = self.fine[t]
        bits = 0
        delta = 0
        for f in FINE_OF_COARSE[i]:
            v = fine[f]
            if (v >> 4) < occ_below:
                nv = table[v]
                if nv != v:
                    fine[f] = nv
                    bits |= 1 << (f & 63)
                    delta += RANK_OF_CELL[nv] - RANK_OF_CELL[v]
        if bits:
            o = t * 64 + i
            cv = down_cell(fine, i)
            if cv != self.coarse[o]:
                self.changed.add(t)
            self.csum[t] += RANK_OF_CELL[cv] - RANK_OF_CELL[self.coarse[o]]
            self.coarse[o] = cv
            self.fsum[t] += delta
            self._rerank(t)
            self.mark(t * 4 + (FINE_OF_COARSE[i][0] >> 6), bits)

    def settle_coarse(self, t: int, bits: int) -> None:
        """Settle tile t (NOT stored fine) after the cells of `bits` were written in place.

        For the raycast, which carves `coarse` bytes directly in its hot loop: the tile's sum
        is recounted from its cells, it is re-ranked and the cells are marked changed.
        """
        self.recount(t)
        if bits:
            self.changed.add(t)
        self.mark(t * 4, bits)

    def store_block(self, t: int, local: int, joined: int) -> None:
        """Write a join into the 64 coarse cells of tile t (NOT stored fine).

        `local` is the tile's block int as it is, `joined` its join with what a record carries
        (`cells.swar_rise`, in `lattice.apply_record`), so every cell rises or stays; sums,
        rank and change mask follow.
        """
        o = t * 64
        old = self.coarse[o:o + 64]
        new = joined.to_bytes(BLOCK_CELLS, "little")
        if new != old:
            self.changed.add(t)
        self.coarse[o:o + 64] = new
        self.csum[t] += cells_rank(new) - cells_rank(old)
        self._rerank(t)
        self.mark(t * 4, changed_bits(local, joined))

    def store_quadrants(self, t: int, rises: Sequence[tuple[int, int, int]]) -> None:
        """Write joins into fine quadrants of stored tile t; keeps down() true.

        `rises` holds (quadrant, its block int as it is, its join with what a record
        carries), quadrants ascending, each join above the block in some cell: the whole-
        quadrant form of set_fine, with the same sums, rank and masks (in quadrant order).
        """
        fine = self.fine[t]
        coarse = self.coarse
        o = t * 64
        before = coarse[o:o + 64]
        delta = 0
        for q, _local, joined in rises:
            old = fine[q * 64:q * 64 + 64]
            new = joined.to_bytes(BLOCK_CELLS, "little")
            fine[q * 64:q * 64 + 64] = new
            delta += cells_rank(new) - cells_rank(old)
            # down() of the quadrant in two SWAR joins: lane k takes in k + 1 (x + 1), then
            # k + 8 (y + 1); lane 16 cy + 2 cx then holds coarse cell (cx, cy) of the quadrant.
            h = swar_join(joined, joined >> 8)
            d = swar_join(h, h >> 64).to_bytes(BLOCK_CELLS, "little")
            base = o + (q >> 1) * 32 + (q & 1) * 4
            for cy in range(4):
                coarse[base + cy * 8:base + cy * 8 + 4] = d[16 * cy:16 * cy + 8:2]
        self.fsum[t] += delta
        # The coarse view's sum, recounted: the cells above untouched fine cells kept their
        # values, so this equals a running sum.
        self.csum[t] = cells_rank(coarse[o:o + 64])
        if coarse[o:o + 64] != before:
            self.changed.add(t)
        self._rerank(t)
        for q, local, joined in rises:
            self.mark(t * 4 + q, changed_bits(local, joined))

    # ---- what changed ----------------------------------------------------------------------
    def take_changed(self) -> list[int]:
        """Return the changed set ascending and empty it: the tiles whose coarse view rose.

        A tile is in it iff one of its coarse bytes was written a new value since the last
        take (cells only rise, so its view differs from the one the last taker read). The
        twin of the C node's `ns_node_take_changed` (decision 0910).
        """
        out = sorted(self.changed)
        self.changed.clear()
        return out

    def coarse_views(self, tiles: Sequence[int]) -> bytes:
        """Return the coarse views of `tiles` (64 bytes each, in that order)."""
        c = self.coarse
        return b"".join([c[t * 64:t * 64 + 64] for t in tiles])

    # ---- refinement ------------------------------------------------------------------------
    def refine(self, t: int) -> bool:
        """Add tile t to R (grow-only); store or evict per the stored-set rule.

        The tile's blocks in their new representation are marked fully changed, so the
        refinement (and the `refined` bit) travels on. Returns True if R grew.
        """
        if not 0 <= t < self.n_tiles:
            raise LocalProtocolError(f"tile id must be in 0..{self.n_tiles - 1}, got {t}")
        if self.in_r[t]:
            return False
        pos = bisect.bisect_left(self.refined, t)
        self.refined.insert(pos, t)
        self.in_r[t] = 1
        self._drop_masks(t)
        if pos < self.refine_slots:
            if len(self.refined) > self.refine_slots:
                self._evict(self.refined[self.refine_slots])
            fine = up(self.coarse[t * 64:t * 64 + 64])
            self.fine[t] = fine
            self.fsum[t] = 4 * self.csum[t]
            self.stored[t] = 1
            for q in range(QUADRANTS):
                self.mark(t * 4 + q, FULL_MASK)
        else:
            self.mark(t * 4, FULL_MASK)
        self._rerank(t)
        return True

    def _evict(self, t: int) -> None:
        # The coarse view already equals down(fine): dropping the fine store is all it takes.
        self._drop_masks(t)
        del self.fine[t]
        del self.fsum[t]
        self.stored[t] = 0
        self.mark(t * 4, FULL_MASK)
        self._rerank(t)

    @classmethod
    def from_cells(cls, tiles_x: int, tiles_y: int, refine_slots: int, refined: list[int],
                   cells: dict[int, bytes]) -> Grid:
        """Build a state directly: R = `refined`, tile t's cells = `cells[t]`.

        `cells[t]` is 256 fine cells (quadrant-major) for a tile of the stored set, else 64
        coarse cells; missing tiles are bottom. No change masks are set.

        Raises:
            LocalProtocolError: a tile id or a cell count that does not fit the state.
        """
        g = cls(tiles_x, tiles_y, refine_slots)
        for t in sorted(set(refined)):
            if not 0 <= t < g.n_tiles:
                raise LocalProtocolError(f"refined tile id must be in 0..{g.n_tiles - 1}, got {t}")
            g.refine(t)
        for t, c in cells.items():
            if not 0 <= t < g.n_tiles:
                raise LocalProtocolError(f"cells tile id must be in 0..{g.n_tiles - 1}, got {t}")
            want = FINE_TILE_CELLS if g.stored[t] else 64
            if len(c) != want:
                raise LocalProtocolError(f"cells[{t}] must hold {want} bytes, got {len(c)}")
            if g.stored[t]:
                g.fine[t][:] = c
                g.coarse[t * 64:t * 64 + 64] = down(c)
            else:
                g.coarse[t * 64:t * 64 + 64] = c
            g.recount(t)
        g.masks.clear()
        g.dirty_since.clear()
        return g

    @classmethod
    def from_state(cls, tiles_x: int, tiles_y: int, refine_slots: int, refined: Sequence[int],
                   coarse: bytes | bytearray, fine: Mapping[int, bytes | bytearray]) -> Grid:
        """Build a grid from a whole lattice state as another holder keeps it.

        `refined` is R ascending, `coarse` the coarse view of every tile (stored tiles
        included, as down() of their fine cells), `fine` the 256 fine cells of each tile of
        the stored set. Sums and ranks are recounted; no change masks are set. For a state
        computed elsewhere (a join of two grids, the C firmware's map), taken as it is.
        """
        g = cls(tiles_x, tiles_y, refine_slots)
        g.refined = list(refined)
        for t in g.refined:
            g.in_r[t] = 1
        g.coarse = bytearray(coarse)
        for t, cells in fine.items():
            g.stored[t] = 1
            g.fine[t] = bytearray(cells)
        for t in range(g.n_tiles):
            g.recount(t)
        return g
