"""Print issue 12's acceptance figures: consensus against what the contacts allow, per policy.

    .venv/bin/python benchmarks/bench_consensus.py [--quick] [--policies refresh,digest,paper]
        [--ns 6,12] [--bs 1,2,4] [--losses 0,0.2] [--duration S] [--contacts-only]
        [--set stack.digest.answer_blocks_per_tick=1 ...]

Per dissemination policy (`stack.dissemination`; a policy this build does not have prints
"not available"):
1. scripted ring and line contacts, standing robots, n = 6, 12, 24, B = 1, 2, 4 steps, loss 0
   and 0.2 (a settle phase after 10 s): consensus time (from the settle start),
   `consensus_lower_bound_s`, their ratio, and a least-squares line of consensus time against
   (n - 1) * B; update latency p95 beside its bound;
2. the default room (8 robots, 0.5 m range; 600 s) and `clutter_40` (420 s) with
   `run.settle_s` = 300 s, each case under every policy, one run at a time, stopped once
   agreement held for `--hold` s (`run.stop_after_agreement_s`, decision 0963): consensus
   time from the settle start against `consensus_lower_bound_s`, the disagreement left at
   the end, update latency p95 (updates made while exploring) against its bound;
3. map-record bytes on air per second once every robot's state agrees: `digest` against
   `refresh` over the same window (bytes past header and CRC: records and digest section);
4. the channel load, beacons included, in `lab_hall_40` and `clutter_40` as `netsim budget`
   reports it for the packet sizes a run measured (`--load-duration`, from the start), with
   the report's modelled load at consistency beside it.
`--parts`, `--rooms` pick what runs.
Every run uses `--stack firmware` (`--stack python`: the same bytes, for tracing). `--quick`
runs a small subset (n = 6, B = 1 and 2, a 60 s room with a 30 s settle, 5 s load runs; no
clutter_40 consensus run) in a few minutes. The bound column is `consensus_lower_bound_s`
(with 0937's bytes bound); `bnd0824` the bound before it, printed beside it.
Figures, never timings: nothing here is a test.
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

import numpy as np
from netsim_protocol._generated import CRC_BYTES, HEADER_BYTES

from netsim import api
from netsim.errors import UsageError
from netsim.reports.budget import analyse
from netsim.runs.engine_run import run_simulation
from netsim.scenario import SCHEMA, apply_dotted

POLICIES = ("paper", "refresh", "digest")
SETTLE_S = [10.0]
"""Part 1's settle start (`--settle`)."""


def policy_params(policy: str) -> dict[str, Any] | None:
    """Scenario overrides selecting `policy`, or None when this build does not have it."""
    field = SCHEMA["stack"].get("dissemination")
    if field is None:
        return {} if policy == "refresh" else None  # refresh is the only behaviour there is
    if field.choices is not None and policy not in field.choices:
        return None
    return {"stack.dissemination": policy}


STACK = ["firmware"]
"""The stack every run uses (`--stack`; the Python stack gives the same bytes, for tracing)."""


def run(name: str | None, params: dict[str, Any]) -> Any:
    """Run a scenario with dotted overrides on the chosen stack (firmware by default)."""
    cfg = api.load(name, stack=STACK[0])
    return run_simulation(apply_dotted(cfg, params, "bench_consensus"))


def record_bytes_per_s(result: Any, start_s: float, end_s: float | None = None) -> float | None:
    """Bytes past the header and CRC (map records and the digest section; the pose beacon is
    the header) per second of frames that started on air in [start_s, end_s) (end: the run's
    end); None when the window is empty. The packet trace has sizes, not record kinds, so a
    digest section counts here too: for `digest` this over-counts its map-record bytes."""
    end_s = result.summary["sim_s"] if end_s is None else min(end_s, result.summary["sim_s"])
    span_s = end_s - start_s
    if span_s <= 0:
        return None
    p = result.packets
    win = p[(p["start_us"] >= int(start_s * 1e6)) & (p["start_us"] < int(end_s * 1e6))]
    return float((win["bytes"] - HEADER_BYTES - CRC_BYTES).clip(lower=0).sum()) / span_s


def agreed_since_s(result: Any) -> float | None:
    """When every robot's state agreed for good (simulated s from the run's start; None:
    never)."""
    s = result.summary
    if s["state_consensus_time_s"] is None:
        return None
    return (s["settle_s"] or 0.0) + s["state_consensus_time_s"]


def record_bytes_per_s_at_consistency(result: Any) -> float | None:
    """Map-record bytes on air per second from state agreement to the end (None: never)."""
    start_s = agreed_since_s(result)
    return None if start_s is None else record_bytes_per_s(result, start_s)


