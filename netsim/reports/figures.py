"""Figures of one run: maps, disagreement, the four holistic curves, the contact graph, a GIF.

Every figure is drawn from a `netsim.runs.engine_run.RunResult` (duck-typed: `truth.cls`, `maps`,
`timeseries`, `contact_graph`, `trajectory`, `arena`), with the Agg backend, into files.
Class rasters use 1 = occupied, -1 = free, 0 = unknown.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # files only, never a window

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from netsim.reports.figure_style import CLASS_CMAP, class_legend, crop_box, save  # noqa: E402


def _show_classes(ax: Any, cls: np.ndarray, title: str) -> None:
    ax.imshow(np.asarray(cls) + 1, cmap=CLASS_CMAP, vmin=0, vmax=2, origin="lower",
              interpolation="nearest")
    ax.set_title(title)
    ax.set_xticks([])
    ax.set_yticks([])


def union_map(maps: list[np.ndarray]) -> np.ndarray:
    """Occupied if any robot says occupied, else free if any says free, else unknown."""
    stack = np.stack(maps)
    out = np.zeros(stack.shape[1:], dtype=np.int8)
    out[(stack == -1).any(axis=0)] = -1
    out[(stack == 1).any(axis=0)] = 1
    return out


def disagreement_map(maps: list[np.ndarray]) -> np.ndarray:
    """Per cell, how many robots differ from the most common class there."""
    stack = np.stack(maps).astype(np.int16)
    counts = np.stack([(stack == c).sum(axis=0) for c in (-1, 0, 1)])
    return (len(maps) - counts.max(axis=0)).astype(np.int16)


def _eval_mask(result: Any) -> np.ndarray | None:
    mask = getattr(getattr(result, "truth", None), "eval_mask", None)
    return None if mask is None else np.asarray(mask, dtype=bool)


def maps_figure(result: Any, path: Path) -> Path:
    """Ground truth beside robot 0's merged map and the union of every robot's map.

    Cropped to the evaluated cells (a real map's unknown surroundings are left out), with
    the class legend under the panels.
    """
    box = crop_box(_eval_mask(result))
    fig, axes = plt.subplots(1, 3, figsize=(12, 4.6))
    _show_classes(axes[0], np.asarray(result.truth.cls)[box], "ground truth")
    _show_classes(axes[1], np.asarray(result.maps[0])[box], "robot 0 (its merged map)")
    _show_classes(axes[2], union_map(result.maps)[box], f"union of {len(result.maps)} robots")
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    class_legend(fig)
    return save(fig, path)


def _disagreement_and_mask(result: Any) -> tuple[np.ndarray, np.ndarray]:
    d = disagreement_map(result.maps)
    mask = _eval_mask(result)
    if mask is None or mask.shape != d.shape:
        mask = np.ones(d.shape, dtype=bool)
    return d, mask


def disagreement_counts(result: Any) -> tuple[int, int]:
    """Return the cells where robots disagree, (inside, outside) the evaluation mask.

    Inside is what the summary's `disagreement_final` counts at the last sample.
    """
    d, mask = _disagreement_and_mask(result)
    return int(((d > 0) & mask).sum()), int(((d > 0) & ~mask).sum())


def disagreement_figure(result: Any, path: Path) -> Path:
    """Per-cell count of robots whose class differs from the majority.

    The title counts the cells inside the evaluation mask, the summary's
    `disagreement_final`; cells outside it are drawn hatched grey and counted apart.
    """
    d, mask = _disagreement_and_mask(result)
    box = crop_box(mask)
    inside, outside = disagreement_counts(result)
    fig, ax = plt.subplots(figsize=(5.5, 4.8))
    shown = np.ma.masked_where(~mask, d)[box]
    im = ax.imshow(shown, origin="lower", cmap="magma", interpolation="nearest",
                   vmin=0, vmax=max(1, len(result.maps) - 1))
    ax.set_facecolor("#cfcfcf")  # outside the evaluation mask
    s = getattr(result, "summary", {}) or {}
    if "consensus_time_s" in s:  # the run's consensus, or why there is none
        c = s["consensus_time_s"]
        since = " after settle" if s.get("settle_s") is not None else ""
        line = (f"consensus {c:g} s{since}" if c is not None
                else f"no consensus: {s.get('consensus_reason', 'never reached')}")
        bound = s.get("consensus_lower_bound_s")
        line += f"; contacts allowed {bound:g} s" if bound is not None else ""
        ax.set_xlabel(line, fontsize=8, wrap=True)
    title = f"robots disagreeing with the majority:\n{inside:,} cells in the evaluation mask"
    if outside:
        title += f" (+{outside:,} outside it, grey)"
    ax.set_title(title, fontsize=10)
    ax.set_xticks([])
    ax.set_yticks([])
    from matplotlib.ticker import MaxNLocator

    bar = fig.colorbar(im, ax=ax, label="robots that differ from the majority")
    bar.locator = MaxNLocator(integer=True)  # a count of robots
    bar.update_ticks()
    fig.tight_layout()
    return save(fig, path)


def curves_figure(timeseries: Any, path: Path, label: str = "") -> Path:
    """Plot the paper's holistic evaluation: IoU, disagreement, bytes on air, energy over time."""
    ts = timeseries
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    panels = [
        ("iou", "(a) IoU", "IoU"),
        ("disagreement", "(b) disagreement", "differing cells"),
        ("bytes_on_air", "(c) communication load", "bytes on air (cumulative)"),
        ("energy_j", "(d) energy", "energy used (J)"),
    ]
    for ax, (col, title, ylabel) in zip(axes.flat, panels, strict=True):
        if col in ts.columns and len(ts):
            ax.plot(ts["t_s"], ts[col], label=label or None)
        ax.set_title(title)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("time (s)")
    if label and len(ts):
        axes[0][0].legend(fontsize=8)
    fig.tight_layout()
    return save(fig, path)


def contact_graph_figure(result: Any, path: Path) -> Path:
    """Draw the union of all contacts (width ~ frames delivered) at final robot positions."""
    import networkx as nx

    g = result.contact_graph
    traj = np.asarray(result.trajectory)
    if traj.ndim == 3 and len(traj):
        pos = {i: (float(traj[-1, i, 0]), float(traj[-1, i, 1])) for i in range(traj.shape[1])}
    else:
        pos = nx.circular_layout(g)
    weights = [d.get("weight", 1) for _, _, d in g.edges(data=True)]
    wmax = max(weights) if weights else 1
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    nx.draw_networkx_nodes(g, pos, ax=ax, node_size=120, node_color="#1f77b4")
    nx.draw_networkx_edges(g, pos, ax=ax, width=[0.3 + 3.0 * w / wmax for w in weights],
                           alpha=0.6)
    nx.draw_networkx_labels(g, pos, ax=ax, font_size=7, font_color="white")
    ax.set_title(f"contact graph: {g.number_of_nodes()} robots, {g.number_of_edges()} links\n"
                 "(robots at their final positions; edge width ~ frames delivered)",
                 fontsize=10)
    if weights:
        from matplotlib.lines import Line2D

        levels = sorted({min(weights), int(round((min(weights) + wmax) / 2)), wmax})
        handles = [Line2D([], [], color="k", alpha=0.6, lw=0.3 + 3.0 * w / wmax,
                          label=f"{int(w):,} frames") for w in levels]
        ax.legend(handles=handles, title="delivered", fontsize=8, title_fontsize=8,
                  loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    ax.set_aspect("equal")
    fig.tight_layout()
    return save(fig, path)


def trajectory_gif(result: Any, path: Path, max_frames: int = 120) -> Path | None:
    """Write a GIF of the robots moving over the ground truth (None if nothing to show)."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    traj = np.asarray(result.trajectory)
    if traj.ndim != 3 or len(traj) < 2:
        return None
    step = max(1, len(traj) // max_frames)
    frames = traj[::step]
    arena = result.arena
    occ = np.asarray(arena.occupancy)
    res = float(arena.resolution_m)
    ox, oy = arena.origin_m
    extent = (ox, ox + occ.shape[1] * res, oy, oy + occ.shape[0] * res)
    fig, ax = plt.subplots(figsize=(5, 5 * occ.shape[0] / max(1, occ.shape[1])))
    ax.imshow(occ, origin="lower", cmap="Greys", extent=extent, interpolation="nearest")
    dots = ax.scatter(frames[0, :, 0], frames[0, :, 1], s=18, c="#d62728")
    ax.set_xticks([])
    ax.set_yticks([])

    def draw(k: int) -> Any:
        dots.set_offsets(frames[k])
        ax.set_title(f"frame {k + 1}/{len(frames)}")
        return (dots,)

    anim = FuncAnimation(fig, draw, frames=len(frames), blit=False)
    anim.save(path, writer=PillowWriter(fps=10))
    plt.close(fig)
    return path
