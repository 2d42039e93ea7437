"""`netsim compare --figures`: the paper's Fig. 8 and Fig. 9 from one comparison, beside its values.

Five files, each drawn from the runs `netsim compare` already made (every variant on the same
seeds and trajectories), each with the value the paper states drawn as a dashed line or
written on the panel, with the figure or section it comes from:

- ``fig9a_iou.png``: IoU over time per variant; the paper's final IoU 0.89 (abstract, 40 real
  robots; Fig. 9(a) shows the curves).
- ``fig9b_disagreement.png``: differing cells over time per variant; SCC reaches agreement,
  the mean merge never stabilises (Table 5, Fig. 9(b)).
- ``fig9c_load.png``: bytes sent per robot per second and the mean packet size per sample
  interval; the paper's "about 110 bytes per packet" (abstract, Fig. 9(c)).
- ``fig9d_energy.png``: the battery's state of charge and the energy used per variant, with
  the currents of ``EnergyConfig`` (read, never copied) and the band a physical battery would
  have to stay inside for the paper's "MAPE below 3 %" (Fig. 9(d)); there is no physical trace.
- ``fig8_coverage.png``: (a) dIoU/dt per minute, (b) coverage against normalised time t / T
  (T the run's duration) with the logistic fit c(x) = c_max / (1 + exp(-k (x - x0))); the paper
  states sigmoidal growth and a tabletop lag of 8-12 % (Fig. 8, Sec. Results).

The fit is reporting, not the run path, but its printed figures must be the same on any
machine (decision 0801): it uses `detmath.exp`, `math.fsum` and a fixed iteration, so its
bits are the same everywhere, and the figures reported are rounded. Decision 0925.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from netsim_protocol import detmath  # noqa: E402

from netsim.reports.figure_style import save  # noqa: E402

# ---- what the paper states, and where ---------------------------------------------------------

PAPER_IOU_FINAL = 0.89
PAPER_IOU_SOURCE = "paper: final IoU 0.89 (abstract; 40 real robots; Fig. 9(a))"
PAPER_PACKET_BYTES = 110.0
PAPER_PACKET_SOURCE = "paper: about 110 B per packet (abstract; Fig. 9(c))"
PAPER_ENERGY_MAPE = 0.03
PAPER_ENERGY_SOURCE = ("paper: physical battery within 3 % MAPE of the simulation "
                       "(Fig. 9(d)); no physical trace here: the band is where one would "
                       "have to lie")
PAPER_DISAGREEMENT_SOURCE = ("paper: SCC reaches agreement (0 cells); the mean merge "
                             "never stabilises (Table 5; Fig. 9(b))")
PAPER_COVERAGE_SOURCE = ("paper: sigmoidal coverage growth (Fig. 8(b), Fig. 9(a)); the real "
                         "tabletop lags the simulation by 8-12 % (Sec. Results)")

#: the fit's model, as the report states it
LOGISTIC_MODEL = "c(x) = c_max / (1 + exp(-k (x - x0))), x = t / T, T = run duration"
#: fewer map samples than this leave a 3-parameter fit without a residual worth printing
MIN_FIT_SAMPLES = 6

FIGURE_FILES = ("fig9a_iou.png", "fig9b_disagreement.png", "fig9c_load.png",
                "fig9d_energy.png", "fig8_coverage.png")

_COLOURS = {("atop", "scc"): "C0", ("logodds", "scc"): "C1", ("bresenham", "scc"): "C2",
            ("atop", "mean"): "C3"}


# ---- the logistic fit -------------------------------------------------------------------------

class FitError(ValueError):
    """The curve cannot carry a logistic fit (too short, flat, or the fit did not converge)."""


@dataclass(frozen=True)
class LogisticFit:
    """A least-squares logistic fit, c(x) = c_max / (1 + exp(-k (x - x0))).

    Attributes:
        c_max: the plateau.
        k: the steepness, per unit of x.
        x0: the midpoint (where c = c_max / 2).
        rmse: root mean square residual.
        r2: 1 - SSE / SST.
        n: samples fitted.
        iterations: Levenberg-Marquardt steps taken.
    """

    c_max: float
    k: float
    x0: float
    rmse: float
    r2: float
    n: int
    iterations: int

    def __call__(self, x: float) -> float:
        """Return the fitted curve at x."""
        return _logistic(self.c_max, self.k, self.x0, x)

    def rounded(self) -> dict[str, Any]:
        """Return the figures as reported: rounded, so that they print the same on any machine."""
        return {"model": LOGISTIC_MODEL, "c_max": round(self.c_max, 4), "k": round(self.k, 3),
                "x0": round(self.x0, 4), "rmse": round(self.rmse, 5), "r2": round(self.r2, 4),
                "samples": self.n, "iterations": self.iterations}


def _logistic(c: float, k: float, x0: float, x: float) -> float:
    return c / (1.0 + detmath.exp(-k * (x - x0)))


def _sse(p: Sequence[float], xs: Sequence[float], ys: Sequence[float]) -> float:
    res = [y - _logistic(p[0], p[1], p[2], x) for x, y in zip(xs, ys, strict=True)]
    return math.fsum(r * r for r in res)


def _solve3(a: list[list[float]], b: list[float]) -> list[float] | None:
    """Gaussian elimination with partial pivoting (None if singular)."""
    m = [row[:] + [bi] for row, bi in zip(a, b, strict=True)]
    for col in range(3):
        piv = max(range(col, 3), key=lambda r: abs(m[r][col]))
        if m[piv][col] == 0.0 or not math.isfinite(m[piv][col]):
            return None
        m[col], m[piv] = m[piv], m[col]
        for r in range(col + 1, 3):
            f = m[r][col] / m[col][col]
            for c in range(col, 4):
                m[r][c] -= f * m[col][c]
    out = [0.0, 0.0, 0.0]
    for r in (2, 1, 0):
        s = m[r][3]
        for c in range(r + 1, 3):
            s -= m[r][c] * out[c]
        out[r] = s / m[r][r]
    return out


def _crossing(xs: Sequence[float], ys: Sequence[float], level: float) -> float:
    """Return the first x where the curve reaches `level`, interpolated linearly."""
    for i in range(1, len(xs)):
        if ys[i] >= level:
            dy = ys[i] - ys[i - 1]
            f = 0.0 if dy <= 0 else (level - ys[i - 1]) / dy
            return xs[i - 1] + f * (xs[i] - xs[i - 1])
    return xs[-1]


def fit_logistic(xs: Sequence[float], ys: Sequence[float], max_iter: int = 200) -> LogisticFit:
    """Fit c(x) = c_max / (1 + exp(-k (x - x0))) by Levenberg-Marquardt.

    Pure Python floats, `detmath.exp` and `math.fsum`, a fixed start (from the curve's half and
    quarter crossings) and a fixed damping schedule: the same bits on any machine.

    Raises:
        FitError: fewer than MIN_FIT_SAMPLES samples, a flat curve, or no convergence.
    """
    xs = [float(x) for x in xs]
    ys = [float(y) for y in ys]
    n = len(xs)
    if n != len(ys):
        raise FitError(f"x and y differ in length ({n} and {len(ys)})")
    if n < MIN_FIT_SAMPLES:
        raise FitError(f"{n} samples; the fit needs at least {MIN_FIT_SAMPLES}")
    if not all(math.isfinite(v) for v in xs + ys):
        raise FitError("the curve holds a non-finite value")
    y_max, y_min = max(ys), min(ys)
    if not y_max > y_min:
        raise FitError(f"the curve is flat at {y_max:g}")
    x25, x75 = _crossing(xs, ys, y_max / 4), _crossing(xs, ys, 3 * y_max / 4)
    span = max(x75 - x25, (xs[-1] - xs[0]) / n)
    p = [y_max, 2.1972245773362196 / span, _crossing(xs, ys, y_max / 2)]  # 2 ln 3 / span
    sse = _sse(p, xs, ys)
    lam = 1e-3
    it = 0
    converged = False
    for it in range(1, max_iter + 1):  # noqa: B007 (the count is reported after the loop)
        jtj = [[0.0] * 3 for _ in range(3)]
        rows: list[tuple[float, float, float, float]] = []
        for x, y in zip(xs, ys, strict=True):
            e = detmath.exp(-p[1] * (x - p[2]))
            d = 1.0 + e
            g = p[0] * e / (d * d)
            rows.append((1.0 / d, g * (x - p[2]), -g * p[1], y - p[0] / d))
        for a in range(3):
            for b in range(3):
                jtj[a][b] = math.fsum(r[a] * r[b] for r in rows)
        jtr = [math.fsum(r[a] * r[3] for r in rows) for a in range(3)]
        improved = False
        while lam < 1e12:
            damped = [[jtj[a][b] + (lam * jtj[a][a] if a == b else 0.0) for b in range(3)]
                      for a in range(3)]
            step = _solve3(damped, jtr)
            if step is None:
                lam *= 10.0
                continue
            q = [p[a] + step[a] for a in range(3)]
            sse_q = _sse(q, xs, ys)
            if math.isfinite(sse_q) and sse_q < sse:
                converged = sse - sse_q <= 1e-15 * max(sse, 1e-300) or all(
                    abs(step[a]) <= 1e-12 * (abs(p[a]) + 1e-12) for a in range(3))
                p, sse, lam = q, sse_q, max(lam / 3.0, 1e-12)
                improved = True
                break
            lam *= 4.0
        if not improved or converged:
            break
    if not all(math.isfinite(v) for v in p) or p[0] <= 0:
        raise FitError(f"the fit did not converge (c_max {p[0]:g}, k {p[1]:g}, x0 {p[2]:g})")
    mean_y = math.fsum(ys) / n
    sst = math.fsum((y - mean_y) * (y - mean_y) for y in ys)
    return LogisticFit(c_max=p[0], k=p[1], x0=p[2], rmse=math.sqrt(sse / n),
                       r2=1.0 - sse / sst, n=n, iterations=it)


# ---- series from the runs ---------------------------------------------------------------------

def _mean_series(results: list[Any], col: str) -> tuple[list[float], list[float]]:
    """Time and the per-sample mean over seeds of one timeseries column (order-free)."""
    t = [float(v) for v in results[0].timeseries["t_s"]]
    cols = [[float(v) for v in r.timeseries[col]] for r in results]
    n = min(len(c) for c in cols)
    return t[:n], [math.fsum(c[i] for c in cols) / len(cols) for i in range(n)]


def load_series(result: Any, duration_s: float, bin_s: float = 1.0
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per bin of `bin_s`: bin start (s), bytes sent per robot per second, mean packet bytes.

    Counts frames that went on air (status "sent"), binned by their start; integer sums.
    """
    pk = result.packets
    n_robots = max(1, len(result.maps))
    n_bins = max(1, int(math.ceil(duration_s / bin_s)))
    starts = np.arange(n_bins, dtype=np.float64) * bin_s
    total = np.zeros(n_bins, dtype=np.int64)
    count = np.zeros(n_bins, dtype=np.int64)
    if len(pk):
        sent = pk[pk["status"] == "sent"]
        idx = np.minimum((sent["start_us"].to_numpy() // int(round(bin_s * 1e6))), n_bins - 1)
        np.add.at(total, idx, sent["bytes"].to_numpy(dtype=np.int64))
        np.add.at(count, idx, 1)
    per_robot_b_s = total / (n_robots * bin_s)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_bytes = np.where(count > 0, total / np.maximum(count, 1), np.nan)
    return starts, per_robot_b_s, mean_bytes


def energy_config(cfg: Any = None) -> Any:
    """Return the energy model's currents: the scenario's if it carries one, else EnergyConfig()."""
    from netsim.metrics.meters import EnergyConfig

    own = getattr(cfg, "energy", None)
    return own if isinstance(own, EnergyConfig) else EnergyConfig()


def _currents_text(ec: Any) -> str:
    parts = [f"{f.name} {getattr(ec, f.name):g}" for f in fields(ec)]
    return "EnergyConfig: " + ", ".join(parts)  # the names carry the units


# ---- the figures ------------------------------------------------------------------------------

def _label(key: tuple[str, str]) -> str:
    return f"{key[0]} + {key[1].upper()}"


def _time_panel(ax: Any, runs: dict[tuple[str, str], list[Any]], col: str) -> None:
    for key, results in runs.items():
        t, y = _mean_series(results, col)
        ax.plot(t, y, lw=1.3, color=_COLOURS.get(key), label=_label(key))
    ax.set_xlabel("time (s)")
    ax.grid(alpha=0.3)


def iou_figure(runs: dict[tuple[str, str], list[Any]], path: Path, title: str) -> Path:
    """IoU over time per variant, the paper's final 0.89 dashed."""
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    _time_panel(ax, runs, "iou")
    ax.axhline(PAPER_IOU_FINAL, ls="--", color="k", lw=1, label=PAPER_IOU_SOURCE)
    ax.set_ylim(0, 1)
    ax.set_ylabel("IoU (mean over robots)")
    ax.set_title(f"(Fig. 9(a)) IoU over time: {title}", fontsize=10)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    return save(fig, path)


def disagreement_time_figure(runs: dict[tuple[str, str], list[Any]], path: Path,
                             title: str) -> Path:
    """Differing cells over time per variant; the paper's claim is written on the panel."""
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    _time_panel(ax, runs, "disagreement")
    ax.axhline(0, ls="--", color="k", lw=1, label="agreement (0 cells)")
    ax.set_yscale("symlog", linthresh=10)
    ax.set_ylim(bottom=0)  # a count: no negative decades
    ax.set_ylabel("cells differing between robots")
    ax.set_title(f"(Fig. 9(b)) disagreement over time: {title}", fontsize=10)
    ax.legend(fontsize=7, loc="upper left")
    ax.text(0.99, 0.02, PAPER_DISAGREEMENT_SOURCE, transform=ax.transAxes, fontsize=7,
            ha="right", va="bottom", wrap=True)
    fig.tight_layout()
    return save(fig, path)


def load_figure(runs: dict[tuple[str, str], list[Any]], path: Path, title: str,
                duration_s: float) -> Path:
    """Per-robot bytes per second and mean packet size per second, the paper's 110 B dashed."""
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    for key, results in runs.items():
        starts, b_s, mean_b = load_series(results[0], duration_s)
        ax1.step(starts, b_s, where="post", lw=1.1, color=_COLOURS.get(key), label=_label(key))
        ax2.step(starts, mean_b, where="post", lw=1.1, color=_COLOURS.get(key),
                 label=_label(key))
    ax1.set_ylabel("bytes sent per robot per second")
    ax1.set_title("(Fig. 9(c)) communication load (seed 0, 1 s bins)", fontsize=10)
    ax2.axhline(PAPER_PACKET_BYTES, ls="--", color="k", lw=1, label=PAPER_PACKET_SOURCE)
    ax2.set_ylabel("mean bytes per packet")
    ax2.set_ylim(0, max(PAPER_PACKET_BYTES * 1.25, ax2.get_ylim()[1]))
    ax2.set_title(f"packet size: {title}", fontsize=10)
    for ax in (ax1, ax2):
        ax.set_xlabel("time (s)")
        ax.grid(alpha=0.3)
    ax1.legend(fontsize=7)
    ax2.legend(fontsize=7, loc="best")
    fig.tight_layout()
    return save(fig, path)


def energy_figure(runs: dict[tuple[str, str], list[Any]], path: Path, title: str,
                  ec: Any, robots: int) -> Path:
    """Energy used and the battery's state of charge per variant; the paper's 3 % band.

    The band is +/-3 % of the reference variant's energy used: where a physical trace would
    have to lie for the paper's "MAPE below 3 %". There is no physical trace to draw.
    """
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.4))
    ref = next(iter(runs))
    t, ej = _mean_series(runs[ref], "energy_j")
    ax1.fill_between(t, [e * (1 - PAPER_ENERGY_MAPE) for e in ej],
                     [e * (1 + PAPER_ENERGY_MAPE) for e in ej], color="k", alpha=0.12,
                     label=f"+/-3 % of {_label(ref)} (paper's MAPE)")
    for key, results in runs.items():
        t, ej = _mean_series(results, "energy_j")
        ax1.plot(t, ej, lw=1.2, color=_COLOURS.get(key), label=_label(key))
        t, soc = _mean_series(results, "battery_soc")
        ax2.plot(t, [100 * s for s in soc], lw=1.2, color=_COLOURS.get(key), label=_label(key))
    t, ej = _mean_series(runs[ref], "energy_j")
    watts = ej[-1] / t[-1] / max(1, robots) if t and t[-1] > 0 else float("nan")
    ax1.set_ylabel("energy used by the swarm (J)")
    ax1.set_title(f"(Fig. 9(d)) energy: {title}\n{_label(ref)}: mean {watts:.3f} W per robot",
                  fontsize=10)
    ax2.set_ylabel("battery state of charge (%, mean over robots)")
    ax2.set_title("battery", fontsize=10)
    for ax in (ax1, ax2):
        ax.set_xlabel("time (s)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.text(0.5, -0.02, PAPER_ENERGY_SOURCE + "\n" + _currents_text(ec), ha="center",
             va="top", fontsize=7)
    fig.tight_layout()
    return save(fig, path)


