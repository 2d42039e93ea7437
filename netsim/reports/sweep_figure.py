"""The aggregated figure of a sweep: one row of panels per y column, one panel per x column.

With `bound`, each y that has a lower bound in the runs (docs/metrics.md, "What the contacts
allow") draws it beside the measurement: `consensus_time_s` and `state_consensus_time_s`
against `consensus_lower_bound_s`, `update_latency_pXX_s` against
`update_latency_bound_pXX_s`; the `measured_B_s` panel of a consensus time also draws the
(n - 1) * B flooding bound of a B-connected graph. A note under the panels explains each
bound drawn and, when consensus_time_s is drawn, its resolution (the map-sampling period).
A y that is missing in some runs is counted in the panel's title with the runs' own reason;
a y missing in every run is a warning on stderr and written across its panel.
`build_sweep_figure` returns the figure unsaved (tests read its texts).
"""

from __future__ import annotations

import sys
from collections import Counter
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

#: y column -> the column holding what the contacts allowed for it
BOUND_OF = {
    "consensus_time_s": "consensus_lower_bound_s",
    "state_consensus_time_s": "consensus_lower_bound_s",
    "update_latency_p50_s": "update_latency_bound_p50_s",
    "update_latency_p95_s": "update_latency_bound_p95_s",
    "update_latency_max_s": "update_latency_bound_max_s",
}
#: y column -> the column saying why it is missing
REASON_OF = {
    "consensus_time_s": "consensus_reason",
    "state_consensus_time_s": "state_consensus_reason",
    "update_latency_p50_s": "update_latency_reason",
    "update_latency_p95_s": "update_latency_reason",
    "update_latency_max_s": "update_latency_reason",
    "consensus_lower_bound_s": "consensus_bound_note",
    "update_latency_bound_p95_s": "update_latency_bound_reason",
}
BOUND_NOTE = (
    "grey x: the lower bound of each run, from its own delivered frames: flooding whole "
    "states over every delivered frame (foremost journeys) and, with a settle phase, the "
    "frames each robot must hear to receive one record per tile it lacks; no "
    "dissemination policy can do better on those contacts. Consensus times count from "
    "run.settle_s.")
#: added when a consensus panel against measured B draws the (n - 1) B line
FLOOD_NOTE = (
    " Dotted: (n - 1) x B, the longest a state can take to flood n robots when every "
    "window of B s holds a connected contact graph (one more robot per window): the "
    "worst case over such graphs, not a bound on one run.")
#: added when consensus_time_s is drawn: its resolution is the map-sampling period
SAMPLED_NOTE = (
    " consensus_time_s is read at the map samples (sample_every_s), so it is a multiple of "
    "the sampling period; state_consensus_time_s is exact to the tick.")


def _reason(df: Any, y: str, sel: Any) -> str:
    col = REASON_OF.get(y)
    if col is None or col not in df.columns:
        return "no value"
    reasons = [str(r).split(":")[0] for r in df.loc[sel, col] if isinstance(r, str)]
    if not reasons:
        return "no value"
    return Counter(reasons).most_common(1)[0][0]


def sweep_figure(df: Any, xs: tuple[str, ...], ys: tuple[str, ...] | str, bound: bool,
                 path: Path) -> Path:
    """Plot each y against each column of `xs` (one dot per run, the mean per x value)."""
    fig = build_sweep_figure(df, xs, ys, bound)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def build_sweep_figure(df: Any, xs: tuple[str, ...], ys: tuple[str, ...] | str,
                       bound: bool) -> Any:
    """Return the matplotlib figure of `sweep_figure` (its texts are what a reader sees)."""
    ys = (ys,) if isinstance(ys, str) else tuple(ys)
    xs = tuple(x for x in xs if x in df.columns) or ("seed",)
    fig, axes = plt.subplots(len(ys), len(xs), figsize=(4.6 * len(xs), 4.0 * len(ys) + 0.6),
                             squeeze=False)
    robots = df["swarm.robots"] if "swarm.robots" in df.columns else df.get("robots")
    drew_bound = drew_flood = False
    for row, y in enumerate(ys):
        yv = (df[y].astype(float) if y in df.columns else
              np.full(len(df), np.nan))
        empty = not np.isfinite(yv).any()
        if empty:
            why = _reason(df, y, ~np.isfinite(yv))
            print(f"warning: sweep figure: {y} has no value in any of the {len(df)} runs "
                  f"({why})", file=sys.stderr)
        bcol = BOUND_OF.get(y)
        bv = df[bcol].astype(float) if bound and bcol in df.columns else None
        for ax, x in zip(axes[row], xs, strict=True):
            xv = df[x].astype(float)
            ok = np.isfinite(xv) & np.isfinite(yv)
            groups = sorted(set(robots[np.isfinite(xv)])) if robots is not None else [None]
            for n in groups:
                sel = ok & ((robots == n) if n is not None else True)
                label = f"n = {n}" if n is not None else None
                ax.scatter(xv[sel], yv[sel], s=14, alpha=0.6, label=label)
                means = (df[sel].assign(_x=xv[sel], _y=yv[sel]).groupby("_x")["_y"]
                         .mean().sort_index())
                if len(means) > 1:
                    ax.plot(means.index, means.values, lw=1)
            if bv is not None:
                bok = np.isfinite(xv) & np.isfinite(bv)
                if bok.any():
                    ax.scatter(xv[bok], bv[bok], marker="x", s=18, color="grey",
                               label=f"{bcol} (lower bound)")
                    drew_bound = True
            if (bound and x == "measured_B_s" and y.endswith("consensus_time_s")
                    and robots is not None and np.isfinite(xv).any()):
                grid = np.linspace(0, float(xv[np.isfinite(xv)].max()) * 1.05, 50)
                for n in groups:
                    if n is not None:
                        ax.plot(grid, (int(n) - 1) * grid, ls=":", lw=1, color="grey")
                ax.plot([], [], ls=":", color="grey", label="(n - 1) B flooding bound")
                drew_flood = True
            missing = int((~np.isfinite(yv) & np.isfinite(xv)).sum())
            title = f"{y} vs {x}"
            if missing:
                title += f"\n{missing} of {len(df)} runs: {_reason(df, y, ~np.isfinite(yv))}"
            ax.set_title(title, fontsize=9)
            if empty:
                ax.text(0.5, 0.5, f"no {y} in any run:\n{_reason(df, y, ~np.isfinite(yv))}",
                        transform=ax.transAxes, ha="center", va="center", color="firebrick",
                        fontsize=9, wrap=True)
            ax.set_xlabel(x)
            ax.set_ylabel(y)
            ax.grid(alpha=0.3)
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=7)
    note = (BOUND_NOTE if drew_bound else "") + (FLOOD_NOTE if drew_flood else "")
    if "consensus_time_s" in ys and "consensus_time_s" in df.columns:
        note += SAMPLED_NOTE
    note = note.strip()
    if note:
        fig.text(0.01, 0.005, note, fontsize=7, wrap=True, va="bottom")
    # the note's lines need more of a short figure's height
    fig.tight_layout(rect=(0, min(0.2, 0.1 / len(ys)) if note else 0, 1, 1))
    return fig