def fmt(x: Any, nd: int = 2) -> str:
    """A figure for the table ('never' for None)."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "never"
    return f"{x:.{nd}f}" if isinstance(x, float) else str(x)


def fmt_ratio(x: float | None, bound: float | None) -> str:
    """x / bound for the table: 'never' when x is None, '0/0' when both are 0 (agreed at the
    settle start, where the contacts needed no time either), '-' for a missing bound."""
    if x is None:
        return "never"
    if not bound:
        return "0/0" if x == 0 and bound == 0 else "-"
    return fmt(x / bound)


def fit_line(xs: list[int], ys: list[float], label: str) -> None:
    """Print a least-squares line of consensus time against (n - 1) B."""
    if len(set(xs)) >= 2:
        slope, icpt = np.polyfit(np.array(xs, float), np.array(ys, float), 1)
        print(f"fit ({label}): state consensus time = {slope:.3f} s x (n-1)B + {icpt:.3f} s "
              f"over {len(xs)} runs that agreed")
    else:
        print(f"fit ({label}): not enough runs that agreed ({len(xs)})")


def contacts_table(policy: str, base: dict[str, Any], quick: bool,
                   ns: tuple[int, ...] | None = None, bs: tuple[int, ...] | None = None,
                   duration_s: float | None = None,
                   losses: tuple[float, ...] = (0.0, 0.2)) -> None:
    """Part 1: scripted ring and line contacts (`ns`, `bs`, `losses`, `duration_s` narrow
    the grid)."""
    ns = ns or ((6,) if quick else (6, 12, 24))
    bs = bs or ((1, 2) if quick else (1, 2, 4))
    duration, settle = (40.0, SETTLE_S[0]) if quick else (120.0, SETTLE_S[0])
    duration = duration_s or duration
    print(f"\n[{policy}] scripted contacts, standing robots, settle at {settle:g} s, "
          f"{duration:g} s runs")
    print(f"{'sched':5} {'n':>3} {'B':>2} {'loss':>4} {'cons_s':>7} {'state_s':>7} "
          f"{'bound_s':>7} {'bnd0824':>7} {'ratio':>6} {'lat95_s':>7} {'lbnd95_s':>8} "
          f"{'rec_B/s':>8}")
    xs, ys = [], []
    per_sched: dict[str, tuple[list[int], list[float]]] = {"ring": ([], []), "line": ([], [])}
    ratios: list[float | None] = []
    for sched in ("ring", "line"):
        for n in ns:
            for b in bs:
                if sched == "ring" and not (b == 1 or n >= 2 * b):
                    continue
                for loss in losses:
                    params = {**base, "contacts.schedule": sched, "swarm.robots": n,
                              "contacts.window_steps": b, "swarm.speed_mps": 0.0,
                              "radio.loss": "bernoulli", "radio.loss_p": loss,
                              "run.duration_s": duration, "run.settle_s": settle}
                    try:
                        r = run("contacts_ring", params)
                    except UsageError as exc:
                        print(f"{sched:5} {n:3} {b:2} {loss:4.1f} refused: {exc}")
                        continue
                    s = r.summary
                    c, lb = s["state_consensus_time_s"], s["consensus_lower_bound_s"]
                    ratio = c / lb if c is not None and lb else None
                    ratios.append(ratio)
                    if c is not None:
                        xs.append((n - 1) * b)
                        ys.append(c)
                        per_sched[sched][0].append((n - 1) * b)
                        per_sched[sched][1].append(c)
                    print(f"{sched:5} {n:3} {b:2} {loss:4.1f} {fmt(s['consensus_time_s']):>7} "
                          f"{fmt(c):>7} {fmt(lb):>7} "
                          f"{fmt(s.get('consensus_lower_bound_0824_s')):>7} {fmt(ratio):>6} "
                          f"{fmt(s['update_latency_p95_s']):>7} "
                          f"{fmt(s['update_latency_bound_p95_s']):>8} "
                          f"{fmt(record_bytes_per_s_at_consistency(r), 0):>8}")
    agreed = [x for x in ratios if x is not None]
    print(f"agreed in {len(agreed)} of {len(ratios)} runs; within 2x of the bound in "
          f"{sum(x <= 2.0 for x in agreed)}; ratio to the bound "
          f"{fmt(min(agreed) if agreed else None)}..{fmt(max(agreed) if agreed else None)}")
    fit_line(xs, ys, "all")
    for sched, (sx, sy) in per_sched.items():
        fit_line(sx, sy, sched)


ROOM_CASES = ("room", "clutter_40")
"""Part 2's cases (`--rooms`): the default room (8 robots, 0.5 m range) and clutter_40."""


def room_case(case: str, quick: bool, duration_s: float | None) -> tuple[str | None,
                                                                         dict[str, Any]]:
    """The scenario and overrides of one part-2 case (`duration_s` None: the default)."""
    if case == "room":
        return None, {"swarm.robots": 8, "radio.range_m": 0.5,
                      "run.duration_s": duration_s or (60.0 if quick else 600.0),
                      "run.settle_s": 30.0 if quick else 300.0}
    return case, {"run.duration_s": duration_s or 420.0, "run.settle_s": 300.0}


