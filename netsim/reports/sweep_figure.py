"""The aggregated figure of a sweep: one row of panels per y column, one panel per x column.

With `bound`, each y that has a lower bound in the runs (docs/metrics.md, "What the contacts
allow") draws it beside the measurement: `consensus_time_s` and `state_consensus_time_s`
against `consensus_lower_bound_s`, `update_latency_pXX_s` against
`update_latency_bound_pXX_s`, a consensus time also against its bytes part
`consensus_bytes_bound_s` (decision 0937); the `measured_B_s` panel of a consensus time
also draws the (n - 1) * B flooding bound of a B-connected graph. A note under the panels
explains each bound drawn and, when consensus_time_s is drawn, its resolution (the
map-sampling period).
A run missing a y ("never") is a red triangle at the settle window it had (the value is
above it), counted in the panel's title with the runs' own reason; a y missing in every run
is a warning on stderr and written across its panel. A run without the x (no measured B:
its contacts never connected the robots) is counted in the title.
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
import pandas as pd  # noqa: E402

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
#: y column -> further bounds drawn beside its lower bound (parts of it, each explained)
PART_BOUNDS_OF = {
    "consensus_time_s": ("consensus_bytes_bound_s",),
    "state_consensus_time_s": ("consensus_bytes_bound_s",),
}
#: bound column -> (marker, colour, what its legend entry says)
BOUND_STYLE = {
    "consensus_lower_bound_s": ("x", "dimgrey", "largest of flooding, records, bytes"),
    "consensus_bytes_bound_s": ("+", "tab:purple", "lacking record bytes over bytes a frame holds"),
    "update_latency_bound_p50_s": ("x", "dimgrey", "p50 of each update's foremost journey"),
    "update_latency_bound_p95_s": ("x", "dimgrey", "p95 of each update's foremost journey"),
    "update_latency_bound_max_s": ("x", "dimgrey", "max of each update's foremost journey"),
}
#: the point columns a "never" marker is drawn at: the settle window the run had
RUN_END, SETTLE = "sim_s", "settle_s"
#: symmetric-log y below this many seconds is linear: bounds of 10 ms and times of 60 s share
#: a panel, and a consensus time of 0 (agreed at the settle start) still has a place
SYMLOG_LINEAR_S = 0.01
BOUND_NOTE = (
    "Crosses (x): each run's lower bound from its own delivered frames, the largest of "
    "flooding whole states over every delivered frame (foremost journeys), one record per "
    "lacking tile, and (+) the bytes bound: the record bytes the most-lacking robot lacks "
    "at the settle start over the record bytes a frame holds (decision 0937); no "
    "dissemination policy can do better on those contacts. Consensus times count from "
    "run.settle_s.")
#: added when a run without a value is drawn as a "never" triangle
NEVER_NOTE = (
    " Red triangles: runs that never agreed (never reached the metric), drawn at the "
    "settle window they had (consensus) or the panel's top: the true value is above it.")
#: added when a consensus panel against measured B draws the (n - 1) B line
FLOOD_NOTE = (
    " Dotted: (n - 1) x B, the longest a state can take to flood n robots when every "
    "window of B s holds a connected contact graph (one more robot per window): the "
    "worst case over such graphs, not a bound on one run.")
#: added when consensus_time_s is drawn: its resolution is the map-sampling period
SAMPLED_NOTE = (
    " consensus_time_s is read at the map samples (sample_every_s), so it is a multiple of "
    "the sampling period; state_consensus_time_s is exact to the tick.")
#: added when a panel's y axis is symmetric-log
SYMLOG_NOTE = f" y axes: symmetric log, linear below {SYMLOG_LINEAR_S:g} s."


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
    fig, axes = plt.subplots(len(ys), len(xs), figsize=(4.8 * len(xs), 4.2 * len(ys) + 0.8),
                             squeeze=False)
    robots = df["swarm.robots"] if "swarm.robots" in df.columns else df.get("robots")
    drew = {"bound": False, "flood": False, "never": False, "symlog": False}
    for row, y in enumerate(ys):
        yv = _column(df, y)
        empty = not np.isfinite(yv).any()
        if empty:
            why = _reason(df, y, ~np.isfinite(yv))
            print(f"warning: sweep figure: {y} has no value in any of the {len(df)} runs "
                  f"({why})", file=sys.stderr)
        bcols = [c for c in (BOUND_OF.get(y), *PART_BOUNDS_OF.get(y, ()))
                 if bound and c is not None and c in df.columns]
        for ax, x in zip(axes[row], xs, strict=True):
            _panel(ax, df, x, y, yv, bcols, robots, bound, drew)
            if empty:
                ax.text(0.5, 0.5, f"no {y} in any run:\n{_reason(df, y, ~np.isfinite(yv))}",
                        transform=ax.transAxes, ha="center", va="center", color="firebrick",
                        fontsize=9, wrap=True)
    note = ((BOUND_NOTE if drew["bound"] else "") + (NEVER_NOTE if drew["never"] else "")
            + (FLOOD_NOTE if drew["flood"] else ""))
    if "consensus_time_s" in ys and "consensus_time_s" in df.columns:
        note += SAMPLED_NOTE
    if drew["symlog"]:
        note += SYMLOG_NOTE
    note = note.strip()
    if note:
        fig.text(0.01, 0.005, note, fontsize=7, wrap=True, va="bottom")
    # One legend for the figure, under the panels: every panel's marks mean the same
    handles: dict[str, Any] = {}
    for ax in fig.axes:
        for h, label in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(label, h)
    # heights in inches over the figure's: the note's 4-6 lines of 7 pt, then the legend rows
    height_in = fig.get_size_inches()[1]
    width_in = fig.get_size_inches()[0]
    note_lines = 1 + len(note) * 7 * 0.6 / 72 // max(1.0, width_in - 0.3)
    bottom = (note_lines * 0.125 + 0.08) / height_in if note else 0.0
    legend_h = 0.0
    if handles:
        rows = -(-len(handles) // 2)
        legend_h = (rows * 0.17 + 0.08) / height_in
        fig.legend(list(handles.values()), list(handles), loc="lower center", ncol=2,
                   fontsize=7, frameon=False, bbox_to_anchor=(0.5, bottom))
    fig.tight_layout(rect=(0, bottom + legend_h, 1, 1))
    return fig


def _column(df: Any, name: str) -> Any:
    """Return a column as floats (NaN where missing; all NaN when the runs lack it)."""
    if name not in df.columns:
        return pd.Series(np.full(len(df), np.nan), index=df.index)
    return pd.to_numeric(df[name], errors="coerce").astype(float)


def _panel(ax: Any, df: Any, x: str, y: str, yv: Any, bcols: list[str], robots: Any,
           bound: bool, drew: dict[str, bool]) -> None:
    """Draw one panel: runs per swarm size, their means, bounds, "never" runs, the title."""
    xv = _column(df, x)
    ok = np.isfinite(xv) & np.isfinite(yv)
    groups = sorted(set(robots[np.isfinite(xv)])) if robots is not None else [None]
    colour = {n: f"C{k}" for k, n in enumerate(groups)}
    for n in groups:
        sel = ok & ((robots == n) if n is not None else True)
        ax.scatter(xv[sel], yv[sel], s=16, alpha=0.7, color=colour[n],
                   label=f"n = {n}" if n is not None else None)
        means = pd.Series(yv[sel].to_numpy(), index=xv[sel].to_numpy()).groupby(level=0).mean()
        if len(means) > 1:
            ax.plot(means.index, means.values, lw=1, color=colour[n])
    tops = [float(v) for v in yv[ok]]
    for bcol in bcols:
        bv = _column(df, bcol)
        bok = np.isfinite(xv) & np.isfinite(bv)
        if bok.any():
            marker, col, what = BOUND_STYLE.get(bcol, ("x", "dimgrey", "lower bound"))
            ax.scatter(xv[bok], bv[bok], marker=marker, s=22, color=col,
                       label=f"{bcol} (lower bound): {what}")
            tops += [float(v) for v in bv[bok]]
            drew["bound"] = True
    if (bound and x == "measured_B_s" and y.endswith("consensus_time_s")
            and robots is not None and np.isfinite(xv).any()):
        grid = np.linspace(0, float(xv[np.isfinite(xv)].max()) * 1.05, 50)
        for n in groups:
            if n is not None:
                ax.plot(grid, (int(n) - 1) * grid, ls=":", lw=1, color=colour[n])
        ax.plot([], [], ls=":", color="grey", label="(n - 1) B flooding bound")
        drew["flood"] = True
    never = ~np.isfinite(yv) & np.isfinite(xv)
    if never.any():
        at = _never_height(df, y, never, max(tops, default=1.0))
        ax.scatter(xv[never], at, marker="^", s=30, color="firebrick",
                   label="never: the value is above the triangle")
        tops += [float(v) for v in at]
        drew["never"] = True
    title = f"{y} vs {x}"
    if never.any():
        title += f"\n{int(never.sum())} of {len(df)} runs: {_reason(df, y, ~np.isfinite(yv))}"
    no_x = int((~np.isfinite(xv)).sum())
    if no_x:
        # measured_B_s is None when the delivered contacts never connect the robots
        title += f"\n{no_x} of {len(df)} runs have no {x} (not drawn)"
    ax.set_title(title, fontsize=8)
    positive = [v for v in tops if v > 0]
    if positive and max(positive) > 30 * max(min(positive), SYMLOG_LINEAR_S):
        ax.set_yscale("symlog", linthresh=SYMLOG_LINEAR_S)
        drew["symlog"] = True
    if positive:
        # the measurements and bounds set the scale, not the (n - 1) B lines beyond them
        ax.set_ylim(top=max(positive) * (3.0 if drew["symlog"] else 1.15))
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.grid(alpha=0.3)


def _never_height(df: Any, y: str, never: Any, top: float) -> Any:
    """Where a run without a value is drawn: its settle window (consensus) or the top."""
    if y.endswith("consensus_time_s") and RUN_END in df.columns:
        settle = _column(df, SETTLE).fillna(0.0) if SETTLE in df.columns else 0.0
        window = (_column(df, RUN_END) - settle)[never]
        return window.where(np.isfinite(window), top * 1.1)
    return pd.Series(np.full(int(never.sum()), top * 1.1), index=df.index[never])
