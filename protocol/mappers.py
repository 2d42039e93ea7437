"""One interface for turning beams into map evidence: `atop`, `bresenham` and `logodds`.

`Mapper.apply(state, beams) -> set[int]` applies one tick's beams, in order, to the mapper's
state and returns the ids of the tiles it touched (a tile is the unit PDE and the observers
work in; the blocks changed inside those tiles are in the grid's change masks). The grid
mappers write into a `Grid` (the lattice state, so every update is an inflation and sets
change masks); the log-odds baseline keeps its own float32 grid, `LogOddsMap`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
from netsim_protocol._generated import GEOMETRY_TILE_SIDE_CELLS
from netsim_protocol.atop import Beam, line, raycast, refinement_trigger
from netsim_protocol.errors import LocalProtocolError
from netsim_protocol.grid import Grid

SIDE = GEOMETRY_TILE_SIDE_CELLS

# OctoMap's defaults (Hornung et al. 2013): hit p=0.7, miss p=0.4, clamping 0.12..0.97.
LOGODDS_HIT = np.float32(0.85)
LOGODDS_MISS = np.float32(-0.4)
LOGODDS_MIN = np.float32(-2.0)
LOGODDS_MAX = np.float32(3.5)


class Mapper(ABC):
    """Turns a tick's beams into evidence in a mapper-specific state."""

    name: ClassVar[str]

    @abstractmethod
    def apply(self, state: Any, beams: Sequence[Beam]) -> set[int]:
        """Apply `beams` in order to `state`; return the ids of the tiles touched."""

    def new_state(self, tiles_x: int, tiles_y: int, refine_slots: int) -> Any:
        """Return a fresh state of this mapper's kind for tiles_x * tiles_y tiles."""
        return Grid(tiles_x, tiles_y, refine_slots)


class AtopMapper(Mapper):
    """ATOP-Raycast: carving with protection, endpoint lobes, then the refinement trigger.

    Holds `persist` (tile id -> consecutive edgy ticks), local and not part of the lattice,
    so use one instance per robot.
    """

    name = "atop"

    def __init__(self) -> None:
        self.persist: dict[int, int] = {}

    def apply(self, state: Grid, beams: Sequence[Beam]) -> set[int]:
        """Raycast the beams into the grid, then run the refinement trigger."""
        touched = raycast(state, beams)
        refinement_trigger(state, touched, self.persist)
        return touched


class BresenhamMapper(Mapper):
    """Plain Bresenham: free_pass on carved cells, +1 occ on the endpoint cell only."""

    name = "bresenham"

    def apply(self, state: Grid, beams: Sequence[Beam]) -> set[int]:
        """Raycast without lobes, protection or refinement."""
        return raycast(state, beams, lobes=False, protect=False, core_occ=1)


class LogOddsMap:
    """Float32 log-odds per coarse cell, [cy, cx]; `seen` marks cells ever updated."""

    __slots__ = ("tiles_x", "tiles_y", "logodds", "seen")

    def __init__(self, tiles_x: int, tiles_y: int) -> None:
        for name, value in (("tiles_x", tiles_x), ("tiles_y", tiles_y)):
            if not isinstance(value, int) or value < 1:
                raise LocalProtocolError(f"{name} must be an int >= 1, got {value!r}")
        self.tiles_x = tiles_x
        self.tiles_y = tiles_y
        shape = (tiles_y * SIDE, tiles_x * SIDE)
        self.logodds = np.zeros(shape, dtype=np.float32)
        self.seen = np.zeros(shape, dtype=bool)

    def classify(self) -> np.ndarray:
        """Int8 [cy, cx]: +1 occupied (log-odds > 0), -1 free, 0 never observed."""
        out = np.where(self.logodds > 0, 1, -1).astype(np.int8)
        out[~self.seen] = 0
        return out


class LogOddsMapper(Mapper):
    """OctoMap-style log-odds on the coarse cells, same rays as ATOP, endpoint cell only."""

    name = "logodds"

    def new_state(self, tiles_x: int, tiles_y: int, refine_slots: int) -> LogOddsMap:
        """Return a fresh log-odds map (refine_slots is unused: log-odds never refines)."""
        return LogOddsMap(tiles_x, tiles_y)

    def apply(self, state: LogOddsMap, beams: Sequence[Beam]) -> set[int]:
        """Miss on every carved cell, hit on the endpoint cell, clamped; beams in order."""
        lo = state.logodds
        h, w = lo.shape
        touched: set[int] = set()
        for beam in beams:
            cells = [(x, y) for x, y in line(beam.x0 >> 1, beam.y0 >> 1, beam.x1 >> 1,
                                             beam.y1 >> 1) if 0 <= x < w and 0 <= y < h]
            end = None
            if beam.hit and cells and cells[-1] == (beam.x1 >> 1, beam.y1 >> 1):
                end = cells.pop()
            if cells:
                xs = np.fromiter((c[0] for c in cells), dtype=np.intp, count=len(cells))
                ys = np.fromiter((c[1] for c in cells), dtype=np.intp, count=len(cells))
                lo[ys, xs] = np.clip(lo[ys, xs] + LOGODDS_MISS, LOGODDS_MIN, LOGODDS_MAX)
                state.seen[ys, xs] = True
                touched.update((y // SIDE) * state.tiles_x + x // SIDE for x, y in cells)
            if end is not None:
                x, y = end
                lo[y, x] = np.clip(lo[y, x] + LOGODDS_HIT, LOGODDS_MIN, LOGODDS_MAX)
                state.seen[y, x] = True
                touched.add((y // SIDE) * state.tiles_x + x // SIDE)
        return touched


MAPPERS: dict[str, type[Mapper]] = {
    "atop": AtopMapper,
    "bresenham": BresenhamMapper,
    "logodds": LogOddsMapper,
}
"""Mapper name (NodeConfig.mapper) -> class; instantiate one per robot."""


def make_mapper(name: str) -> Mapper:
    """Return a new mapper by name; raise LocalProtocolError naming the allowed names."""
    if name not in MAPPERS:
        raise LocalProtocolError(f"mapper must be one of {sorted(MAPPERS)}, got {name!r}")
    return MAPPERS[name]()