def rooms(policies: list[tuple[str, dict[str, Any]]], quick: bool,
          cases: tuple[str, ...] = ROOM_CASES, duration_s: float | None = None,
          hold_s: float = 30.0) -> None:
    """Part 2 (and 3): each case under every policy, one run at a time; then the map-record
    bytes at consistency, digest against refresh."""
    for case in cases:
        if quick and case != "room":
            print(f"\n{case} with run.settle_s = 300: skipped in --quick")
            continue
        name, params = room_case(case, quick, duration_s)
        if hold_s > 0:
            params["run.stop_after_agreement_s"] = hold_s
        label = name or "default room"
        print(f"\n{label}: {params} (every robot's view agreed for "
              f"{hold_s:g} s stops the run, decision 0963)" if hold_s > 0 else f"\n{label}: "
              f"{params}", flush=True)
        print(f"{'policy':8} {'sim_s':>6} {'cons_s':>7} {'state_s':>7} {'bound_s':>7} "
              f"{'ratio':>6} {'dis_end':>7} {'lat95_s':>7} {'lbnd95_s':>8} {'lratio':>6} "
              f"{'reach':>5} {'rec_B/s':>8} {'wall_s':>6}")
        results: dict[str, Any] = {}
        for policy, base in policies:
            r = run(name, {**base, **params})
            results[policy] = r
            s = r.summary
            c, lb = s["state_consensus_time_s"], s["consensus_lower_bound_s"]
            lat, lbnd = s["update_latency_p95_s"], s["update_latency_bound_p95_s"]
            print(f"{policy:8} {s['sim_s']:6.1f} {fmt(s['consensus_time_s']):>7} {fmt(c):>7} "
                  f"{fmt(lb):>7} {fmt_ratio(c, lb):>6} "
                  f"{fmt(s['disagreement_final']):>7} {fmt(lat):>7} {fmt(lbnd):>8} "
                  f"{fmt_ratio(lat, lbnd):>6} "
                  f"{fmt(s['updates_reached_all_share'], 3):>5} "
                  f"{fmt(record_bytes_per_s_at_consistency(r), 0):>8} "
                  f"{fmt(s['wall_s'], 0):>6}", flush=True)
            why = s.get("state_consensus_reason") or s.get("consensus_reason")
            if why:
                print(f"    {policy}: {why}")
            if s.get("consensus_bound_note"):
                print(f"    {policy} bound note: {s['consensus_bound_note']}")
        consistency_bytes(label, results)


def consistency_bytes(label: str, results: dict[str, Any]) -> None:
    """Part 3: map-record bytes per second once every state agrees, `digest` against
    `refresh` over the same window (from digest's agreement to its run's end; refresh's own
    agreement window beside it when it agreed)."""
    d, f = results.get("digest"), results.get("refresh")
    if d is None or f is None:
        return
    t0 = agreed_since_s(d)
    if t0 is None:
        print(f"{label}: digest never agreed: no bytes at consistency to compare")
        return
    t1 = d.summary["sim_s"]
    dig = record_bytes_per_s(d, t0)
    tf = agreed_since_s(f)
    refresh_agreed = ("never agreed" if tf is None else f"agreed at {tf:.1f} s, "
                      + ("before the window" if tf <= t0 else "not yet in this window"))
    ref = record_bytes_per_s(f, t0, t1)
    print(f"{label}: bytes past header+CRC per s (records + digest section) over "
          f"[{t0:.1f}, {t1:.1f}) s, every digest state equal: digest {fmt(dig, 1)}, refresh "
          f"{fmt(ref, 1)} (same window; refresh {refresh_agreed})"
          + (f"; cut {100 * (1 - dig / ref):.1f} %" if dig is not None and ref else ""))
    for policy, r in results.items():
        t = agreed_since_s(r)
        if t is not None and policy != "digest":
            print(f"    {policy} at its own consistency [{t:.1f}, {r.summary['sim_s']:.1f}) s: "
                  f"{fmt(record_bytes_per_s(r, t), 1)} B/s")


