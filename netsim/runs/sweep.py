"""Parameter sweeps on Dask distributed: product of parameter lists x seeds, resumable.

A sweep file (TOML)::

    [sweep]
    scenario = "contacts_ring"        # base scenario: built-in name or .toml path
    seeds = [0, 1, 2]                 # or an integer k for seeds 0..k-1
    runner = "simulation"             # simulation | compare | budget | channel | module:function
    [sweep.grid]                      # every combination of these lists is run for every seed
    "contacts.window_steps" = [1, 2, 4]
    "swarm.robots" = [6, 12]
    [sweep.figure]                    # optional: what the aggregated figure plots
    y = "consensus_time_s"
    x = ["measured_B_s", "radio.range_m"]
    bound = true                      # draw (n - 1) * B on the measured_B_s panel

The `compare` runner runs each point once per mapper (ATOP, log-odds, Bresenham; SCC merge)
on identical trajectories (`netsim.runs.mapper_compare`): its rows hold every mapper's summary
under `<mapper>.<key>` (`atop.tfrr`, `logodds.tfrr`, ...), its figure's y names a summary key
(`tfrr`) drawn once per mapper, and it also writes `table.json` and `table.txt` (decision
0921).

Grid keys are scenario keys `section.key` (validated like the scenario file) or, for the
`channel` runner, `netsim.engine.channel.ChannelConfig` fields. A user runner is a function
`run(cfg: SimConfig) -> dict[str, scalar]`, importable on the workers.

Each finished run is written at once as one Parquet file `runs/<run_id>.parquet` (temp file
+ rename, so a file is either complete or absent); `run_id` is a hash of the run's fully
resolved parameters. Re-running the same sweep skips every run whose file exists, so a sweep
killed at any point (even kill -9) resumes without lost or duplicated rows. At the end the
rows are aggregated into `table.csv` (mean, std, count over seeds) and `figure.png`.
"""

from __future__ import annotations

import contextlib
import difflib
import hashlib
import importlib
import itertools
import json
import logging
import math
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

from netsim import __version__
from netsim.errors import UsageError
from netsim.scenario import (
    Override,
    SimConfig,
    apply_dotted,
    builtin_sweeps,
    load_scenario,
    read_toml_file,
)

RUNNERS = ("simulation", "compare", "budget", "channel")
SWEEP_KEYS = ("scenario", "seeds", "runner", "grid", "figure")
FIGURE_KEYS = ("x", "y", "bound")
MAX_SEEDS = 100_000
# Sensor keys the scenario gained after sweeps were recorded, with the value the world used
# before (decision 0920): a run at that value keeps its old run id.
_SENSOR_KEYS_ADDED = {"dropout_p": 0.02, "specular_p": 0.0}
Row = dict[str, Any]


@dataclass(frozen=True, slots=True)
class Point:
    """One run of a sweep: its parameters, seed, id and the config a worker runs."""

    run_id: str
    params: tuple[tuple[str, Any], ...]
    seed: int
    runner: str
    config: Any  # SimConfig, or ChannelConfig for the channel runner


@dataclass(frozen=True, slots=True)
class SweepSpec:
    """A validated sweep file."""

    path: str
    scenario: str | None
    seeds: tuple[int, ...]
    runner: str
    grid: tuple[tuple[str, tuple[Any, ...]], ...]
    fig_x: tuple[str, ...]
    fig_y: str
    bound: bool
    fig_more_y: tuple[str, ...] = ()  # further y columns (one row of panels each)

    @property
    def fig_ys(self) -> tuple[str, ...]:
        """Every y column the figure plots, the first being `fig_y`."""
        return (self.fig_y, *self.fig_more_y) if self.fig_y else ()


def _err(path: str, msg: str) -> UsageError:
    return UsageError(f"{path}: {msg}")


def resolve_sweep(name_or_path: str) -> Path:
    """Find a sweep file: an existing path, or the name of a built-in sweep (`consensus_b`).

    Raises:
        UsageError: if it is neither, listing the built-in sweeps.
    """
    path = Path(name_or_path)
    if path.exists():
        return path
    builtins = builtin_sweeps()
    if name_or_path in builtins:
        return builtins[name_or_path]
    raise UsageError(
        f"SWEEP.toml: {name_or_path!r} is neither a file nor a built-in sweep; "
        f"built-ins: {', '.join(builtins)}"
    )


