"""The arena registry: `arena.kind` -> its builder, read by the scenario, the CLI and the docs.

Adding an arena is one module (its builder) plus one entry in `ARENAS`; `build_arena` and the
scenario's allowed kinds follow from it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from netsim.engine.rng import Streams
from netsim.errors import UsageError
from netsim.world.arena import (
    Arena,
    lab_hall_arena,
    open_arena,
    randomized_clutter_arena,
    tabletop_arena,
)
from netsim.world.rosmap import DEFAULT_MAP_LOADER, load_ros_map


@dataclass(frozen=True, slots=True)
class ArenaParams:
    """The scenario's [arena] numbers a builder may read (each builder reads its own)."""

    width_m: float = 3.0
    height_m: float = 3.0
    obstacles: int = 12
    thin_obstacles: int = 6
    map_path: str = ""
    map_m_per_px: float = 0.0
    map_loader: str = DEFAULT_MAP_LOADER


ArenaBuilder = Callable[[int | Streams, ArenaParams], Arena]

ARENAS: dict[str, ArenaBuilder] = {
    "randomized_clutter": lambda seed, p: randomized_clutter_arena(
        seed, p.width_m, p.height_m, p.obstacles, p.thin_obstacles),
    "tabletop": lambda seed, p: tabletop_arena(),
    "lab_hall": lambda seed, p: lab_hall_arena(),
    "open": lambda seed, p: open_arena(p.width_m, p.height_m),
    "map": lambda seed, p: load_ros_map(p.map_path, resolution_m=p.map_m_per_px or None,
                                        loader=p.map_loader),
}
"""Arena kind (the scenario's ``arena.kind``) -> builder ``(seed or streams, params)``."""


def build_arena(kind: str, seed: int | Streams = 0, *, width_m: float = 3.0,
                height_m: float = 3.0, obstacles: int = 12, thin_obstacles: int = 6,
                map_path: str = "", map_m_per_px: float = 0.0,
                map_loader: str = DEFAULT_MAP_LOADER) -> Arena:
    """Build an arena by the scenario's ``arena.kind``.

    Args:
        kind: a key of `ARENAS`: randomized_clutter, tabletop, lab_hall, open or map.
        seed: seed of the procedural arena (only randomized_clutter uses it).
        width_m: size of randomized_clutter/open.
        height_m: size of randomized_clutter/open.
        obstacles: solid blocks of randomized_clutter.
        thin_obstacles: thin features of randomized_clutter.
        map_path: ROS map_server YAML (kind = map).
        map_m_per_px: rescale of the map; 0 keeps the map's own resolution.
        map_loader: whose pixel semantics the map is read with: nav2 or map_server.
    """
    builder = ARENAS.get(kind)
    if builder is None:
        raise UsageError(f"arena.kind = {kind!r}; allowed: {', '.join(ARENAS)}")
    return builder(seed, ArenaParams(width_m, height_m, obstacles, thin_obstacles, map_path,
                                     map_m_per_px, map_loader))
