"""The tiled occupancy map a robot holds: coarse cells, refined tiles, change masks and ranks.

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
from collections.abc import Iterable, Iterator

import numpy as np
from netsim_protocol._generated import (
    ATOP_OCCUPIED_MIN_OCC,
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
from netsim_protocol.errors import LocalProtocolError

# The code below hard-wires these (64-bit masks, 2x2 fine cells per coarse cell); a spec
# change to them must come with a rewrite, not a silent mismatch.
if GEOMETRY_TILE_SIDE_CELLS != 8 or GEOMETRY_FINE_FACTOR != 2 or BLOCK_CELLS != 64:
    raise ImportError("netsim_protocol.grid assumes 8x8 tiles, fine factor 2 and 64-cell blocks")

SIDE = GEOMETRY_TILE_SIDE_CELLS
FULL_MASK = (1 << BLOCK_CELLS) - 1
FINE_CELL_SIZE_M = GEOMETRY_CELL_SIZE_M / GEOMETRY_FINE_FACTOR

# Byte tables: a cell is (occ << 4) | free.
NSUM = bytes((v >> 4) + (v & 15) for v in range(256))
"""NSUM[v] = occ + free of cell byte v (its contribution to the rank)."""
JOIN = bytes(
    (max(a >> 4, b >> 4) << 4) | max(a & 15, b & 15) for a in range(256) for b in range(256)
)
"""JOIN[a << 8 | b] = the cell join of a and b (nibble-wise max)."""

_CLASS_LUT = np.zeros(256, dtype=np.int8)
for _v in range(256):
    _occ, _free = _v >> 4, _v & 15
    if _v == 0:
        _CLASS_LUT[_v] = 0
    elif _occ >= ATOP_OCCUPIED_MIN_OCC and _occ >= _free:
        _CLASS_LUT[_v] = 1
    else:
        _CLASS_LUT[_v] = -1
_VALUE_LUT = np.array([(v >> 4) - (v & 15) for v in range(256)], dtype=np.int8)
_CLASS_BYTES = _CLASS_LUT.astype(np.uint8).tobytes()  # the LUT for bytes.translate
CLASS_OF = tuple(int(c) for c in _CLASS_LUT)
"""CLASS_OF[v] = -1 free, 0 unknown, +1 occupied for cell byte v (occupied wins ties)."""


def fine_index(lx: int, ly: int) -> int:
    """Offset of fine cell (lx, ly), 0..15 each, inside a tile's quadrant-major fine store."""
    return ((ly >> 3) * 2 + (lx >> 3)) * 64 + (ly & 7) * 8 + (lx & 7)


# For coarse cell i = cy*8 + cx of a tile: offsets of its four fine cells in the fine store.
FINE_OF_COARSE: tuple[tuple[int, int, int, int], ...] = tuple(
    (
        fine_index(2 * (i & 7), 2 * (i >> 3)),
        fine_index(2 * (i & 7) + 1, 2 * (i >> 3)),
        fine_index(2 * (i & 7), 2 * (i >> 3) + 1),
        fine_index(2 * (i & 7) + 1, 2 * (i >> 3) + 1),
    )
    for i in range(64)
)
# For fine offset f (quadrant-major): the coarse cell index it belongs to.
COARSE_OF_FINE: tuple[int, ...] = tuple(
    next(i for i in range(64) if f in FINE_OF_COARSE[i]) for f in range(FINE_TILE_CELLS)
)


def up(coarse: bytes | bytearray) -> bytearray:
    """Copy 64 coarse cells into the 256 fine cells they cover (quadrant-major)."""
    out = bytearray(FINE_TILE_CELLS)
    for i in range(64):
        v = coarse[i]
        a, b, c, d = FINE_OF_COARSE[i]
        out[a] = out[b] = out[c] = out[d] = v
    return out


def down(fine: bytes | bytearray) -> bytearray:
    """Nibble-wise max of each coarse cell's four fine cells (quadrant-major input)."""
    out = bytearray(64)
    for i in range(64):
        a, b, c, d = FINE_OF_COARSE[i]
        out[i] = JOIN[JOIN[fine[a] << 8 | fine[b]] << 8 | JOIN[fine[c] << 8 | fine[d]]]
    return out