def coverage_figure(runs: dict[tuple[str, str], list[Any]], path: Path, title: str,
                    duration_s: float, fit: LogisticFit | None, fit_note: str) -> Path:
    """Draw (a) dIoU/dt per minute and (b) coverage against t / T with the logistic fit."""
    key = next(iter(runs))
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    t, iou = _mean_series(runs[key], "iou")
    if len(t) > 1:
        mid = [(t[i] + t[i - 1]) / 2 for i in range(1, len(t))]
        rate = [60.0 * (iou[i] - iou[i - 1]) / (t[i] - t[i - 1]) for i in range(1, len(t))]
        ax1.plot(mid, rate, lw=1.1, color=_COLOURS.get(key), label=_label(key))
    ax1.axhline(0, color="k", lw=0.6)
    ax1.set_xlabel("time (s)")
    ax1.set_ylabel("dIoU/dt (per minute)")
    ax1.set_title(f"(Fig. 8(a)) convergence rate: {title}", fontsize=10)
    ax1.legend(fontsize=7)
    ax1.grid(alpha=0.3)
    t, cov = _mean_series(runs[key], "coverage")
    x = [v / duration_s for v in t]
    ax2.plot(x, cov, "o", ms=2.5, color=_COLOURS.get(key), label=f"{_label(key)} coverage")
    if fit is not None:
        xf = [i / 200 for i in range(201)]
        r = fit.rounded()
        ax2.plot(xf, [fit(v) for v in xf], "--", color="k", lw=1.2,
                 label=(f"logistic fit: c_max {r['c_max']:.3f}, k {r['k']:.2f}, "
                        f"x0 {r['x0']:.3f}\nRMSE {r['rmse']:.4f}, R^2 {r['r2']:.3f}"))
    ax2.set_xlim(0, 1)
    ax2.set_ylim(0, 1)
    ax2.set_xlabel("normalised time t / T (T = run duration)")
    ax2.set_ylabel("coverage of reachable free space (mean over robots)")
    ax2.set_title("(Fig. 8(b)) coverage vs normalised time", fontsize=10)
    ax2.legend(fontsize=7, loc="lower right")
    ax2.grid(alpha=0.3)
    fig.text(0.5, -0.02, PAPER_COVERAGE_SOURCE + "\nmodel: " + LOGISTIC_MODEL
             + ("" if fit is not None else f"\nnot fitted: {fit_note}"),
             ha="center", va="top", fontsize=7)
    fig.tight_layout()
    return save(fig, path)