def load_sweep(path: Path) -> SweepSpec:
    """Read and validate a sweep file.

    Raises:
        UsageError: naming the file, the key, the value and what is allowed.
    """
    p = str(path)
    raw = read_toml_file(Path(path), "sweep file")
    extra = sorted(set(raw) - {"sweep"})
    if extra or not isinstance(raw.get("sweep"), dict):
        raise _err(p, f"unknown section [{extra[0] if extra else '?'}]; allowed: one [sweep] table")
    sw = raw["sweep"]
    for key in sw:
        if key not in SWEEP_KEYS:
            raise _err(p, f"unknown key sweep.{key}; allowed keys: {', '.join(SWEEP_KEYS)}")
    runner = sw.get("runner", "simulation")
    if not isinstance(runner, str) or not (runner in RUNNERS or ":" in runner):
        raise _err(
            p, f"sweep.runner: got {runner!r}; allowed {', '.join(RUNNERS)} or module:function"
        )
    seeds_raw = sw.get("seeds", 1)
    if isinstance(seeds_raw, int) and not isinstance(seeds_raw, bool):
        if not 1 <= seeds_raw <= MAX_SEEDS:
            raise _err(p, f"sweep.seeds: got {seeds_raw}; allowed 1..{MAX_SEEDS} or a list")
        seeds = tuple(range(seeds_raw))
    elif isinstance(seeds_raw, list) and seeds_raw and all(
        isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds_raw
    ):
        if len(set(seeds_raw)) != len(seeds_raw):
            raise _err(p, f"sweep.seeds: got {seeds_raw}; allowed distinct integers >= 0")
        seeds = tuple(seeds_raw)
    else:
        raise _err(
            p, f"sweep.seeds: got {seeds_raw!r}; allowed an integer k >= 1 or a list of seeds >= 0"
        )
    grid_raw = sw.get("grid", {})
    if not isinstance(grid_raw, dict):
        raise _err(p, f"sweep.grid: got {grid_raw!r}; allowed a table of parameter lists")
    grid = []
    for key in sorted(grid_raw):  # sorted: the run order does not depend on the file's order
        values = grid_raw[key]
        if not isinstance(values, list) or not values:
            raise _err(p, f"sweep.grid.{key}: got {values!r}; allowed a non-empty list")
        if len({json.dumps(v) for v in values}) != len(values):
            raise _err(p, f"sweep.grid.{key}: got {values!r}; allowed distinct values")
        grid.append((key, tuple(values)))
    scenario = sw.get("scenario")
    if runner == "channel":
        if scenario is not None:
            raise _err(p, "sweep.scenario: the channel runner takes no scenario")
    elif scenario is not None and not isinstance(scenario, str):
        raise _err(p, f"sweep.scenario: got {scenario!r}; allowed a scenario name or path")
    if isinstance(scenario, str) and scenario.endswith(".toml"):
        sp = Path(scenario)
        scenario = str(sp if sp.is_absolute() else Path(path).parent / sp)
    fig = sw.get("figure", {})
    if not isinstance(fig, dict):
        raise _err(p, f"sweep.figure: got {fig!r}; allowed a table")
    for key in fig:
        if key not in FIGURE_KEYS:
            raise _err(p, f"unknown key sweep.figure.{key}; allowed: {', '.join(FIGURE_KEYS)}")
    fx = fig.get("x", [k for k, _ in grid][:1] or ["seed"])
    fx = [fx] if isinstance(fx, str) else fx
    if not isinstance(fx, list) or not all(isinstance(x, str) for x in fx):
        raise _err(p, f"sweep.figure.x: got {fx!r}; allowed a column name or a list of them")
    fy = fig.get("y", {"simulation": "consensus_time_s", "compare": "tfrr"}.get(runner, ""))
    fys = ([fy] if fy else []) if isinstance(fy, str) else fy  # "" = no figure
    if (not isinstance(fys, list) or not all(isinstance(y, str) for y in fys)
            or (fys and not all(fys))):
        raise _err(p, f"sweep.figure.y: got {fy!r}; allowed a column name or a list of them")
    bound = fig.get("bound", False)
    if not isinstance(bound, bool):
        raise _err(p, f"sweep.figure.bound: got {bound!r}; allowed true or false")
    if runner in ("simulation", "channel"):
        from netsim.engine.channel import CHANNEL_RESULT_KEYS

        result = None if runner == "simulation" else CHANNEL_RESULT_KEYS
        _check_columns(p, "x", fx, [k for k, _ in grid], runner, result)
        _check_columns(p, "y", fys, [k for k, _ in grid], runner, result)
    elif runner == "compare":
        from netsim.runs.engine_run import SUMMARY_KEYS

        # y: a summary key, drawn per mapper; x: a grid key or a point column
        _check_columns(p, "x", fx, [k for k, _ in grid], runner, ())
        _check_columns(p, "y", fys, [], runner, SUMMARY_KEYS)
    return SweepSpec(p, scenario, seeds, runner, tuple(grid), tuple(fx),
                     fys[0] if fys else "", bound, tuple(fys[1:]))