# ---- the SWAR join ---------------------------------------------------------------------------
# A 64-cell block as one 512-bit int (byte i = cell i, little-endian). Split into its low and
# high nibbles, each 8-bit lane holds 0..15, and (a | 0x10) - b per lane is 16 + a - b in
# 1..31: no borrow crosses a lane and bit 4 says a >= b. That gives the nibble max of 64 cells
# in a dozen big-int operations instead of a Python loop or several tiny numpy calls.
_H = int.from_bytes(b"\x10" * BLOCK_CELLS, "little")
_LO = int.from_bytes(b"\x0f" * BLOCK_CELLS, "little")
# The same lane constants for the merge's inlined join (netsim_protocol.lattice).
SWAR_BIT4 = _H
SWAR_LOW_NIBBLES = _LO
# Byte -> ASCII '0' / '1' (non-zero): a changed-cell bitmap through int(s, 2).
_NONZERO_01 = bytes(48 if b == 0 else 49 for b in range(256))


def swar_join(a: int, b: int) -> int:
    """Return the cell-wise join of two 64-cell blocks held as little-endian 512-bit ints."""
    alo, blo = a & _LO, b & _LO
    ahi, bhi = (a >> 4) & _LO, (b >> 4) & _LO
    glo = ((((alo | _H) - blo) & _H) >> 4) * 15
    ghi = ((((ahi | _H) - bhi) & _H) >> 4) * 15
    return ((bhi ^ ((ahi ^ bhi) & ghi)) << 4) | (blo ^ ((alo ^ blo) & glo))


def changed_bits(a: int, b: int) -> int:
    """Return the block mask of the cells in which two block ints differ."""
    diff = (a ^ b).to_bytes(BLOCK_CELLS, "little")
    return int(diff.translate(_NONZERO_01)[::-1], 2)