def channel_load(policies: list[tuple[str, dict[str, Any]]], quick: bool,
                 duration_s: float | None = None) -> None:
    """Part 4: `netsim budget` on measured packet sizes, beacons included; beside it the
    report's own at-consistency model (decision 0870), which no short run reaches."""
    duration = duration_s or (5.0 if quick else 60.0)
    for name in ("lab_hall_40", "clutter_40"):
        print(f"\n{name}: {duration:g} s runs from the start (robots exploring)", flush=True)
        for policy, base in policies:
            r = run(name, {**base, "run.duration_s": duration})
            sizes = r.packets.loc[r.packets["start_us"] >= 0, "bytes"].tolist()
            cfg = apply_dotted(api.load(name, stack=STACK[0]), base, "bench_consensus")
            rep = analyse(cfg, packet_sizes=sizes)
            dis = rep["dissemination"]["policies"][policy]
            load = 100 * rep["utilisation_max"]
            print(f"[{policy}] {name}: channel load {load:.1f} % of capacity "
                  f"(mean frame {rep['packet_bytes']['mean']:.1f} B over {len(sizes)} frames, "
                  f"beacons included; {rep['collision_domain_robots']} robots a domain; fits = "
                  f"{rep['fits']}); modelled at consistency "
                  f"{100 * dis['consistency']['utilisation_max']:.1f} % "
                  f"({dis['consistency']['frame_bytes_mean']:.1f} B a frame)", flush=True)


def main(argv: list[str] | None = None) -> int:
    """Print the figures; return 0."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a small subset, a few minutes")
    ap.add_argument("--policies", default=",".join(POLICIES),
                    help="comma-separated, from paper, refresh, digest")
    ap.add_argument("--ns", default="", help="robot counts of part 1, e.g. 6,12 (default: all)")
    ap.add_argument("--bs", default="", help="window steps B of part 1, e.g. 1,2,4")
    ap.add_argument("--duration", type=float, default=0.0, help="part 1 run length, s")
    ap.add_argument("--losses", default="0,0.2", help="loss probabilities of part 1")
    ap.add_argument("--contacts-only", action="store_true", help="part 1 only (= --parts contacts)")
    ap.add_argument("--parts", default="contacts,rooms,load",
                    help="comma-separated, from contacts (1), rooms (2 and 3), load (4)")
    ap.add_argument("--rooms", default=",".join(ROOM_CASES),
                    help="part 2's cases, from room (the default room), clutter_40")
    ap.add_argument("--room-duration", type=float, default=0.0,
                    help="part 2 run length, s (default 600 for the room, 420 for clutter_40)")
    ap.add_argument("--hold", type=float, default=30.0,
                    help="part 2's run.stop_after_agreement_s (0: run to the duration)")
    ap.add_argument("--load-duration", type=float, default=0.0,
                    help="part 4 run length, s (default 60; 5 with --quick)")
    ap.add_argument("--stack", choices=("firmware", "python"), default="firmware",
                    help="the stack of every run (default firmware)")
    ap.add_argument("--settle", type=float, default=10.0, help="part 1 settle start, s")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="an extra dotted override for every run (a lever to measure), "
                         "e.g. stack.digest.answer_blocks_per_tick=1; repeatable")
    args = ap.parse_args(argv)
    STACK[0] = args.stack
    SETTLE_S[0] = args.settle
    extra: dict[str, Any] = {}
    for item in args.set:
        key, sep, value = item.partition("=")
        if not sep:
            print(f"--set: {item!r} is not KEY=VALUE", file=sys.stderr)
            return 2
        extra[key] = ({"true": True, "false": False}[value] if value in ("true", "false")
                      else float(value) if "." in value else int(value) if value.isdigit()
                      else value)
    losses = tuple(float(x) for x in args.losses.split(",") if x)
    ns = tuple(int(x) for x in args.ns.split(",") if x) or None
    bs = tuple(int(x) for x in args.bs.split(",") if x) or None
    parts = {"contacts"} if args.contacts_only else set(args.parts.split(","))
    if parts - {"contacts", "rooms", "load"}:
        print(f"--parts: {args.parts!r}; allowed contacts, rooms, load", file=sys.stderr)
        return 2
    cases = tuple(x for x in args.rooms.split(",") if x)
    if set(cases) - set(ROOM_CASES):
        print(f"--rooms: {args.rooms!r}; allowed {', '.join(ROOM_CASES)}", file=sys.stderr)
        return 2
    chosen: list[tuple[str, dict[str, Any]]] = []
    for policy in args.policies.split(","):
        if policy not in POLICIES:
            print(f"--policies: {policy!r}; allowed {', '.join(POLICIES)}", file=sys.stderr)
            return 2
        base = policy_params(policy)
        if base is None:
            print(f"\n[{policy}] not available: this build has no stack.dissemination = "
                  f"{policy!r} (the dissemination policies land with their own branches)")
            continue
        chosen.append((policy, {**base, **extra}))
    if "contacts" in parts:
        for policy, base in chosen:
            contacts_table(policy, base, args.quick, ns, bs, args.duration or None, losses)
    if "rooms" in parts:
        rooms(chosen, args.quick, cases, args.room_duration or None, args.hold)
    if "load" in parts:
        channel_load(chosen, args.quick, args.load_duration or None)
    return 0


if __name__ == "__main__":
    sys.exit(main())
