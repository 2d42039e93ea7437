"""The map limit of a run, checked before anything runs or is written (decision 0886).

Every robot's map covers the whole arena in tiles of 8 x 8 coarse cells (0.16 m at 2 cm
cells), and a tile id is a u16 on the wire: a map holds at most 65,535 tiles (about 1,677 m^2,
e.g. 40.96 m x 40.96 m). A larger arena cannot run at its scale. `check_arena_config` refuses
a procedural arena from the scenario's numbers, before the raster is drawn; `check_arena`
refuses a loaded map (after `arena.region` cut it), naming the limit, the largest region of
the same shape that fits and, for a map file, the largest `arena.map_m_per_px` at which the
whole map fits. `cut_region` runs a rectangle of a large map instead.

All arithmetic here is on integers or decides a message only; nothing on the run path.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from netsim_protocol._generated import GEOMETRY_MAX_TILES

from netsim.errors import UsageError
from netsim.metrics.truth import TILE_M, map_tiles
from netsim.world.arena import Arena

#: Tiles one map holds: tile ids are u16 on the wire (the spec's geometry.max_tiles).
MAX_TILES = GEOMETRY_MAX_TILES

#: Arena kinds whose size the scenario's width_m and height_m give.
_SIZED_KINDS = ("randomized_clutter", "open")


def tiles_of(width_m: float, height_m: float) -> tuple[int, int]:
    """Return (tiles_x, tiles_y) of the map over an extent, exactly as the run sizes it."""
    return map_tiles(_Extent(width_m, height_m))  # type: ignore[arg-type]


class _Extent:
    """What map_tiles reads of an arena: its extent."""

    __slots__ = ("width_m", "height_m")

    def __init__(self, width_m: float, height_m: float) -> None:
        self.width_m = width_m
        self.height_m = height_m


def largest_fit(tiles_x: int, tiles_y: int) -> tuple[int, int]:
    """Return the largest tiles_x' x tiles_y' <= MAX_TILES within (tiles_x, tiles_y), of its aspect.

    The first row count from the top whose widest fitting width is at least as wide, relative
    to its height, as the whole map (integers only): a region of the map's own shape.
    """
    for ty in range(min(tiles_y, MAX_TILES), 0, -1):
        tx = min(tiles_x, MAX_TILES // ty)
        if tx * tiles_y >= tiles_x * ty:
            return tx, ty
    return min(tiles_x, MAX_TILES), 1


def _floor_3(value: float) -> float:
    """Round value > 0 down to 3 significant digits (advice that must still fit)."""
    scale = 1.0
    while value * scale < 100.0:
        scale *= 10.0
    while value * scale >= 1000.0:
        scale /= 10.0
    return math.floor(value * scale) / scale


def largest_m_per_px(px_x: int, px_y: int) -> float:
    """Return the largest metres per pixel (3 digits, down) at which a px_x x px_y map fits."""
    best = max(min((MAX_TILES // ty) * TILE_M / px_x, ty * TILE_M / px_y)
               for ty in range(1, MAX_TILES + 1))
    r = _floor_3(best)
    while math.prod(tiles_of(px_x * r, px_y * r)) > MAX_TILES:
        r = _floor_3(r * 0.999)  # a float edge: step down until it fits
    return r


def _too_large(what: str, width_m: float, height_m: float) -> tuple[str, tuple[float, float]]:
    """Return the refusal's first half and the largest fitting extent in metres (cm, down)."""
    tx, ty = tiles_of(width_m, height_m)
    fx, fy = largest_fit(tx, ty)
    fit_w = math.floor(fx * TILE_M * 100 + 1e-6) / 100
    fit_h = math.floor(fy * TILE_M * 100 + 1e-6) / 100
    text = (f"{what}: {width_m:g} m x {height_m:g} m needs {tx} x {ty} = {tx * ty:,} tiles of "
            f"{TILE_M:g} m; a map holds at most {MAX_TILES:,} tiles (u16 tile ids on the wire)")
    return text, (fit_w, fit_h)


