"""ATOP-Raycast: Bresenham carving, endpoint diffusion, thin-obstacle protection, refinement.

Implements docs/design-brief.md "ATOP raycast" exactly; the C twin must match byte for byte.
The plain `bresenham` baseline is the same raycast with lobes, protection and refinement off.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

from protocol._generated import (
    ATOP_ENDPOINT_CORE_OCC,
    ATOP_ENDPOINT_LOBE_OCC,
    ATOP_FREE_PASS,
    ATOP_PROTECT_OCC,
    ATOP_REFINE_EDGE_CELLS,
    ATOP_REFINE_PERSIST_TICKS,
    GEOMETRY_COUNTER_MAX,
)
from protocol.errors import LocalProtocolError
from protocol.grid import CLASS_OF, FINE_OF_COARSE, Grid, fine_index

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
_OCC_ADD = {1: OCC_ADD1, 2: OCC_ADD2}


def _occ_table(k: int) -> bytes:
    if k not in _OCC_ADD:
        cap = GEOMETRY_COUNTER_MAX
        _OCC_ADD[k] = bytes((min(cap, (v >> 4) + k) << 4) | (v & 15) for v in range(256))
    return _OCC_ADD[k]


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
    protect_occ = ATOP_PROTECT_OCC if protect else GEOMETRY_COUNTER_MAX + 1
    free_add = FREE_ADD
    core_add = _occ_table(core_occ)
    lobe_add = _occ_table(lobe_occ)
    touched: set[int] = set()
    for beam in beams:
        cx1, cy1 = beam.x1 >> 1, beam.y1 >> 1
        cells = list(line(beam.x0 >> 1, beam.y0 >> 1, cx1, cy1))
        if beam.hit:
            cells.pop()
        # 2. free carving
        for cx, cy in cells:
            if not (0 <= cx < w and 0 <= cy < h):
                continue
            t = (cy >> 3) * tx_n + (cx >> 3)
            touched.add(t)
            i = (cy & 7) * 8 + (cx & 7)
            if stored[t]:
                fine = fine_store[t]
                for f in FINE_OF_COARSE[i]:
                    v = fine[f]
                    if (v >> 4) < protect_occ:
                        set_fine(t, f, free_add[v])
            else:
                v = coarse[t * 64 + i]
                if (v >> 4) < protect_occ:
                    set_coarse(t, i, free_add[v])
        if not beam.hit:
            continue
        # 3. endpoint: targets are ("c", tile, cell) or ("f", tile, fine offset), once each.
        targets: dict[tuple[str, int, int], bytes] = {}
        if 0 <= cx1 < w and 0 <= cy1 < h and stored[(cy1 >> 3) * tx_n + (cx1 >> 3)]:
            fx, fy = beam.x1, beam.y1
            t = (cy1 >> 3) * tx_n + (cx1 >> 3)
            targets[("f", t, fine_index(fx & 15, fy & 15))] = core_add
            if lobes:
                for ny in (fy - 1, fy, fy + 1):
                    for nx in (fx - 1, fx, fx + 1):
                        if (nx == fx and ny == fy) or not (0 <= nx < 2 * w and 0 <= ny < 2 * h):
                            continue
                        lt = (ny >> 4) * tx_n + (nx >> 4)
                        if stored[lt]:
                            key = ("f", lt, fine_index(nx & 15, ny & 15))
                        else:
                            key = ("c", lt, ((ny >> 1) & 7) * 8 + ((nx >> 1) & 7))
                        targets.setdefault(key, lobe_add)
        else:
            if 0 <= cx1 < w and 0 <= cy1 < h:
                t = (cy1 >> 3) * tx_n + (cx1 >> 3)
                targets[("c", t, (cy1 & 7) * 8 + (cx1 & 7))] = core_add
            if lobes:
                for ny in (cy1 - 1, cy1, cy1 + 1):
                    for nx in (cx1 - 1, cx1, cx1 + 1):
                        if (nx == cx1 and ny == cy1) or not (0 <= nx < w and 0 <= ny < h):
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
    return touched


def edge_cells(grid: Grid, t: int) -> int:
    """Coarse cells of tile t that are occupied with a free 4-neighbour inside t."""
    base = t * 64
    cls = [CLASS_OF[v] for v in grid.coarse[base:base + 64]]
    n = 0
    for i in range(64):
        if cls[i] != 1:
            continue
        x, y = i & 7, i >> 3
        if ((x > 0 and cls[i - 1] == -1) or (x < 7 and cls[i + 1] == -1)
                or (y > 0 and cls[i - 8] == -1) or (y < 7 and cls[i + 8] == -1)):
            n += 1
    return n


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