# Columns every simulation row has besides the summary's and the grid's (see _point_columns).
POINT_COLUMNS = ("run_id", "seed", "runner", "swarm.robots", "stack", "density_per_m2",
                 "error", "run_wall_s", "run_cpu_s")


def _check_columns(path: str, key: str, names: Sequence[str], grid_keys: Sequence[str],
                   runner: str = "simulation", result_keys: Iterable[str] | None = None) -> None:
    """Refuse a figure column no row of `runner` can have (a typo), naming the key.

    `result_keys`: the runner's result columns (default: the simulation summary's keys).
    """
    if result_keys is None:
        from netsim.runs.engine_run import SUMMARY_KEYS

        result_keys = SUMMARY_KEYS
    known = {*result_keys, *POINT_COLUMNS, *grid_keys}
    for name in names:
        nested = (runner == "simulation"
                  and name.partition(".")[0] in ("update_latency_by_hops", "frames_rejected"))
        if name not in known and not nested:
            close = difflib.get_close_matches(name, sorted(known), n=3)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            raise _err(path, f"sweep.figure.{key}: {name!r} is not a column of a {runner} "
                       f"run (the result's keys, the grid's keys, {', '.join(POINT_COLUMNS)})"
                       f"{hint}")


def _hash(obj: Any) -> str:
    blob = json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:20]


def points(spec: SweepSpec, sets: Sequence[Override] = ()) -> list[Point]:
    """Every run of the sweep, validated, in a fixed order (grid in key order, then seeds).

    `sets` (`--set` overrides) change the base scenario before the grid is applied; they are
    part of each run's resolved config, so of its run id.

    Raises:
        UsageError: if any combination is invalid (before anything runs).
    """
    keys = [k for k, _ in spec.grid]
    combos = list(itertools.product(*[v for _, v in spec.grid])) if keys else [()]
    base: SimConfig | None = None
    if spec.runner != "channel":
        base = load_scenario(spec.scenario, sets=sets)
    out = []
    for combo in combos:
        params = dict(zip(keys, combo, strict=True))
        for seed in spec.seeds:
            if spec.runner == "channel":
                cfg: Any = _channel_config(spec.path, params, seed)
                ident: Any = asdict(cfg)
            else:
                assert base is not None
                cfg = apply_dotted(base, {**params, "run.seed": seed}, spec.path)
                ident = cfg.to_dict()
                ident["scenario"].pop("description", None)
                for key in ("settle_s", "stop_after_agreement_s"):
                    if ident["run"].get(key) is None:
                        # not set: the run ids recorded before the key existed still hold
                        ident["run"].pop(key, None)
                for key, before in _SENSOR_KEYS_ADDED.items():
                    if ident["sensor"].get(key) == before:
                        # the world's value before the key was in the scenario (0920): the
                        # run ids recorded then still hold
                        ident["sensor"].pop(key, None)
            run_id = _hash({"runner": spec.runner, "config": ident})
            out.append(Point(run_id, tuple(params.items()), seed, spec.runner, cfg))
    if spec.runner == "budget" and spec.fig_y:
        # The budget is analytic (milliseconds a point), so its columns are known before any
        # run: the union over the points (a BLE radio has other utilisation keys).
        from netsim.reports.budget import analyse

        cols = sorted({c for pt in out for c in _flatten(analyse(pt.config))})
        _check_columns(spec.path, "x", spec.fig_x, keys, "budget", cols)
        _check_columns(spec.path, "y", spec.fig_ys, keys, "budget", cols)
    seen: dict[str, Point] = {}
    for pt in out:  # e.g. one radio under its name and an alias: the same run twice
        if pt.run_id in seen:
            raise _err(spec.path, f"sweep.grid: {dict(seen[pt.run_id].params)} and "
                       f"{dict(pt.params)} are the same run; allowed distinct runs only")
        seen[pt.run_id] = pt
    return out