def check_arena_config(cfg: Any) -> None:
    """Refuse a scenario whose arena cannot fit, from its numbers (no raster is built).

    Raises:
        UsageError: a procedural arena beyond MAX_TILES (naming the largest size that fits),
            or `arena.region` on an arena that is not a map file.
    """
    a = cfg.arena
    if a.region is not None and a.kind != "map":
        raise UsageError(f"arena.region: applies to kind = 'map' (a map file), got kind = "
                         f"{a.kind!r}; for {a.kind} set the size itself")
    if a.kind in _SIZED_KINDS:
        tx, ty = tiles_of(a.width_m, a.height_m)
        if tx * ty > MAX_TILES:
            text, (w, h) = _too_large(f"arena.width_m x arena.height_m of {a.kind}",
                                      a.width_m, a.height_m)
            raise UsageError(f"{text}; allowed: at most {w:g} m x {h:g} m of this shape "
                             f"(e.g. --set arena.width_m={w:g} --set arena.height_m={h:g})")


def cut_region(arena: Arena, region: tuple[float, float, float, float]) -> Arena:
    """Cut the part of `arena` inside region = (x0, y0, x1, y1), metres in the arena's frame.

    The cut starts at the raster cell holding (x0, y0) and holds whole cells, never wider or
    taller than the region. Cells outside it are gone (the world counts them as blocked).

    Raises:
        UsageError: a region outside the arena's extent, narrower than one cell, or without
            free space.
    """
    x0, y0, x1, y1 = region
    ox, oy = arena.origin_m
    res = arena.resolution_m
    ex1, ey1 = ox + arena.width_m, oy + arena.height_m
    tol = 1e-9 * max(1.0, abs(ox), abs(oy), abs(ex1), abs(ey1))
    if x0 < ox - tol or y0 < oy - tol or x1 > ex1 + tol or y1 > ey1 + tol:
        raise UsageError(f"arena.region = [{x0:g}, {y0:g}, {x1:g}, {y1:g}]: outside the "
                         f"arena {arena.name}; allowed: within [{ox:g}, {oy:g}, {ex1:g}, "
                         f"{ey1:g}] (metres)")
    ny, nx = arena.shape
    ix0 = min(nx - 1, max(0, int(np.floor((x0 - ox) / res + 1e-9))))
    iy0 = min(ny - 1, max(0, int(np.floor((y0 - oy) / res + 1e-9))))
    ix1 = min(nx, ix0 + int(np.floor((x1 - x0) / res + 1e-9)))
    iy1 = min(ny, iy0 + int(np.floor((y1 - y0) / res + 1e-9)))
    if ix1 <= ix0 or iy1 <= iy0:
        raise UsageError(f"arena.region = [{x0:g}, {y0:g}, {x1:g}, {y1:g}]: narrower than "
                         f"one cell of the arena ({res:g} m)")
    known = arena.known
    assert known is not None  # Arena fills it
    try:
        return Arena(arena.occupancy[iy0:iy1, ix0:ix1], res,
                     (ox + ix0 * res, oy + iy0 * res),
                     f"{arena.name}, region [{x0:g}, {y0:g}, {x1:g}, {y1:g}] m",
                     known[iy0:iy1, ix0:ix1])
    except UsageError as exc:
        raise UsageError(f"arena.region = [{x0:g}, {y0:g}, {x1:g}, {y1:g}]: {exc}") from None


def check_arena(arena: Arena, cfg: Any) -> None:
    """Refuse an arena (a loaded map, after its region) beyond MAX_TILES.

    Raises:
        UsageError: naming the limit, the largest region of the arena's shape that fits and,
            for a whole map file, the largest arena.map_m_per_px at which it fits.
    """
    tx, ty = map_tiles(arena)
    if tx * ty <= MAX_TILES:
        return
    a = cfg.arena
    if a.region is not None:
        what = f"arena.region = [{', '.join(f'{v:g}' for v in a.region)}] of {arena.name}"
    else:
        what = f"arena {arena.name}"
    text, (w, h) = _too_large(what, arena.width_m, arena.height_m)
    ox, oy = arena.origin_m
    advice = (f"run a region of at most {w:g} m x {h:g} m, e.g. --set 'arena.region=[{ox:g}, "
              f"{oy:g}, {ox + w:g}, {oy + h:g}]' (metres, the map's frame)")
    if a.kind == "map" and a.region is None:
        ny, nx = arena.shape
        file_scale = arena.resolution_m
        r = largest_m_per_px(nx, ny)
        advice += (f", or rescale the whole map to --set arena.map_m_per_px={r:g} or less "
                   f"(now {file_scale:g} m/px)")
    raise UsageError(f"{text}; {advice}")
