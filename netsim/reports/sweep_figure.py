"""The aggregated figure of a sweep: one panel per x column, y against it, over all seeds."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def sweep_figure(df: Any, xs: tuple[str, ...], y: str, bound: bool, path: Path) -> Path:
    """Plot `y` against each column of `xs` (one dot per run, the mean per x value).

    With `bound`, the panel of `measured_B_s` also draws the B-connectivity bound
    y = (n - 1) * B for every robot count n in the data. Runs whose `y` is missing (e.g.
    consensus never reached) are counted in the panel title.
    """
    xs = tuple(x for x in xs if x in df.columns) or ("seed",)
    fig, axes = plt.subplots(1, len(xs), figsize=(4.6 * len(xs), 4.0), squeeze=False)
    yv = df[y].astype(float) if y in df.columns else np.full(len(df), np.nan)
    robots = df["swarm.robots"] if "swarm.robots" in df.columns else df.get("robots")
    for ax, x in zip(axes[0], xs, strict=True):
        xv = df[x].astype(float)
        ok = np.isfinite(xv) & np.isfinite(yv)
        groups = sorted(set(robots[ok])) if robots is not None else [None]
        for n in groups:
            sel = ok & ((robots == n) if n is not None else True)
            label = f"n = {n}" if n is not None else None
            ax.scatter(xv[sel], yv[sel], s=14, alpha=0.6, label=label)
            means = (
                df[sel].assign(_x=xv[sel], _y=yv[sel]).groupby("_x")["_y"].mean().sort_index()
            )
            if len(means) > 1:
                ax.plot(means.index, means.values, lw=1)
        if bound and x == "measured_B_s" and robots is not None and ok.any():
            grid = np.linspace(0, float(xv[ok].max()) * 1.05, 50)
            for n in groups:
                if n is not None:
                    ax.plot(grid, (int(n) - 1) * grid, ls="--", lw=1, color="grey")
            ax.plot([], [], ls="--", color="grey", label="(n - 1) B bound")
        missing = int((~np.isfinite(yv) & np.isfinite(xv)).sum())
        ax.set_title(f"{y} vs {x}" + (f" ({missing} runs: never)" if missing else ""))
        ax.set_xlabel(x)
        ax.set_ylabel(y)
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
