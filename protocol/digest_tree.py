"""The hash tree of decision 0810 over a Grid: fan-out 16, tile hashes at level 0.

Level 0 node i is tile i; level L node i covers tiles [i * 16^L, (i + 1) * 16^L); the root
level R is the smallest L >= 1 with 16^L >= n_tiles, the root is (R, 0).

- Tile hash: 0 for a bottom tile (rank 0); else CRC-32 (zlib's) over the flag byte
  `in_R | stored << 1` and the 64-cell bodies of the tile's blocks in block-key order, a CRC of
  0 replaced by 1 (0 always means "nothing here").
- Inner hash: 0 when all 16 children are 0; else CRC-32 over the 16 children's hashes as u32
  little-endian (children past the end of level L-1 count 0), a CRC of 0 replaced by 1.

Cache (decision 0815): a tile's hash stays valid while its (rank, in_R, stored) is unchanged,
because under the join every content change raises a counter and so the rank; R only grows
and a tile leaves the stored set at most once. `refresh()` compares the grid's ranks, R and
stored flags with the cached ones (C-level sequence comparisons; nothing more when equal),
looks for the changed tiles among the dirty blocks first and scans every tile only if some
change hides elsewhere, rehashes the tiles whose (rank, in_R, stored) moved and recomputes
only their ancestors. A merge rule that can lower counters (the `mean` baseline) breaks the rank
argument: its caller names the tiles it touched with `invalidate()`.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterable

from netsim_protocol._generated import DIGEST_FANOUT
from netsim_protocol.grid import Grid

FANOUT = DIGEST_FANOUT
FANOUT_BITS = FANOUT.bit_length() - 1  # 16 = 2^4
# Speed only (decision 0996): 16 children as u32 little-endian in one C call, and the CRC of
# each tile flag byte precomputed so a tile's CRC continues from it (zlib.crc32's second
# argument) instead of concatenating the flag and the body first. Same bytes, same CRCs.
_PACK_CHILDREN = struct.Struct(f"<{FANOUT}I").pack
_FLAG_CRC = tuple(zlib.crc32(bytes((flag,))) for flag in range(4))
# Speed only (decision 1012): the cache also keeps every level below the root as the bytes
# inner_hash packs (u32 little-endian, zero past the level's end, so a parent's 16 children
# are one 64-byte slice): a refresh then hashes a parent with one slice and one CRC call.
_PUT_U32 = struct.Struct("<I").pack_into
_CHILD_BYTES = 4 * FANOUT
_NO_CHILDREN = bytes(_CHILD_BYTES)


def root_level(n_tiles: int) -> int:
    """Return the root level R: the smallest L >= 1 with 16^L >= n_tiles."""
    level = 1
    while (1 << (FANOUT_BITS * level)) < n_tiles:
        level += 1
    return level


def level_sizes(n_tiles: int) -> list[int]:
    """Nodes per level 0..R: ceil(n / 16^L)."""
    sizes = []
    for level in range(root_level(n_tiles) + 1):
        span = 1 << (FANOUT_BITS * level)
        sizes.append((n_tiles + span - 1) // span)
    return sizes


def tile_hash(grid: Grid, t: int) -> int:
    """h(0, t) computed from the tile's cells (no cache)."""
    if not grid.ranks[t]:
        return 0
    o = t * 64
    stored = grid.stored[t]
    if stored:
        body = grid.fine[t]  # the four quadrants are the four blocks, in key order
    else:
        body = grid.coarse[o:o + 64]
    h = zlib.crc32(body, _FLAG_CRC[grid.in_r[t] | stored << 1])
    return h or 1


def inner_hash(children: Iterable[int]) -> int:
    """h(L, i) from its children's hashes (at most 16; missing ones count 0)."""
    kids = list(children)
    if not any(kids):
        return 0
    if len(kids) < FANOUT:
        kids += [0] * (FANOUT - len(kids))
    return zlib.crc32(_PACK_CHILDREN(*kids)) or 1


def tree_hashes(grid: Grid) -> list[list[int]]:
    """Every node's hash, level by level, computed from scratch (the reference for the cache)."""
    levels = [[tile_hash(grid, t) for t in range(grid.n_tiles)]]
    for size in level_sizes(grid.n_tiles)[1:]:
        below = levels[-1]
        levels.append([inner_hash(below[i * FANOUT:(i + 1) * FANOUT]) for i in range(size)])
    return levels