def check_maps(pts: Sequence[Point]) -> None:
    """Read every map file the points use, once per distinct arena, before anything is made.

    A bad map is then exit 2 with one line naming the file and key, and nothing is written
    to `--out`, instead of every run on that map failing on a worker.

    Raises:
        UsageError: for the first bad map, in point order.
    """
    from netsim.runs.swarm import check_map_files

    seen: set[tuple[Any, ...]] = set()
    for pt in pts:
        cfg = pt.config
        if not isinstance(cfg, SimConfig) or cfg.arena.kind != "map":
            continue
        key = (cfg.arena.map, cfg.arena.map_m_per_px, cfg.arena.map_loader)
        if key not in seen:
            seen.add(key)
            check_map_files(cfg)


def _channel_config(path: str, params: Mapping[str, Any], seed: int) -> Any:
    from netsim.engine.channel import ChannelConfig

    allowed = [f.name for f in fields(ChannelConfig) if f.name != "seed"]
    for key in params:
        if key not in allowed:
            raise _err(path, f"unknown channel parameter {key!r}; allowed: {', '.join(allowed)}")
    try:
        return ChannelConfig(**params, seed=seed)
    except (UsageError, TypeError, ValueError) as exc:
        raise _err(path, f"sweep.grid: {exc}") from None


def _flatten(summary: Mapping[str, Any], prefix: str = "") -> Row:
    row: Row = {}
    for k, v in summary.items():
        name = f"{prefix}{k}"
        if isinstance(v, Mapping):
            row.update(_flatten(v, name + "."))
        elif isinstance(v, (list, tuple)):
            row[name] = json.dumps(v)
        else:
            row[name] = v.item() if hasattr(v, "item") else v
    return row


def execute(point: Point) -> Row:
    """Run one point (on a worker) and return its row; errors become an `error` field."""
    t0 = time.perf_counter()
    c0 = time.process_time()
    try:
        if point.runner == "simulation":
            from netsim.runs.engine_run import run_simulation

            result: Mapping[str, Any] = run_simulation(point.config).summary
        elif point.runner == "compare":
            from netsim.runs.mapper_compare import compare_summary

            result = compare_summary(point.config)
        elif point.runner == "budget":
            from netsim.reports.budget import analyse

            result = analyse(point.config)
        elif point.runner == "channel":
            from netsim.engine.channel import run_channel

            result = run_channel(point.config)
        else:
            result = _user_runner(point.runner)(point.config)
        row = _flatten(result)
        error = None
    except Exception as exc:  # one broken run must not end the sweep: it is reported
        row, error = {}, f"{type(exc).__name__}: {exc}"
    row.update(_point_columns(point))
    row["error"] = error
    row["run_wall_s"] = round(time.perf_counter() - t0, 4)
    # CPU time next to wall time: on a shared machine it shows whether the worker got a core
    row["run_cpu_s"] = round(time.process_time() - c0, 4)
    return row


def _point_columns(point: Point) -> Row:
    cols: Row = {"run_id": point.run_id, "seed": point.seed, "runner": point.runner}
    for k, v in point.params:
        cols[k] = v
    cfg = point.config
    if isinstance(cfg, SimConfig):
        cols.setdefault("swarm.robots", cfg.robots)
        cols["stack"] = cfg.stack.impl
        if cfg.arena.kind != "map":
            cols["density_per_m2"] = cfg.robots / (cfg.arena.width_m * cfg.arena.height_m)
    return cols


def _user_runner(spec: str) -> Callable[[Any], Mapping[str, Any]]:
    module_name, _, attr = spec.partition(":")
    fn = getattr(importlib.import_module(module_name), attr)
    return fn


def _check_user_runner(spec: str) -> None:
    module_name, _, attr = spec.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise UsageError(f"sweep.runner: cannot import {module_name!r}: {exc}") from None
    if not callable(getattr(module, attr, None)):
        raise UsageError(f"sweep.runner: {module_name!r} has no function {attr!r}")


