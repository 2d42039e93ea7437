"""The one style of netsim's run figures.

Saving with everything inside the canvas, the map colours and their legend, and cropping a
map to the part the metrics evaluate.

Every figure of `figures.py` and `compare.py` is saved through `save`, whose tight bounding
box keeps titles, labels and legends inside the image (a fixed figure size clipped long
titles, issue 16). Decision 0851.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # files only, never a window

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

DPI = 110
# free (white), unknown (grey), occupied (black): class rasters hold -1, 0, 1
CLASS_COLOURS = ("#ffffff", "#9e9e9e", "#111111")
CLASS_NAMES = ("free", "unknown", "occupied")
CLASS_CMAP = ListedColormap(list(CLASS_COLOURS))


def save(fig: Any, path: Path) -> Path:
    """Save with a tight bounding box (nothing clipped), then close the figure."""
    fig.savefig(path, dpi=DPI, bbox_inches="tight", pad_inches=0.15)
    plt.close(fig)
    return path


def class_legend(fig: Any, ncol: int = 3) -> None:
    """Add the free / unknown / occupied legend under the figure."""
    handles = [Patch(facecolor=c, edgecolor="#555555", label=n)
               for c, n in zip(CLASS_COLOURS, CLASS_NAMES, strict=True)]
    fig.legend(handles=handles, loc="lower center", ncol=ncol, frameon=False,
               bbox_to_anchor=(0.5, -0.02), fontsize=9)


def crop_box(mask: np.ndarray | None, margin: int = 2) -> tuple[slice, slice]:
    """Return the rows and columns of `mask`'s True cells plus a margin (all if empty/None).

    A real map (a ROS map_server image) is mostly unknown space around the building; its
    figures show the evaluated part only.
    """
    if mask is None:
        return slice(None), slice(None)
    m = np.asarray(mask, dtype=bool)
    if m.ndim != 2 or not m.any():
        return slice(None), slice(None)
    rows, cols = np.flatnonzero(m.any(axis=1)), np.flatnonzero(m.any(axis=0))
    return (slice(max(0, int(rows[0]) - margin), int(rows[-1]) + margin + 1),
            slice(max(0, int(cols[0]) - margin), int(cols[-1]) + margin + 1))