def coverage_fit(runs: dict[tuple[str, str], list[Any]], duration_s: float
                 ) -> tuple[LogisticFit | None, str]:
    """Fit the reference variant's mean coverage against t / T (None and why if it cannot)."""
    t, cov = _mean_series(next(iter(runs.values())), "coverage")
    try:
        return fit_logistic([v / duration_s for v in t], cov), ""
    except FitError as exc:
        return None, str(exc)


def _rounded(v: float, nd: int) -> float | None:
    return round(v, nd) if math.isfinite(v) else None


def figure_values(runs: dict[tuple[str, str], list[Any]], duration_s: float,
                  robots: int) -> dict[str, dict[str, Any]]:
    """Return the figures' end values per variant, as numbers for a table beside the paper's.

    Per variant (`mapper+merge`): the last sample's IoU, differing cells and state of charge
    and the energy used by the swarm (means over seeds); the frames that went on air, their
    mean size (all seeds' sent bytes over their count, integer sums) and the bytes per robot
    per second; the frames' fates summed over seeds (delivered receptions, collisions, queue
    drops) from the runs' summaries. Rounded, so that the record prints the same everywhere.
    """
    out: dict[str, dict[str, Any]] = {}
    for key, results in runs.items():
        _, iou = _mean_series(results, "iou")
        _, dis = _mean_series(results, "disagreement")
        t, ej = _mean_series(results, "energy_j")
        _, soc = _mean_series(results, "battery_soc")
        sent_bytes = sent_frames = 0
        for r in results:
            pk = r.packets
            if len(pk):
                sent = pk[pk["status"] == "sent"]
                sent_bytes += int(sent["bytes"].to_numpy(dtype=np.int64).sum())  # integers
                sent_frames += len(sent)
        n_robot_s = max(1, robots) * duration_s * len(results)
        fates = {f: sum(int(r.summary.get(f) or 0) for r in results)  # int sum
                 for f in ("packets_delivered", "collisions", "queue_drops")}
        out[f"{key[0]}+{key[1]}"] = {
            "iou_final": _rounded(iou[-1], 4) if iou else None,
            "disagreement_final": _rounded(dis[-1], 1) if dis else None,
            "packets_sent": sent_frames,
            "packet_bytes_mean": (_rounded(sent_bytes / sent_frames, 2) if sent_frames
                                  else None),
            "bytes_per_robot_s": _rounded(sent_bytes / n_robot_s, 1),
            **fates,
            "energy_j_final": _rounded(ej[-1], 2) if ej else None,
            "watts_per_robot": (_rounded(ej[-1] / t[-1] / max(1, robots), 4)
                                if ej and t[-1] > 0 else None),
            "battery_soc_final": _rounded(soc[-1], 5) if soc else None,
        }
    return out