class DigestTree:
    """The cached hash tree of one grid.

    Attributes:
        grid: the map hashed (read only).
        root: the root level R.
        sizes: nodes per level 0..R.
        hashes: hashes[L][i] as of the last `refresh()`.
        tiles_rehashed: tiles hashed since construction (for measurement).
    """

    __slots__ = ("grid", "root", "sizes", "hashes", "tiles_rehashed", "_ranks", "_in_r",
                 "_stored", "_stale", "_rank_writes", "_packed")

    def __init__(self, grid: Grid) -> None:
        self.grid = grid
        self.root = root_level(grid.n_tiles)
        self.sizes = level_sizes(grid.n_tiles)
        self.hashes = tree_hashes(grid)
        self.tiles_rehashed = grid.n_tiles
        self._ranks = list(grid.ranks)
        self._in_r = bytearray(grid.in_r)
        self._stored = bytearray(grid.stored)
        self._stale: set[int] = set()
        self._rank_writes = grid.rank_writes
        # Levels 0..R-1 packed as inner_hash packs children (see _PUT_U32), padded to whole
        # groups of 16.
        self._packed = []
        for level in range(self.root):
            row = self.hashes[level]
            groups = -(-len(row) // FANOUT)
            packed = bytearray(groups * _CHILD_BYTES)
            for i, h in enumerate(row):
                _PUT_U32(packed, 4 * i, h)
            self._packed.append(packed)

    def contains(self, level: int, index: int) -> bool:
        """Return True if node (level, index) is in this map's tree."""
        return 0 <= level <= self.root and 0 <= index < self.sizes[level]

    def invalidate(self, tiles: Iterable[int]) -> None:
        """Force a rehash of `tiles` at the next refresh (a write the rank does not reveal)."""
        self._stale.update(tiles)

    def refresh(self) -> None:
        """Bring every hash up to date with the grid."""
        g = self.grid
        changed = self._stale
        # Speed only (decision 1012): no re-ranking since the last refresh means no rank,
        # R or stored flag moved, so the comparisons below would find nothing. Most
        # received frames merge nothing new, and every one with entries refreshes.
        if g.rank_writes == self._rank_writes and not changed:
            return
        self._rank_writes = g.rank_writes
        ranks, in_r, stored = self._ranks, self._in_r, self._stored
        gr, gi, gs = g.ranks, g.in_r, g.stored
        marked = g.take_marked()
        if gr != ranks or gi != in_r or gs != stored:  # C-level comparisons
            # The tiles marked since the last refresh first (decision 0996): usually a few,
            # where the dirty blocks below are every block written since the last pack.
            for t in marked:
                if gr[t] != ranks[t] or gi[t] != in_r[t] or gs[t] != stored[t]:
                    ranks[t], in_r[t], stored[t] = gr[t], gi[t], gs[t]
                    changed.add(t)
        if gr != ranks or gi != in_r or gs != stored:
            # Every write to a grid marks the block it changed, and packing clears marks only
            # after the refresh of its tick: the dirty blocks hold the tiles changed since the
            # last refresh, unless someone cleared masks by hand (a test building a state
            # "with no pending delta"); then the whole scan below finds them.
            for key in g.masks:
                t = key >> 2
                if gr[t] != ranks[t] or gi[t] != in_r[t] or gs[t] != stored[t]:
                    ranks[t], in_r[t], stored[t] = gr[t], gi[t], gs[t]
                    changed.add(t)
            if gr != ranks or gi != in_r or gs != stored:
                for t in range(g.n_tiles):
                    if gr[t] != ranks[t] or gi[t] != in_r[t] or gs[t] != stored[t]:
                        ranks[t], in_r[t], stored[t] = gr[t], gi[t], gs[t]
                        changed.add(t)
        if not changed:
            return
        level0 = self.hashes[0]
        packed0 = self._packed[0]
        dirty = set()
        for t in changed:
            h = tile_hash(g, t)
            if h != level0[t]:
                level0[t] = h
                _PUT_U32(packed0, 4 * t, h)
                dirty.add(t >> FANOUT_BITS)
        self.tiles_rehashed += len(changed)
        self._stale = set()
        root = self.root
        for level in range(1, root + 1):
            below = self._packed[level - 1]
            row = self.hashes[level]
            packed = self._packed[level] if level < root else None
            up = set()
            for i in dirty:
                # inner_hash(children) from the packed children: 0 when all are 0.
                kids = below[i * _CHILD_BYTES:(i + 1) * _CHILD_BYTES]
                h = (zlib.crc32(kids) or 1) if kids != _NO_CHILDREN else 0
                if h != row[i]:
                    row[i] = h
                    if packed is not None:
                        _PUT_U32(packed, 4 * i, h)
                    up.add(i >> FANOUT_BITS)
            dirty = up
            if not dirty:
                break

    def hash(self, level: int, index: int) -> int:
        """h(level, index) as of the last refresh."""
        return self.hashes[level][index]

    def root_hash(self) -> int:
        """h(R, 0) as of the last refresh."""
        return self.hashes[self.root][0]

    def children(self, level: int, index: int) -> range:
        """Return the indices at level - 1 of the children of (level, index) that exist."""
        lo = index * FANOUT
        return range(lo, min(lo + FANOUT, self.sizes[level - 1]))
