"""A small test arena shared by the map-metric tests: walls, one thin pole, one thick block."""

from __future__ import annotations

import numpy as np

from netsim.world.arena import Arena


def walled_arena(side_cells: int, block_start: int) -> Arena:
    """A side x side arena at 1 cm: 2 cm walls, a 1 cm pole at cell (10, 10), an 8 x 8 block."""
    occ = np.zeros((side_cells, side_cells), dtype=bool)
    occ[:2, :] = occ[-2:, :] = True
    occ[:, :2] = occ[:, -2:] = True
    occ[10, 10] = True
    occ[block_start:block_start + 8, block_start:block_start + 8] = True
    return Arena(occ, 0.01)
