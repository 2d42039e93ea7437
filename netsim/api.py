"""The documented Python API of netsim; every command of the command line is a thin layer over it.

Functions here take plain values (a scenario name or path, overrides, output folders) and
return JSON-ready dicts, so that notebooks and scripts get exactly what `--json` prints.
Errors a user can cause raise `netsim.errors.UsageError`.

    list_scenarios() -> list[tuple[str, str]]
    scenario_schema() -> list[str]
    load(scenario=None, **overrides) -> SimConfig
    budget(scenario=None, *, radio=None, robots=None, rate_hz=None, budget_bytes=None,
           map_path=None, phy_mbps=1.0, max_utilisation=None, packets_path=None,
           domain_robots=None, all_in_range=False, auth=False) -> dict
    read_packet_trace(path, radio="espnow-v1", mac=None) -> (sizes, deferred_share | None)
    fuzz_merge(rule="scc", examples=200, seed=0, replay=None) -> dict
    run(cfg, out_dir, *, progress=True, gif=None, pcap=None) -> dict
        (summary, files, out, arena: its label; pcap, pcap_frames with pcap)
    sweep(sweep_file, out_dir, *, workers=2, scheduler=None, progress=True) -> dict
        (netsim.runs.sweep.run_sweep)
    compare(out_dir, *, seeds=1, scenario=None, robots=None, duration_s=None, map_path=None,
            progress=True) -> dict
    forged(scenario="forged_robot", *, forgers=(0,), attacks=ATTACKS, auth=False, clip=False,
           insider=False, duration_s=None, seed=None) -> dict
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from netsim import provenance
from netsim.errors import UsageError
from netsim.runs.sweep import run_sweep as sweep  # noqa: F401 (api.sweep: run or resume one)
from netsim.scenario import (
    Override,
    SimConfig,
    describe_builtins,
    load_scenario,
    schema_lines,
)

REPO_ROOT = Path(__file__).resolve().parent.parent


def list_scenarios() -> list[tuple[str, str]]:
    """Built-in scenarios as (name, one-line description), in name order."""
    return describe_builtins()


def scenario_schema() -> list[str]:
    """Every scenario key with its default and allowed values, one line each."""
    return schema_lines()


def load(scenario: str | None = None, **overrides: Any) -> SimConfig:
    """Load a scenario (built-in name or .toml path) with command-line style overrides.

    Args:
        scenario: built-in name or path; None = the default (`randomized_clutter`).
        **overrides: `robots`, `duration`, `seed`, `stack`, `mapper`, `merge`, `radio`, `map`,
            `budget`, `rate`, `dissemination` (None values are ignored).

    Raises:
        UsageError: for a bad file, key or value (the message names it).
    """
    return load_scenario(scenario, **overrides)


def _size_column(columns: list[str]) -> str | None:
    for name in ("payload_bytes", "bytes", "size_bytes", "frame_bytes", "length_bytes"):
        if name in columns:
            return name
    return None


def read_packet_trace(
    path: Path, radio: str = "espnow-v1", mac: str | None = None
) -> tuple[list[int], float | None]:
    """Sizes of the transmitted packets in a `packets.parquet` trace, and the deferred share.

    The deferred share (None when the trace has no timing columns) counts the frames that
    waited longer than the longest access the MAC (None: the radio's default) takes on an idle
    medium, or never went on air. That bound is the engine's (`netsim.engine.mac.idle_access`
    at the MAC defaults a run uses): with ESP-NOW's DCF, DIFS 50 us + CW 31 x 20 us slots +
    20 us sensing delay = 690 us; with 802.15.4 CSMA-CA, 7 x 320 us + CCA 128 us + turnaround
    192 us = 2560 us; with BLE advertising (ALOHA), 0 us.

    Raises:
        UsageError: if the file cannot be read, has no size column, or the radio or MAC is
            unknown or mismatched.
    """
    import pandas as pd  # heavy; only when a trace is given

    from netsim.engine.mac import MacConfig, idle_access, resolve
    from netsim.engine.radio import profile

    mac_name, radio_name = resolve(mac, radio, "mac", "radio")
    idle_max_us = idle_access(MacConfig(kind=mac_name), profile(radio_name)).max_us

    try:
        df = pd.read_parquet(path)
    except (OSError, ValueError) as exc:
        raise UsageError(f"--packets: cannot read {path}: {exc}") from None
    col = _size_column(list(df.columns))
    if col is None:
        raise UsageError(
            f"--packets: {path} has no packet-size column; allowed a trace with one of "
            "payload_bytes, bytes, size_bytes, frame_bytes, length_bytes"
        )
    deferred = None
    if {"start_us", "enqueue_us"} <= set(df.columns) and len(df):
        wait_us = df["start_us"] - df["enqueue_us"]
        deferred = float(((df["start_us"] < 0) | (wait_us > idle_max_us)).mean())
    if "start_us" in df.columns:  # netsim's trace: frames never sent have start_us < 0
        df = df[df["start_us"] >= 0]
    if "event" in df.columns:  # a trace of tx and rx rows: count each packet once
        df = df[df["event"].astype(str).str.lower().isin(["tx", "send", "sent"])]
    sizes = [int(v) for v in df[col].tolist()]
    if not sizes:
        raise UsageError(f"--packets: {path} holds no transmitted packets")
    return sizes, deferred


def budget(
    scenario: str | None = None,
    *,
    radio: str | None = None,
    robots: int | None = None,
    rate_hz: float | None = None,
    budget_bytes: int | None = None,
    map_path: str | None = None,
    phy_mbps: float = 1.0,
    max_utilisation: float | None = None,
    packets_path: Path | None = None,
    domain_robots: int | None = None,
    all_in_range: bool = False,
    auth: bool = False,
    sets: Sequence[Override] = (),
) -> dict[str, Any]:
    """Packet-budget report for a scenario; see `netsim.reports.budget.analyse`.

    A budget above the radio's MTU is not bad input here: the report says it does not fit.
    `max_utilisation` None is the report's default (`DEFAULT_MAX_UTILISATION`).
    `sets` are `--set` overrides in command-line order (`netsim.scenario.Override`).

    Raises:
        UsageError: for a bad scenario, override, PHY rate, utilisation limit or domain.
    """
    from netsim_protocol._generated import AUTH_TRAILER_BYTES

    from netsim.reports import budget as rb

    if max_utilisation is None:
        max_utilisation = rb.DEFAULT_MAX_UTILISATION
    cfg = load_scenario(
        scenario, fit_radio=False, radio=radio, robots=robots, rate=rate_hz,
        budget=budget_bytes, map=map_path, sets=sets,
    )
    if cfg.radio.profile.startswith("espnow") and phy_mbps not in rb.WIFI_B_RATES_MBPS:
        raise UsageError(
            f"--phy-mbps: got {phy_mbps:g}; allowed one of "
            + ", ".join(f"{r:g}" for r in rb.WIFI_B_RATES_MBPS)
        )
    if not 0.0 < max_utilisation <= 1.0:
        raise UsageError(f"--max-utilisation: got {max_utilisation:g}; allowed 0 < value <= 1")
    sizes, deferred = (None, None)
    if packets_path is not None:
        sizes, deferred = read_packet_trace(packets_path, cfg.radio.profile, cfg.radio.mac_kind)
    rep = rb.analyse(
        cfg,
        packet_sizes=sizes,
        phy_mbps=phy_mbps,
        max_utilisation=max_utilisation,
        firmware_root=REPO_ROOT,
        domain_robots=domain_robots,
        all_in_range=all_in_range,
        auth_trailer_bytes=AUTH_TRAILER_BYTES if auth else None,
    )
    rep["deferred_share_measured"] = deferred
    return rep


def fuzz_merge(
    rule: str = "scc", examples: int = 200, seed: int = 0, replay: str | None = None
) -> dict[str, Any]:
    """Check the lattice laws of a merge rule; see `netsim.reports.merge_laws`.

    Args:
        rule: `scc`, `mean`, `lww` or `module:function` (module on sys.path or in the
            current folder).
        examples: hypothesis examples per law (>= 1).
        seed: seed of the search; one seed gives identical output.
        replay: instead of searching, check one counterexample given as the JSON text of a
            report's `counterexample_data`.

    Raises:
        UsageError: for an unknown rule, a bad example count or a bad replay.
    """
    import json

    from netsim.reports import merge_laws

    if examples < 1:
        raise UsageError(f"--examples: got {examples}; allowed an integer >= 1")
    resolved = merge_laws.resolve_rule(rule)
    if replay is not None:
        try:
            data = json.loads(replay)
        except ValueError as exc:
            raise UsageError(f"--replay: not JSON ({exc}); allowed the JSON object of a "
                             "counterexample_data") from None
        return merge_laws.replay(resolved, data)
    return merge_laws.check_rule(resolved, examples=examples, seed=seed)


def forged(
    scenario: str | None = "forged_robot",
    *,
    forgers: tuple[int, ...] = (0,),
    attacks: tuple[str, ...] | None = None,
    auth: bool = False,
    clip: bool = False,
    insider: bool = False,
    duration_s: float | None = None,
    seed: int | None = None,
    out_file: Path | None = None,
) -> dict[str, Any]:
    """Run a scenario with forging transmitters (`netsim.runs.forged`); its headline figures.

    Args:
        scenario: built-in name or .toml path (default `forged_robot`).
        forgers: robot ids that carry a forging transmitter.
        attacks: the attack kinds cycled per tick (None: all of `netsim.runs.forged.ATTACKS`).
        auth: every honest node seals and checks frames.
        clip: receive-side plausibility caps (`netsim_protocol.plausibility.DEFAULT_CAPS`).
        insider: the forger holds the swarm key (needs `auth`).
        duration_s: simulated seconds (None: the scenario's).
        seed: the run's seed (None: the scenario's).
        out_file: also write the figures there as JSON (sorted keys, NaN as null).

    Every input is read before the run and before `out_file` is written: the scenario and
    its map files, the forgers, and that `out_file` can be a file (its folder exists).

    Raises:
        UsageError: for a bad scenario or map, a forger that is not a robot, an unknown
            attack, `insider` without `auth`, or an `out_file` that cannot be written.
    """
    from netsim_protocol.plausibility import DEFAULT_CAPS

    from netsim.runs.forged import ATTACKS, AdversarySpec, run_forged, summary

    spec = AdversarySpec(forgers=tuple(forgers),
                         attacks=ATTACKS if attacks is None else tuple(attacks), auth=auth,
                         clip=DEFAULT_CAPS if clip else None, insider=insider)
    from netsim.runs.swarm import check_map_files

    cfg = load_scenario(scenario, duration=duration_s, seed=seed)
    check_map_files(cfg)
    if out_file is not None and (Path(out_file).is_dir() or not Path(out_file).parent.is_dir()):
        raise UsageError(f"--out: cannot write {out_file}: "
                         + ("it is a folder" if Path(out_file).is_dir() else "no such folder"))
    rep = {**summary(run_forged(cfg, spec)), **provenance(cfg.stack.impl)}
    if out_file is not None:
        text = json.dumps(_jsonable(rep), sort_keys=True, allow_nan=False, indent=1)
        try:
            Path(out_file).write_text(text + "\n", encoding="utf-8")
        except OSError as exc:
            raise UsageError(f"--out: cannot write {out_file}: {exc.strerror}") from None
    return rep


GIF_MAX_SIM_S = 120.0  # "short runs": a GIF of a longer run is large and says little more


def _progress_bar(total_s: float, enabled: bool) -> tuple[Any, Any]:
    """Make a tqdm bar on stderr (sim time, real-time factor) and its progress callback."""
    if not enabled:
        return None, None
    from tqdm import tqdm

    bar = tqdm(total=round(total_s, 3), unit="sim-s", file=sys.stderr, leave=False,
               bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} sim-s "
               "[{elapsed}<{remaining}{postfix}]")

    def update(sim_s: float, wall_s: float) -> None:
        bar.n = round(min(sim_s, total_s), 3)
        bar.set_postfix_str(f"x{sim_s / wall_s:.1f} real time" if wall_s > 0 else "")
        bar.refresh()

    return bar, update


def run(
    cfg: SimConfig,
    out_dir: Path,
    *,
    progress: bool = True,
    gif: bool | None = None,
    pcap: Path | None = None,
) -> dict[str, Any]:
    """Run one scenario and write its results and figures into `out_dir`.

    Writes summary.json, timeseries.parquet, packets.parquet, maps.png (ground truth beside
    the merged maps), disagreement.png (per-cell disagreement), curves.png (IoU,
    disagreement, bytes on air, energy over time), contact_graph.png and, for runs of at most
    `GIF_MAX_SIM_S` simulated seconds (or when `gif` is True), run.gif. With `pcap`, every
    frame on air as pcapng in its radio's framing (`netsim.reports.pcap`), for Wireshark with
    protocol/wireshark/netsim.lua.

    Returns:
        {"summary": the run's summary, "files": names written, "out": the folder}; with
        `pcap`, also "pcap": its path and "pcap_frames": the frames in it.

    Raises:
        UsageError: if `out_dir` cannot be created or the scenario cannot run.
    """
    from netsim.reports import figures
    from netsim.reports.parquet import write_parquet_atomic
    from netsim.runs.engine_run import run_simulation

    out_dir = _make_out_dir(cfg, out_dir)
    bar, update = _progress_bar(cfg.run.duration_s, progress)
    try:
        result = run_simulation(cfg, progress=update, keep_frames=pcap is not None)
    finally:
        if bar is not None:
            bar.close()
    files = []
    (out_dir / "summary.json").write_text(
        json.dumps(_jsonable(result.summary), indent=2, sort_keys=True) + "\n"
    )
    files.append("summary.json")
    write_parquet_atomic(result.timeseries, out_dir / "timeseries.parquet", cfg.stack.impl)
    write_parquet_atomic(result.packets, out_dir / "packets.parquet", cfg.stack.impl)
    files += ["timeseries.parquet", "packets.parquet"]
    figures.maps_figure(result, out_dir / "maps.png")
    figures.disagreement_figure(result, out_dir / "disagreement.png")
    figures.curves_figure(result.timeseries, out_dir / "curves.png", label=cfg.name)
    figures.contact_graph_figure(result, out_dir / "contact_graph.png")
    files += ["maps.png", "disagreement.png", "curves.png", "contact_graph.png"]
    want_gif = gif if gif is not None else cfg.run.duration_s <= GIF_MAX_SIM_S
    if want_gif and figures.trajectory_gif(result, out_dir / "run.gif") is not None:
        files.append("run.gif")
    rep: dict[str, Any] = {"summary": _jsonable(result.summary), "files": files,
                           "out": str(out_dir), "arena": result.arena.name}
    if pcap is not None:
        from netsim.reports.pcap import write_pcap

        assert result.frames is not None
        try:
            rep["pcap_frames"] = write_pcap(
                Path(pcap), cfg.radio.profile, result.packets, result.receptions, result.frames,
                comment=f"netsim {cfg.name}, {cfg.robots} robots, seed {cfg.run.seed}, "
                        f"radio {cfg.radio.profile}; times are simulated, from 0")
        except OSError as exc:
            raise UsageError(f"--pcap: cannot write {pcap}: {exc.strerror}") from None
        rep["pcap"] = str(pcap)
    return rep


def _make_out_dir(cfg: SimConfig, out_dir: str | Path) -> Path:
    """Read the scenario's map files first (a bad map writes nothing), then make `--out`.

    Raises:
        UsageError: for a bad map, or an `--out` that cannot be created.
    """
    from netsim.runs.swarm import check_map_files

    check_map_files(cfg)
    path = Path(out_dir)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"--out: cannot create {path}: {exc.strerror}") from None
    return path


def _jsonable(obj: Any) -> Any:
    """Plain JSON types (numpy scalars -> Python, NaN/inf -> None)."""
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if hasattr(obj, "item") and callable(obj.item):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def compare(
    out_dir: Path,
    *,
    seeds: int = 1,
    scenario: str | None = None,
    robots: int | None = None,
    duration_s: float | None = None,
    map_path: str | None = None,
    progress: bool = True,
    sets: Sequence[Override] = (),
    figures: bool = False,
) -> dict[str, Any]:
    """Run ATOP/log-odds/Bresenham (SCC) and ATOP with mean merge on identical trajectories.

    `sets` are `--set` overrides in command-line order, applied to the base scenario.
    `figures` also draws the paper's Fig. 8 and Fig. 9 from the same runs, each beside the
    value the paper states (`netsim.reports.paper_figures`; decision 0925), and fits the
    coverage curve with a logistic; compare.json names the files and records the fit.

    Per seed the ATOP + SCC run drives and every other variant replays its recorded commands
    (`run_simulation(..., drive=...)`), so trajectories and sensor noise are identical.

    Also runs SCC and mean with the robots standing still and all in radio range, which
    isolates the merge: there SCC must reach zero disagreement and mean, per the paper, never
    stabilises. Writes compare.png (TFRR beside the paper's; disagreement SCC vs mean, moving
    and standing) and compare.json into `out_dir`.

    Returns:
        {"scenario", "robots", "duration_s", "seeds", "variants": [per-variant rows],
        "standing": [SCC and mean rows], "files"}.

    Raises:
        UsageError: for a bad scenario, override or seed count, or `figures` with a run too
            short for the coverage fit (checked before any run).
    """
    from netsim.reports import compare as rc
    from netsim.runs.engine_run import run_simulation

    if not 1 <= seeds <= 1000:
        raise UsageError(f"--seeds: got {seeds}; allowed 1..1000")
    base = load_scenario(scenario, robots=robots, duration=duration_s, map=map_path, sets=sets)
    from netsim.runs.mapper_compare import stack_for
    from netsim.scenario import apply_dotted, with_overrides

    # On the firmware stack a variant the firmware lacks (log-odds, the mean merge) runs on the
    # Python stack, as in a compare sweep (decision 0921): the stacks are bit-identical in
    # everything else and the replayed commands fix the trajectory (decision 0985).
    stacks = {(mapper, merge): stack_for(base, mapper, merge)
              for mapper, merge in rc.VARIANTS}
    for mapper, merge in rc.VARIANTS:  # every variant is checked before the first runs
        with_overrides(base, mapper=mapper, merge=merge, stack=stacks[(mapper, merge)])
    if figures:
        from netsim.reports.paper_figures import MIN_FIT_SAMPLES

        # one map sample a second, the first at 1 s: the fit needs MIN_FIT_SAMPLES of them
        if base.run.duration_s < MIN_FIT_SAMPLES:
            raise UsageError(
                f"--figures: the coverage fit needs at least {MIN_FIT_SAMPLES} map samples "
                f"(one per second from 1 s); got --duration {base.run.duration_s:g} s; "
                f"allowed >= {MIN_FIT_SAMPLES} s")
    out_dir = _make_out_dir(base, out_dir)

    runs: dict[tuple[str, str], list[Any]] = {}
    total = len(rc.VARIANTS) * seeds
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=total, unit="run", file=sys.stderr, leave=False)
    for seed in range(seeds):
        # The first variant (ATOP + SCC) drives; every other variant replays its recorded
        # commands, so all of them see identical trajectories and sensor noise.
        reference: Any = None
        for mapper, merge in rc.VARIANTS:
            cfg = with_overrides(base, mapper=mapper, merge=merge, seed=base.run.seed + seed,
                                 stack=stacks[(mapper, merge)])
            result = run_simulation(
                cfg, drive=None if reference is None else reference.commands)
            reference = reference or result
            runs.setdefault((mapper, merge), []).append(result)
            if bar is not None:
                bar.update(1)
    if bar is not None:
        bar.close()
    # The merge alone: robots standing still and all in range, so that the maps stop changing
    # once the counters saturate and only the merge decides whether they agree.
    standing: dict[str, list[Any]] = {}
    still = apply_dotted(base, {"swarm.speed_mps": 0.0,
                                "radio.range_m": rc.covering_range_m(base)}, base.source)
    for merge in ("scc", "mean"):
        for seed in range(seeds):
            cfg = with_overrides(still, merge=merge, seed=base.run.seed + seed,
                                 stack=stack_for(still, still.stack.mapper, merge))
            standing.setdefault(merge, []).append(run_simulation(cfg))
    rows = rc.summarise(runs)
    standing_rows = rc.summarise_standing(standing)
    rc.compare_figure(rows, runs, out_dir / "compare.png", standing)
    extra: dict[str, Any] = {}
    files = ["compare.png"]
    if figures:
        from netsim.reports.paper_figures import write_figures

        extra = write_figures(runs, out_dir, scenario=base.name, robots=base.robots,
                              duration_s=base.run.duration_s, cfg=base)
        files += [f["file"] for f in extra["figures"]]
    rep = {
        "scenario": base.name,
        "robots": base.robots,
        "duration_s": base.run.duration_s,
        "seeds": [base.run.seed + k for k in range(seeds)],
        "variants": _jsonable(rows),
        "standing": _jsonable(standing_rows),
        "files": [*files, "compare.json"],
        # the stack each variant ran on (Python where the firmware lacks the mapper or merge)
        "stacks": {f"{m}+{g}": st for (m, g), st in stacks.items()},
        **_jsonable(extra),
        "out": str(out_dir),
        **provenance(base.stack.impl),
    }
    (out_dir / "compare.json").write_text(json.dumps(rep, indent=2, sort_keys=True) + "\n")
    return rep
