"""ATOP-Raycast: Bresenham carving, endpoint diffusion, thin-obstacle protection, refinement.

Implements docs/design-brief.md "ATOP raycast" exactly; the C twin must match byte for byte.
The plain `bresenham` baseline is the same raycast with lobes, protection and refinement off.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

from netsim_protocol._generated import (
    ATOP_ENDPOINT_CORE_OCC,
    ATOP_ENDPOINT_LOBE_OCC,
    ATOP_FREE_PASS,
    ATOP_PROTECT_OCC,
    ATOP_REFINE_EDGE_CELLS,
    ATOP_REFINE_PERSIST_TICKS,
    GEOMETRY_COUNTER_MAX,
)
from netsim_protocol.cells import CLASS_OF, FINE_OF_COARSE, fine_index
from netsim_protocol.errors import LocalProtocolError
from netsim_protocol.grid import Grid

_I16 = (-(1 << 15), (1 << 15) - 1)


@dataclass(frozen=True, slots=True)
class Beam:
    """One range beam in FINE cell units (1 cm at the default geometry).

    Attributes:
        x0, y0: the sensor's fine cell.
        x1, y1: the beam's end (the hit, or the max-range point when `hit` is False).
        hit: True if the beam ended on an obstacle.
    """

    x0: int
    y0: int
    x1: int
    y1: int
    hit: bool

    def __post_init__(self) -> None:
        lo, hi = _I16
        # The usual case in one expression (decision 0996: speed only): exact ints in range
        # and a bool; anything else takes the checks below, which name the field.
        if (type(self.x0) is int and type(self.y0) is int and type(self.x1) is int
                and type(self.y1) is int and type(self.hit) is bool
                and lo <= self.x0 <= hi and lo <= self.y0 <= hi
                and lo <= self.x1 <= hi and lo <= self.y1 <= hi):
            return
        for name in ("x0", "y0", "x1", "y1"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or not _I16[0] <= v <= _I16[1]:
                raise LocalProtocolError(f"Beam.{name} must be an int in -32768..32767, got {v!r}")
        if not isinstance(self.hit, bool):
            raise LocalProtocolError(f"Beam.hit must be a bool, got {self.hit!r}")


def line(x0: int, y0: int, x1: int, y1: int) -> Iterator[tuple[int, int]]:
    """Cells of the all-octant error-accumulating Bresenham line, both ends included."""
    dx = abs(x1 - x0)
    dy = -abs(y1 - y0)
    sx = 1 if x0 < x1 else -1
    sy = 1 if y0 < y1 else -1
    err = dx + dy
    x, y = x0, y0
    while True:
        yield x, y
        if x == x1 and y == y1:
            return
        e2 = 2 * err
        if e2 >= dy:
            err += dy
            x += sx
        if e2 <= dx:
            err += dx
            y += sy


def _sat_tables() -> tuple[bytes, bytes, bytes]:
    cap = GEOMETRY_COUNTER_MAX

    def occ_plus(k: int) -> bytes:
        return bytes((min(cap, (v >> 4) + k) << 4) | (v & 15) for v in range(256))

    free = bytes((v & 0xF0) | min(cap, (v & 15) + ATOP_FREE_PASS) for v in range(256))
    return free, occ_plus(1), occ_plus(2)


FREE_ADD, OCC_ADD1, OCC_ADD2 = _sat_tables()
_OCC_ADD = {(1, False): OCC_ADD1, (2, False): OCC_ADD2}


def _occ_table(k: int, freeze: bool = False) -> bytes:
    """Byte -> byte with k occupied evidence added (saturating at the counter max).

    With `freeze` (ATOP) a cell whose free counter is saturated takes no occupied evidence:
    it has been seen free the most times a counter can say, so a stray endpoint (range noise
    across a cell face) must not outlast it. Without it, every free cell next to a wall
    would turn occupied once its occupied counter caught up with the saturated free one
    (ties are occupied), and walls would grow by a cell over a long run.
    """
    if (k, freeze) not in _OCC_ADD:
        cap = GEOMETRY_COUNTER_MAX
        _OCC_ADD[(k, freeze)] = bytes(
            v if freeze and (v & 15) == cap else (min(cap, (v >> 4) + k) << 4) | (v & 15)
            for v in range(256))
    return _OCC_ADD[(k, freeze)]


def raycast(grid: Grid, beams: Sequence[Beam], *, lobes: bool = True, protect: bool = True,
            core_occ: int = ATOP_ENDPOINT_CORE_OCC,
            lobe_occ: int = ATOP_ENDPOINT_LOBE_OCC) -> set[int]:
    """Apply beams in order (steps 1-3 of the brief); return the ids of the tiles touched.

    A tile is touched when any in-map cell of it was a carve or endpoint target, whether or
    not its byte changed (saturation). `lobes=False, protect=False, core_occ=1` is the plain
    Bresenham baseline.
    """
    tx_n = grid.tiles_x
    w, h = grid.width_cells, grid.height_cells
    coarse = grid.coarse
    stored = grid.stored
    fine_store = grid.fine
    set_coarse = grid.set_coarse
    set_fine = grid.set_fine
    carve_fine = grid.map_fine_of_coarse
    protect_occ = ATOP_PROTECT_OCC if protect else GEOMETRY_COUNTER_MAX + 1
    free_add = FREE_ADD
    core_add = _occ_table(core_occ, freeze=protect)
    lobe_add = _occ_table(lobe_occ, freeze=protect)
    touched: set[int] = set()
    # Carving into coarse tiles is the hot path: cells are written directly and the tile's
    # sum, rank and change mask are settled once per tile after all beams, by the grid
    # (nothing reads them in between; protection reads the cell bytes, always current).
    carved_bits: dict[int, int] = {}
    for beam in beams:
        x1, y1 = beam.x1 >> 1, beam.y1 >> 1
        hit = beam.hit
        # 1.-2. Bresenham line (the brief's error form) with free carving on the way.
        x, y = beam.x0 >> 1, beam.y0 >> 1
        dx = x1 - x if x1 >= x else x - x1
        dy = -(y1 - y if y1 >= y else y - y1)
        sx = 1 if x < x1 else -1
        sy = 1 if y < y1 else -1
        err = dx + dy
        last_t = -1
        while True:
            last = x == x1 and y == y1
            if last and hit:
                break
            if 0 <= x < w and 0 <= y < h:
                t = (y >> 3) * tx_n + (x >> 3)
                if t != last_t:  # consecutive cells mostly share a tile
                    touched.add(t)
                    last_t = t
                i = (y & 7) * 8 + (x & 7)
                if stored[t]:
                    carve_fine(t, i, free_add, protect_occ)
                else:
                    o = t * 64 + i
                    v = coarse[o]
                    if (v >> 4) < protect_occ:
                        nv = free_add[v]
                        if nv != v:
                            coarse[o] = nv
                            carved_bits[t] = carved_bits.get(t, 0) | (1 << i)
            if last:
                break
            e2 = 2 * err
            if e2 >= dy:
                err += dy
                x += sx
            if e2 <= dx:
                err += dx
                y += sy
        if not hit:
            continue
        # 3. endpoint: targets are ("c", tile, cell) or ("f", tile, fine offset), once each.
        # Lobes go only to neighbours that are not on the sensor's side of the endpoint
        # (offset . beam direction >= 0): the near-side cells are the ones this beam (or its
        # neighbour) has just crossed as free, and a lobe there would grow every wall a
        # cell towards the robot.
        bdx, bdy = beam.x1 - beam.x0, beam.y1 - beam.y0
        targets: dict[tuple[str, int, int], bytes] = {}
        if 0 <= x1 < w and 0 <= y1 < h and stored[(y1 >> 3) * tx_n + (x1 >> 3)]:
            fx, fy = beam.x1, beam.y1
            t = (y1 >> 3) * tx_n + (x1 >> 3)
            targets[("f", t, fine_index(fx & 15, fy & 15))] = core_add
            if lobes:
                for ny in (fy - 1, fy, fy + 1):
                    for nx in (fx - 1, fx, fx + 1):
                        if (nx == fx and ny == fy) or not (0 <= nx < 2 * w and 0 <= ny < 2 * h):
                            continue
                        if (nx - fx) * bdx + (ny - fy) * bdy < 0:
                            continue
                        lt = (ny >> 4) * tx_n + (nx >> 4)
                        if stored[lt]:
                            key = ("f", lt, fine_index(nx & 15, ny & 15))
                        else:
                            key = ("c", lt, ((ny >> 1) & 7) * 8 + ((nx >> 1) & 7))
                        targets.setdefault(key, lobe_add)
        else:
            if 0 <= x1 < w and 0 <= y1 < h:
                t = (y1 >> 3) * tx_n + (x1 >> 3)
                targets[("c", t, (y1 & 7) * 8 + (x1 & 7))] = core_add
            if lobes:
                for ny in (y1 - 1, y1, y1 + 1):
                    for nx in (x1 - 1, x1, x1 + 1):
                        if (nx == x1 and ny == y1) or not (0 <= nx < w and 0 <= ny < h):
                            continue
                        if (nx - x1) * bdx + (ny - y1) * bdy < 0:
                            continue
                        lt = (ny >> 3) * tx_n + (nx >> 3)
                        i = (ny & 7) * 8 + (nx & 7)
                        if stored[lt]:
                            for f in FINE_OF_COARSE[i]:
                                targets.setdefault(("f", lt, f), lobe_add)
                        else:
                            targets.setdefault(("c", lt, i), lobe_add)
        for (kind, t, idx), table in targets.items():
            touched.add(t)
            if kind == "c":
                set_coarse(t, idx, table[coarse[t * 64 + idx]])
            else:
                set_fine(t, idx, table[fine_store[t][idx]])
    for t, bits in carved_bits.items():
        grid.settle_coarse(t, bits)
    return touched


# Cell byte -> 1 if occupied / free (the classification), as byte lanes for edge_cells.
_OCC_LANE = bytes(1 if CLASS_OF[v] == 1 else 0 for v in range(256))
_FREE_LANE = bytes(1 if CLASS_OF[v] == -1 else 0 for v in range(256))
_ROWS = sum(1 << (64 * r) for r in range(8))  # int sum
_ALL_LANES = int.from_bytes(b"\x01" * 64, "little")
_NOT_COL0 = int.from_bytes(b"\x00" + b"\x01" * 7, "little") * _ROWS
_NOT_COL7 = int.from_bytes(b"\x01" * 7 + b"\x00", "little") * _ROWS


def edge_cells(grid: Grid, t: int) -> int:
    """Count the coarse cells of tile t that are occupied with a free 4-neighbour inside t."""
    # One byte lane per cell (cell i at bits 8i..8i+7, value 0/1): shifting by 8 bits moves
    # one cell along x, by 64 bits one row along y; the column masks stop wrap-around.
    block = grid.coarse[t * 64:t * 64 + 64]
    occ = int.from_bytes(block.translate(_OCC_LANE), "little")
    if not occ:
        return 0
    free = int.from_bytes(block.translate(_FREE_LANE), "little")
    near = (((free >> 8) & _NOT_COL7) | ((free << 8) & _NOT_COL0)
            | (free >> 64) | ((free << 64) & _ALL_LANES))
    return (occ & near).bit_count()


def refinement_trigger(grid: Grid, touched: set[int], persist: dict[int, int]) -> list[int]:
    """Step 4 of the brief: update `persist` for the touched tiles; refine; return new R ids.

    `persist` is the robot's local state (tile id -> consecutive edgy ticks); tiles already in
    R are skipped, which changes nothing observable because only tiles outside R can join.
    """
    joined: list[int] = []
    for t in sorted(touched):
        if grid.in_r[t]:
            continue
        if edge_cells(grid, t) >= ATOP_REFINE_EDGE_CELLS:
            p = persist.get(t, 0) + 1
            persist[t] = p
            if p >= ATOP_REFINE_PERSIST_TICKS:
                grid.refine(t)
                joined.append(t)
        else:
            persist.pop(t, None)
    return joined