def write_figures(runs: dict[tuple[str, str], list[Any]], out_dir: Path, *, scenario: str,
                  robots: int, duration_s: float, cfg: Any = None) -> dict[str, Any]:
    """Draw the five figures into `out_dir`; return what compare.json records about them."""
    title = f"{scenario}, {robots} robots, {duration_s:g} s"
    fit, note = coverage_fit(runs, duration_s)
    ec = energy_config(cfg)
    iou_figure(runs, out_dir / FIGURE_FILES[0], title)
    disagreement_time_figure(runs, out_dir / FIGURE_FILES[1], title)
    load_figure(runs, out_dir / FIGURE_FILES[2], title, duration_s)
    energy_figure(runs, out_dir / FIGURE_FILES[3], title, ec, robots)
    coverage_figure(runs, out_dir / FIGURE_FILES[4], title, duration_s, fit, note)
    ref = next(iter(runs))
    return {
        "figures": [
            {"file": FIGURE_FILES[0], "shows": "IoU over time per variant",
             "paper": PAPER_IOU_SOURCE, "paper_value": PAPER_IOU_FINAL},
            {"file": FIGURE_FILES[1], "shows": "disagreement (differing cells) over time",
             "paper": PAPER_DISAGREEMENT_SOURCE, "paper_value": 0},
            {"file": FIGURE_FILES[2], "shows": "bytes per robot per second, mean packet bytes",
             "paper": PAPER_PACKET_SOURCE, "paper_value": PAPER_PACKET_BYTES},
            {"file": FIGURE_FILES[3], "shows": "energy used and battery state of charge",
             "paper": PAPER_ENERGY_SOURCE, "paper_value": PAPER_ENERGY_MAPE,
             "energy_config": {f.name: getattr(ec, f.name) for f in fields(ec)}},
            {"file": FIGURE_FILES[4], "shows": "dIoU/dt; coverage vs t / T with a logistic fit",
             "paper": PAPER_COVERAGE_SOURCE, "paper_value": None},
        ],
        "values": figure_values(runs, duration_s, robots),
        "coverage_fit": ({"variant": _label(ref), **fit.rounded()} if fit is not None else
                         {"variant": _label(ref), "model": LOGISTIC_MODEL,
                          "not_fitted": note}),
    }


def format_figures_text(rep: dict[str, Any]) -> list[str]:
    """Return the text report's lines about the figures and the fit."""
    if "figures" not in rep:
        return []
    lines = ["  figures (beside the paper's values):"]
    for f in rep["figures"]:
        lines.append(f"    {f['file']:<24} {f['shows']}; {f['paper']}")
    for name, v in rep.get("values", {}).items():
        lines.append(f"    {name:<16} IoU {v['iou_final']}, {v['disagreement_final']} cells "
                     f"differ, {v['packet_bytes_mean']} B per packet, "
                     f"{v['bytes_per_robot_s']} B/s per robot, {v['energy_j_final']} J "
                     f"({v['watts_per_robot']} W per robot)")
    c = rep["coverage_fit"]
    if "not_fitted" in c:
        lines.append(f"  coverage fit ({c['variant']}): not fitted: {c['not_fitted']}")
    else:
        lines.append(f"  coverage fit ({c['variant']}): {c['model']}: c_max {c['c_max']}, "
                     f"k {c['k']}, x0 {c['x0']}, RMSE {c['rmse']}, R^2 {c['r2']} "
                     f"({c['samples']} samples)")
    return lines