def popcount(mask: int) -> int:
    """Return the number of set bits of a block mask."""
    return mask.bit_count()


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
        "masks", "dirty_since", "tick",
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
        a = np.frombuffer(tile_major, dtype=np.uint64)
        a = a.reshape(self.tiles_y, self.tiles_x, SIDE).transpose(0, 2, 1).copy()
        return a.view(dtype).reshape(self.height_cells, self.width_cells)

    def coarse_array(self) -> np.ndarray:
        """Return the coarse view as a uint8 array indexed [cy, cx] (a copy)."""
        return self._rows(bytes(self.coarse), np.uint8)

    def classify(self) -> np.ndarray:
        """Int8 array [cy, cx]: -1 free, 0 unknown, +1 occupied (occupied wins ties)."""
        # One C-level byte translate, then a single transposing copy (of 8-cell words).
        return self._rows(self.coarse.translate(_CLASS_BYTES), np.int8)

    def occupancy_value(self) -> np.ndarray:
        """Int8 array [cy, cx] of occ - free, in -15..15."""
        return _VALUE_LUT[self.coarse_array()]

    # ---- lattice state ---------------------------------------------------------------------
    def rank(self, t: int) -> int:
        """Version of tile t: its rank (see docs/design-brief.md), cached."""
        return self.ranks[t]

    def _rerank(self, t: int) -> None:
        if not self.in_r[t]:
            self.ranks[t] = self.csum[t]
        elif self.stored[t]:
            self.ranks[t] = self.fsum[t] + VERSION_REFINE_RANK_BONUS
        else:
            self.ranks[t] = 4 * self.csum[t] + VERSION_REFINE_RANK_BONUS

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
            self.csum[t] += NSUM[v] - NSUM[old]
            self._rerank(t)
            self.mark(t * 4, 1 << i)

    def set_fine(self, t: int, f: int, v: int) -> None:
        """Write fine cell at offset f (quadrant-major) of a stored tile; keeps down() true."""
        fine = self.fine[t]
        old = fine[f]
        if v == old:
            return
        fine[f] = v
        self.fsum[t] += NSUM[v] - NSUM[old]
        self.mark(t * 4 + (f >> 6), 1 << (f & 63))
        i = COARSE_OF_FINE[f]
        a, b, c, d = FINE_OF_COARSE[i]
        cv = JOIN[JOIN[fine[a] << 8 | fine[b]] << 8 | JOIN[fine[c] << 8 | fine[d]]]
        o = t * 64 + i
        cold = self.coarse[o]
        if cv != cold:
            self.coarse[o] = cv
            self.csum[t] += NSUM[cv] - NSUM[cold]
        self._rerank(t)

    def join_coarse(self, t: int, cells: Iterable[tuple[int, int]]) -> bool:
        """Join (cell index, byte) pairs into tile t, which must NOT be stored fine.

        The batch form of set_coarse for merges: sums, rank and mask are settled once.
        Returns True if any byte rose.
        """
        coarse = self.coarse
        o = t * 64
        bits = 0
        delta = 0
        for i, v in cells:
            old = coarse[o + i]
            new = JOIN[old << 8 | v]
            if new != old:
                coarse[o + i] = new
                bits |= 1 << i
                delta += NSUM[new] - NSUM[old]
        if not bits:
            return False
        self.csum[t] += delta
        self._rerank(t)
        self.mark(t * 4, bits)
        return True

    def store_coarse_block(self, t: int, old: bytes, new: bytes, bits: int) -> None:
        """Replace the 64 coarse cells of tile t (NOT stored fine) by `new`, a join of `old`.

        `old` is the block as it was, `bits` the cells that differ (non-zero): the whole-block
        form of join_coarse, with the same sums, rank and mask bookkeeping.
        """
        o = t * 64
        self.coarse[o:o + 64] = new
        self.csum[t] += sum(new.translate(NSUM)) - sum(old.translate(NSUM))  # int sum
        self._rerank(t)
        self.mark(t * 4, bits)

    def store_fine_quadrants(self, t: int, rises: list[tuple[int, bytes, int, int]]) -> None:
        """Write joined quadrants into stored tile t; keeps down() true.

        `rises` holds (quadrant, old 64 bytes, joined block int, changed-cell mask), quadrants
        ascending, each joined block >= its old one: the whole-quadrant form of join_fine,
        with the same sums, rank and masks (marked in quadrant order).
        """
        fine = self.fine[t]
        coarse = self.coarse
        o = t * 64
        delta = 0
        for q, old, joined, _bits in rises:
            new = joined.to_bytes(BLOCK_CELLS, "little")
            fine[q * 64:q * 64 + 64] = new
            delta += sum(new.translate(NSUM)) - sum(old.translate(NSUM))  # int sum
            # down() of the quadrant in two SWAR joins: lane k takes in k + 1 (x + 1), then
            # k + 8 (y + 1); lane 16 cy + 2 cx then holds coarse cell (cx, cy) of the quadrant.
            h = swar_join(joined, joined >> 8)
            d = swar_join(h, h >> 64).to_bytes(BLOCK_CELLS, "little")
            base = o + (q >> 1) * 32 + (q & 1) * 4
            for cy in range(4):
                coarse[base + cy * 8:base + cy * 8 + 4] = d[16 * cy:16 * cy + 8:2]
        self.fsum[t] += delta
        # The coarse view's sum, recounted: the cells above untouched fine cells kept their
        # values, so this equals the running sum join_fine keeps.
        self.csum[t] = sum(coarse[o:o + 64].translate(NSUM))  # int sum
        self._rerank(t)
        for q, _old, _joined, bits in rises:
            self.mark(t * 4 + q, bits)

    def join_fine(self, t: int, cells: Iterable[tuple[int, int]]) -> bool:
        """Join (fine offset, byte) pairs into stored tile t; keeps down() true.

        The batch form of set_fine for merges. Returns True if any byte rose.
        """
        fine = self.fine[t]
        qbits = [0, 0, 0, 0]
        delta = 0
        above: set[int] = set()
        for f, v in cells:
            old = fine[f]
            new = JOIN[old << 8 | v]
            if new != old:
                fine[f] = new
                qbits[f >> 6] |= 1 << (f & 63)
                delta += NSUM[new] - NSUM[old]
                above.add(COARSE_OF_FINE[f])
        if not above:
            return False
        coarse = self.coarse
        o = t * 64
        csum = 0
        for i in above:
            a, b, c, d = FINE_OF_COARSE[i]
            cv = JOIN[JOIN[fine[a] << 8 | fine[b]] << 8 | JOIN[fine[c] << 8 | fine[d]]]
            csum += NSUM[cv] - NSUM[coarse[o + i]]
            coarse[o + i] = cv
        self.csum[t] += csum
        self.fsum[t] += delta
        self._rerank(t)
        for q in range(4):
            if qbits[q]:
                self.mark(t * 4 + q, qbits[q])
        return True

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
                g.fsum[t] = sum(g.fine[t].translate(NSUM))  # int sum
            else:
                g.coarse[t * 64:t * 64 + 64] = c
            g.csum[t] = sum(g.coarse[t * 64:t * 64 + 64].translate(NSUM))  # int sum
            g._rerank(t)
        g.masks.clear()
        g.dirty_since.clear()
        return g

    def load_fine(self, t: int, cells: bytes | bytearray) -> None:
        """Replace stored tile t's fine cells wholesale (lattice code, not a local update)."""
        for f in range(FINE_TILE_CELLS):
            self.set_fine(t, f, cells[f])