def write_row(row: Row, runs_dir: Path) -> Path:
    """Write one run's row as `<run_id>.parquet`, atomically (temp file + rename).

    The file's metadata records the netsim version and the row's stack ("none" for a
    runner without a protocol stack, e.g. channel).
    """
    import pandas as pd

    from netsim.reports.parquet import write_parquet_atomic

    path = runs_dir / f"{row['run_id']}.parquet"
    df = pd.DataFrame([row])
    write_parquet_atomic(df, path, row.get("stack"), durable=True, schema=_row_schema(df))
    return path


#: Summary columns that are counts (int64 when present, so an int64 null when missing).
_INT_COLUMNS = frozenset({
    "robots", "seed", "disagreement_final", "packet_bytes_max", "packets_sent",
    "packets_delivered", "collisions", "queue_drops", "tick_overruns", "updates_seen",
    "updates_tracked", "update_sample_stride", "lacking_tiles_at_settle_max",
})
#: Summary columns that are text (a reason or note is there only when a value is missing).
_STR_COLUMNS = frozenset({
    "scenario", "netsim_version", "stack", "mapper", "merge", "runner", "run_id", "error",
})


def column_type(name: str) -> Any:
    """Return the Arrow type of a known row column (a simulation summary key), else None.

    A run that has no value for a metric (`consensus_time_s` of a run that never agrees) gives
    None; written as it is, pandas makes it Arrow's null type, and a directory of parts whose
    types differ cannot be read as one dataset. Known columns get their type whatever the value.
    """
    import pyarrow as pa

    from netsim.runs.engine_run import SUMMARY_KEYS
    from netsim.runs.mapper_compare import COMPARE_MAPPERS

    prefix, _, rest = name.partition(".")
    if prefix in COMPARE_MAPPERS and rest:  # a compare row's `<mapper>.<summary key>`
        name = rest
    base = name.split(".", 1)[0]
    if name in _INT_COLUMNS or name.startswith("frames_rejected.") or (
            base == "update_latency_by_hops" and name.endswith(".pairs")):
        return pa.int64()
    if name in _STR_COLUMNS or name.endswith(("_reason", "_note")):
        return pa.string()
    if name in SUMMARY_KEYS or base == "update_latency_by_hops":
        return pa.float64()
    return None


def _row_schema(df: Any) -> Any:
    """Return a one-row frame's schema: inferred, with the null columns typed when known."""
    import pyarrow as pa

    inferred = pa.Schema.from_pandas(df, preserve_index=False)
    out = []
    for f in inferred:
        known = column_type(f.name)
        if pa.types.is_null(f.type) and known is not None:
            f = f.with_type(known)
        elif known is not None and pa.types.is_integer(f.type) and pa.types.is_floating(known):
            f = f.with_type(known)  # a float metric that happens to be whole (0, not 0.0)
        out.append(f)
    return pa.schema(out, metadata=inferred.metadata)


