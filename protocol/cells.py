"""The cell algebra: one cell byte, one 64-cell block, and how coarse and fine cells relate.

A cell is one byte, `occ << 4 | free` (two grow-only 4-bit counters); its join is the
nibble-wise max and bottom is 0x00. A block is 64 cells (cell i = y*8 + x), with a 64-bit mask
saying which cells a record carries. A refined tile's 256 fine cells are quadrant-major:
quadrant q = qy*2 + qx occupies `[q*64 : q*64+64]`, so a quadrant is exactly one block.
`up` and `down` move between a tile's 64 coarse and 256 fine cells (docs/protocol-lattice.md
section 2 has their laws).

Everything here is a table or a pure function of bytes and ints: the map state (`Grid`), the
laws (`lattice`), the mapper (`atop`) and the codec all build on it.
"""

from __future__ import annotations

import numpy as np
from netsim_protocol._generated import (
    ATOP_OCCUPIED_MIN_OCC,
    BLOCK_CELLS,
    FINE_TILE_CELLS,
    GEOMETRY_COUNTER_BITS,
    GEOMETRY_FINE_FACTOR,
    GEOMETRY_TILE_SIDE_CELLS,
)

# The code below hard-wires these (64-bit masks, 2x2 fine cells per coarse cell, 4-bit
# counters); a spec change to them must come with a rewrite, not a silent mismatch.
if (GEOMETRY_TILE_SIDE_CELLS != 8 or GEOMETRY_FINE_FACTOR != 2 or BLOCK_CELLS != 64
        or GEOMETRY_COUNTER_BITS != 4):
    raise ImportError(
        "netsim_protocol.cells assumes 8x8 tiles, fine factor 2, 64-cell blocks, 4-bit counters")

FULL_MASK = (1 << BLOCK_CELLS) - 1
"""The block mask with every cell set."""

# ---- byte tables -----------------------------------------------------------------------------
RANK_OF_CELL = bytes((v >> 4) + (v & 15) for v in range(256))
"""RANK_OF_CELL[v] = occ + free of cell byte v (its contribution to a tile's rank)."""
JOIN = bytes(
    (max(a >> 4, b >> 4) << 4) | max(a & 15, b & 15) for a in range(256) for b in range(256)
)
"""JOIN[a << 8 | b] = the cell join of a and b (nibble-wise max)."""

CLASS_LUT = np.zeros(256, dtype=np.int8)
"""CLASS_LUT[v] as an int8 array, for numpy indexing (see CLASS_OF)."""
for _v in range(256):
    _occ, _free = _v >> 4, _v & 15
    if _v == 0:
        CLASS_LUT[_v] = 0
    elif _occ >= ATOP_OCCUPIED_MIN_OCC and _occ >= _free:
        CLASS_LUT[_v] = 1
    else:
        CLASS_LUT[_v] = -1
CLASS_BYTES = CLASS_LUT.astype(np.uint8).tobytes()
"""The classification as a 256-byte table for bytes.translate (-1 is 0xFF)."""
CLASS_OF = tuple(int(c) for c in CLASS_LUT)
"""CLASS_OF[v] = -1 free, 0 unknown, +1 occupied for cell byte v (occupied wins ties)."""
VALUE_LUT = np.array([(v >> 4) - (v & 15) for v in range(256)], dtype=np.int8)
"""VALUE_LUT[v] = occ - free of cell byte v, in -15..15."""


def cells_rank(cells: bytes | bytearray) -> int:
    """Return the sum of occ + free over `cells`: the least version a record carrying them has."""
    return sum(cells.translate(RANK_OF_CELL))  # int sum


def set_bits(mask: int) -> list[int]:
    """Return the indices of the set bits of `mask`, ascending (the cells a mask covers)."""
    out = []
    while mask:
        low = mask & -mask
        out.append(low.bit_length() - 1)
        mask ^= low
    return out


# ---- coarse and fine ---------------------------------------------------------------------------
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


def down_cell(fine: bytes | bytearray, i: int) -> int:
    """Return coarse cell i of `down(fine)`: the join of its four fine cells."""
    a, b, c, d = FINE_OF_COARSE[i]
    return JOIN[JOIN[fine[a] << 8 | fine[b]] << 8 | JOIN[fine[c] << 8 | fine[d]]]


def down(fine: bytes | bytearray) -> bytearray:
    """Nibble-wise max of each coarse cell's four fine cells (quadrant-major input)."""
    return bytearray(down_cell(fine, i) for i in range(64))


# ---- the SWAR join -----------------------------------------------------------------------------
# A 64-cell block as one 512-bit int (byte i = cell i, little-endian). Split into its low and
# high nibbles, each 8-bit lane holds 0..15, and (a | 0x10) - b per lane is 16 + a - b in
# 1..31: no borrow crosses a lane and bit 4 says a >= b. That gives the nibble max of 64 cells
# in a dozen big-int operations instead of a Python loop or several tiny numpy calls.
_H = int.from_bytes(b"\x10" * BLOCK_CELLS, "little")
_LO = int.from_bytes(b"\x0f" * BLOCK_CELLS, "little")
# Byte -> ASCII '0' / '1' (non-zero): a changed-cell bitmap through int(s, 2).
_NONZERO_01 = bytes(48 if b == 0 else 49 for b in range(256))


def block_int(block: bytes | bytearray) -> int:
    """Return a 64-cell block as its little-endian 512-bit int."""
    return int.from_bytes(block, "little")


def nibble_planes(x: int) -> tuple[int, int]:
    """Return (low nibbles, high nibbles) of a block int, one 0..15 lane per cell."""
    return x & _LO, (x >> 4) & _LO


def swar_rise(local: int, rlo: int, rhi: int) -> int | None:
    """Join a remote block, given by its nibble planes, into the block int `local`.

    Returns the joined block int, or None when `local` is already >= the remote block in
    every nibble (the join is `local`: the usual case for duplicates and refreshes, so it is
    decided before the join is built).
    """
    bit4 = _H
    llo, lhi = local & _LO, (local >> 4) & _LO
    # Lane bit 4 of g says local >= remote in that nibble.
    glo = ((llo | bit4) - rlo) & bit4
    ghi = ((lhi | bit4) - rhi) & bit4
    if glo == bit4 and ghi == bit4:
        return None
    glo = (glo >> 4) * 15
    ghi = (ghi >> 4) * 15
    return ((rhi ^ ((lhi ^ rhi) & ghi)) << 4) | (rlo ^ ((llo ^ rlo) & glo))


def swar_join(a: int, b: int) -> int:
    """Return the cell-wise join of two 64-cell blocks held as little-endian 512-bit ints."""
    joined = swar_rise(a, b & _LO, (b >> 4) & _LO)
    return a if joined is None else joined


def changed_bits(a: int, b: int) -> int:
    """Return the block mask of the cells in which two block ints differ."""
    diff = (a ^ b).to_bytes(BLOCK_CELLS, "little")
    return int(diff.translate(_NONZERO_01)[::-1], 2)