def unify_parts(runs_dir: Path, run_ids: list[str] | None = None) -> int:
    """Rewrite part files so that every one has the same schema; return how many changed.

    The union of the parts' columns in first-seen order, each with the type the parts agree
    on (null promoted to it, int64 to float64 where some part has a float); a part missing a
    column gets a typed null. Then `pd.read_parquet(runs_dir)` and `pyarrow.dataset` read the
    whole sweep (decision 0848). Columns whose types cannot be promoted stay as they are.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    from netsim.reports.parquet import write_parquet_atomic

    ids = sorted(finished_ids(runs_dir) if run_ids is None else
                 set(run_ids) & finished_ids(runs_dir))
    paths = [runs_dir / f"{i}.parquet" for i in ids]
    schemas = [pq.read_schema(p) for p in paths]
    if len(schemas) < 2:
        return 0
    try:
        union = pa.unify_schemas([s.remove_metadata() for s in schemas],
                                 promote_options="permissive")
    except (pa.ArrowInvalid, pa.ArrowTypeError):
        return 0
    changed = 0
    for path, schema in zip(paths, schemas, strict=True):
        if schema.remove_metadata().equals(union):
            continue
        table = pq.read_table(path)
        df = table.to_pandas()
        df = df.reindex(columns=union.names)
        stack = (schema.metadata or {}).get(b"stack", b"none").decode()
        write_parquet_atomic(df, path, None if stack == "none" else stack, durable=True,
                             schema=union)
        changed += 1
    return changed


def finished_ids(runs_dir: Path) -> set[str]:
    """Run ids whose result file exists (complete by construction)."""
    return {p.stem for p in runs_dir.glob("*.parquet")}


def run_sweep(
    sweep_file: Path | str,
    out_dir: Path | str,
    *,
    workers: int = 2,
    scheduler: str | None = None,
    progress: bool = True,
    sets: Sequence[Override] = (),
) -> dict[str, Any]:
    """Run (or resume) a sweep on Dask and aggregate it; see the module docstring.

    Args:
        sweep_file: the sweep TOML.
        out_dir: results folder (runs/, table.csv, figure.png).
        workers: LocalCluster worker processes (ignored with `scheduler`).
        scheduler: address of an existing Dask scheduler, e.g. tcp://host:8786.
        progress: show a progress bar on stderr.
        sets: `--set` overrides of the base scenario, in command-line order.

    Returns:
        Counts (total, skipped, ran, failed), the errors, the files written, and (when
        table.csv was written) `table`: its headline columns as text.

    Raises:
        UsageError: for a bad sweep file, parameter, map file, worker count or scheduler.
    """
    sweep_file, out_dir = Path(sweep_file), Path(out_dir)
    spec = load_sweep(sweep_file)
    if ":" in spec.runner:
        _check_user_runner(spec.runner)
    if not 1 <= workers <= 256:
        raise UsageError(f"--workers: got {workers}; allowed 1..256")
    if sets and spec.runner == "channel":
        raise UsageError("--set: the channel runner has no scenario; set its parameters in "
                         "sweep.grid")
    pts = points(spec, sets)
    check_maps(pts)
    runs_dir = Path(out_dir) / "runs"
    try:
        runs_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"--out: cannot create {out_dir}: {exc.strerror}") from None
    for stale in runs_dir.glob(".*.tmp"):  # a write cut short by a kill: never visible
        stale.unlink(missing_ok=True)
    done = finished_ids(runs_dir)
    todo = [p for p in pts if p.run_id not in done]
    errors: list[dict[str, str]] = []
    wall_s = 0.0
    try:
        if todo:
            errors, wall_s = _run_on_dask(todo, runs_dir, workers, scheduler, progress)
        files = aggregate(spec, pts, Path(out_dir))
    except KeyboardInterrupt:
        # Every finished run is already on disk (write_row): say so, and how to go on.
        saved = len(finished_ids(runs_dir) & {p.run_id for p in pts})
        raise KeyboardInterrupt(
            f"interrupted: {saved} of {len(pts)} runs saved in {runs_dir}; "
            "run the same command again to resume (saved runs are skipped)"
        ) from None
    rep: dict[str, Any] = {
        "sweep": spec.path,
        "netsim_version": __version__,
        # each row records its own stack; a grid over stack.impl gives more than one
        "stacks": sorted({p.config.stack.impl for p in pts if isinstance(p.config, SimConfig)}),
        "runs_total": len(pts),
        "runs_skipped": len(pts) - len(todo),
        "runs_ran": len(todo),
        "runs_failed": len(errors),
        "errors": errors,
        # from the first submission to the last result: cluster start-up and the workers'
        # imports are not in it
        "wall_s": round(wall_s, 3),
        "runs_per_s": round(len(todo) / wall_s, 4) if todo and wall_s > 0 else None,
        "out": str(out_dir),
        "files": files,
    }
    if "table.csv" in files:
        rep["table"] = table_text(spec, out_dir / "table.csv")
    return rep


def table_text(spec: SweepSpec, table_path: Path) -> str:
    """Return a written table.csv as text: the headline columns (all, with no figure's y)."""
    import pandas as pd

    table = pd.read_csv(table_path)
    if spec.runner == "compare":
        cols = compare_headline_columns(table, spec.fig_ys or ("tfrr",))
        return str(table[cols].to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    cols = headline_columns(table, spec.fig_y) if spec.fig_y else list(table.columns)
    return str(table[cols].to_string(index=False))


def _warm(runner: str) -> None:
    """Import what a run needs, once per worker, before the clock starts."""
    if runner in ("simulation", "compare"):
        importlib.import_module("netsim.runs.engine_run")
    elif runner == "budget":
        importlib.import_module("netsim.reports.budget")
    elif runner == "channel":
        importlib.import_module("netsim.engine.channel")
    else:
        importlib.import_module(runner.partition(":")[0])


@contextlib.contextmanager
def _children_ignore_sigint() -> Iterator[None]:
    """Start processes with SIGINT ignored (an ignored signal stays ignored across exec).

    A terminal's Ctrl-C reaches the whole process group: Dask's worker processes would each
    print a traceback. Only this process acts on it (it stops the cluster and says what is
    saved). A Ctrl-C pressed during the few seconds the workers start is lost.
    """
    if threading.current_thread() is not threading.main_thread():
        yield  # signal handlers can only be set from the main thread
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _run_on_dask(
    todo: list[Point], runs_dir: Path, workers: int, scheduler: str | None, progress: bool
) -> tuple[list[dict[str, str]], float]:
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    try:
        if scheduler:
            try:
                client = Client(scheduler, timeout=5)
            except (OSError, TimeoutError) as exc:
                raise UsageError(f"--scheduler: cannot reach {scheduler!r}: {exc}") from None
        else:
            # One single-threaded process per worker: the simulator is pure Python (GIL).
            # Logs only at CRITICAL: on Ctrl-C a worker whose scheduler went first logs its
            # failed heartbeat at ERROR with a traceback, which the user must not see; a run's
            # own failure comes back in its row and is reported by the sweep itself.
            with _children_ignore_sigint():
                cluster = LocalCluster(n_workers=workers, threads_per_worker=1,
                                       processes=True, dashboard_address=":0",
                                       silence_logs=logging.CRITICAL)
            client = Client(cluster)
        client.run(_warm, todo[0].runner)
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=len(todo), unit="run", file=sys.stderr, leave=False)
        t0 = time.perf_counter()
        futures = [client.submit(execute, p, key=f"run-{p.run_id}", pure=False) for p in todo]
        errors = []
        for fut in as_completed(futures):
            row = fut.result()
            if row.get("error"):
                # failed runs are reported, not recorded: a resume retries them
                errors.append({"run_id": row["run_id"], "error": str(row["error"])})
            else:
                write_row(row, runs_dir)
            if bar is not None:
                bar.update(1)
        wall_s = time.perf_counter() - t0
        if bar is not None:
            bar.close()
        client.close()
        return errors, wall_s
    finally:
        if cluster is not None:
            cluster.close()


def read_rows(runs_dir: Path, run_ids: list[str] | None = None) -> Any:
    """All finished rows as one DataFrame (only `run_ids` when given), in run-id order."""
    import pandas as pd

    ids = sorted(finished_ids(runs_dir) if run_ids is None else
                 set(run_ids) & finished_ids(runs_dir))
    if not ids:
        return pd.DataFrame()
    return pd.concat([pd.read_parquet(runs_dir / f"{i}.parquet") for i in ids],
                     ignore_index=True)


def _finite(values: Any) -> list[float]:
    return [float(v) for v in values if v is not None and math.isfinite(float(v))]


def _mean(values: Any) -> float:
    """Mean of the finite values (NaN when none), summed by math.fsum."""
    xs = _finite(values)
    return math.fsum(xs) / len(xs) if xs else math.nan


def _std(values: Any) -> float:
    """Sample standard deviation (n - 1) of the finite values (NaN below two), by math.fsum."""
    xs = _finite(values)
    if len(xs) < 2:
        return math.nan
    m = math.fsum(xs) / len(xs)
    return math.sqrt(math.fsum((x - m) * (x - m) for x in xs) / (len(xs) - 1))


def aggregate(spec: SweepSpec, pts: list[Point], out_dir: Path) -> list[str]:
    """Write `table.csv` (mean/std/count over seeds per grid point) and `figure.png`."""
    import pandas as pd

    unify_parts(out_dir / "runs")  # every part, so the whole folder reads as one dataset
    df = read_rows(out_dir / "runs", [p.run_id for p in pts])
    if df.empty:
        return []
    keys = [k for k, _ in spec.grid]
    for c in df.columns:  # a metric that is None in some runs (never reached) reads as object
        if df[c].dtype == object and c not in keys:
            vals = [v for v in df[c] if v is not None]
            if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
                df[c] = pd.to_numeric(df[c], errors="coerce")
    df["runs"] = 1
    numeric = [c for c in df.columns if c not in (*keys, "seed", "run_wall_s", "run_cpu_s", "runs")
               and pd.api.types.is_numeric_dtype(df[c]) and not pd.api.types.is_bool_dtype(df[c])]
    # Mean and std by math.fsum (correctly rounded, so the same on every machine and library
    # version: decision 0801), not pandas' reductions, whose order is theirs to change.
    if keys:
        grouped = df.groupby(keys, sort=True)
        table = grouped[numeric].agg([_mean, _std, "count"])
        table.columns = [f"{a}_{b.lstrip('_')}" for a, b in table.columns]
        # `<metric>_count` counts runs where the metric exists; `runs` counts them all
        # One concat and a copy (which consolidates the column blocks), not an insert: pandas
        # warns "highly fragmented" on stderr for an insert or reset_index on the wide table.
        table = pd.concat([grouped["runs"].sum().rename("runs"), table], axis=1).copy()
        table = table.reset_index()
    else:
        table = df[numeric].agg([_mean, _std, "count"])
        table.index = [str(i).lstrip("_") for i in table.index]
    table.to_csv(out_dir / "table.csv", index=not keys)
    files = ["runs/", "table.csv"]
    if spec.runner == "compare":
        files += _compare_outputs(spec, df, table, out_dir)
    elif spec.fig_y:
        missing = [c for c in (*spec.fig_ys, *spec.fig_x) if c not in df.columns]
        if missing and spec.runner != "simulation":
            # simulation, channel and budget columns were checked before running; a user
            # runner's are only known now: a typo must not end in a silent rc 0 without a figure
            raise _err(spec.path, f"sweep.figure: {', '.join(repr(c) for c in missing)} is not "
                       f"a column of the runs; columns: {', '.join(map(str, df.columns))}")
        from netsim.reports.sweep_figure import sweep_figure

        sweep_figure(df, spec.fig_x, spec.fig_ys, spec.bound, out_dir / "figure.png")
        files.append("figure.png")
    return files


def _compare_outputs(spec: SweepSpec, df: Any, table: Any, out_dir: Path) -> list[str]:
    """Write a compare sweep's table.json, table.txt and figure.png (decision 0921)."""
    from netsim.reports.compare_sweep import compare_sweep_figure

    cols = compare_headline_columns(table, spec.fig_ys or ("tfrr",))
    records = [{c: _plain_value(v) for c, v in zip(cols, row, strict=True)}
               for row in table[cols].itertuples(index=False)]
    (out_dir / "table.json").write_text(json.dumps(records, indent=1, allow_nan=False) + "\n")
    (out_dir / "table.txt").write_text(table_text(spec, out_dir / "table.csv") + "\n")
    files = ["table.json", "table.txt"]
    if spec.fig_y:
        compare_sweep_figure(df, spec.fig_x, spec.fig_ys, out_dir / "figure.png")
        files.append("figure.png")
    return files


def _plain_value(v: Any) -> Any:
    """Return a table cell as JSON: numpy scalars as Python numbers, NaN as null."""
    v = v.item() if hasattr(v, "item") else v
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def compare_headline_columns(table: Any, ys: Sequence[str]) -> list[str]:
    """Return a compare table's columns to print: grid keys, each mapper's y mean and std."""
    from netsim.runs.mapper_compare import COMPARE_MAPPERS

    out = headline_columns(table, "")  # the grid keys that vary, and runs
    for y in ys:
        for m in COMPARE_MAPPERS:
            out += [c for c in (f"{m}.{y}_mean", f"{m}.{y}_std") if c in table.columns]
    if "same_trajectories_mean" in table.columns:
        out.append("same_trajectories_mean")
    return out


def headline_columns(table: Any, y: str) -> list[str]:
    """Columns of `table` to print: the grid keys and `y`'s mean/std/count."""
    cols = [c for c in table.columns if not any(
        c.endswith(s) for s in ("_mean", "_std", "_count"))]
    # grid values that never change are noise in a printed table
    cols = [c for c in cols if c == "runs" or table[c].nunique() > 1]
    return cols + [c for c in (f"{y}_mean", f"{y}_std", f"{y}_count") if c in table.columns]


def is_finite(x: Any) -> bool:
    """Whether `x` is a finite number (for plotting: None/NaN are 'never reached')."""
    return isinstance(x, (int, float)) and math.isfinite(x)
