"""Bytes on air once every map agrees, per dissemination policy, beside `netsim budget`'s model.

    .venv/bin/python benchmarks/bench_load_at_consistency.py [--robots 6] [--losses 0,0.2]
        [--duration 70] [--settle 5] [--hall]

Issue 12's acceptance: "at consistency, map-record bytes on air fall by at least 90 % under
digest against refresh". Engine runs (firmware stack) of standing robots on scripted ring
contacts (B = 1 step of 50 ms), settle phase from `--settle` s; the window starts when every
robot's state agrees (`state_consensus_time_s`) plus the digest policy's way to its quiet
state: a quiet Imax makes the pending sets drain (128 ticks) and Trickle doubles from Imin to
Imax (2 + 4 + ... + 128 = 254 ticks), 20 s in all at 20 Hz. Printed per policy and loss: the
bytes per robot per second beyond the 13 B beacons (records and digest sections together: an
upper bound on the map-record bytes) and in total, beside the analytic figure of
`netsim.reports.budget.dissemination_load`, and the fall of digest against refresh.
`--hall` adds `lab_hall_40` with its 40 robots standing (all in one collision domain): the
measured share of the medium busy once agreed, against the model's utilisation. Figures,
never timings: nothing here is a test. The machine's load changes the wall time only.
"""

from __future__ import annotations

import argparse
import os
import time
from typing import Any

from netsim import api
from netsim.reports.budget import BEACON_BYTES, analyse
from netsim.runs.engine_run import run_simulation
from netsim.scenario import apply_dotted

POLICIES = ("paper", "refresh", "digest")
QUIET_S = 20.0  # drain (128 ticks) + Trickle to Imax (254 ticks) at 20 Hz, rounded up


def window(cfg: Any) -> dict[str, Any]:
    """Run `cfg`; return the frames once consistent and what they cost, or why there are none."""
    r = run_simulation(cfg)
    s = r.summary
    if s["state_consensus_time_s"] is None:
        return {"agreed_s": None, "why": s.get("state_consensus_reason") or "never agreed"}
    t0_s = (s["settle_s"] or 0.0) + s["state_consensus_time_s"] + QUIET_S
    span_s = s["sim_s"] - t0_s
    if span_s <= 0:
        return {"agreed_s": s["state_consensus_time_s"], "why": "agreed too late to measure"}
    p = r.packets
    w = p[(p["start_us"] >= int(t0_s * 1e6)) & (p["status"] == "sent")]
    n = cfg.robots
    beyond = float((w["bytes"] - BEACON_BYTES).sum())
    return {
        "agreed_s": s["state_consensus_time_s"], "span_s": span_s, "frames": len(w),
        "beyond_beacon_per_robot_s": beyond / (n * span_s),
        "total_per_robot_s": float(w["bytes"].sum()) / (n * span_s),
        # medium busy: each frame's airtime (the engine's) per second, one domain
        "airtime_share": float(w["airtime_us"].sum()) * 1e-6 / span_s,
    }


def ring(policy: str, n: int, loss: float, duration_s: float, settle_s: float) -> Any:
    """Standing robots on a B = 1 ring with Bernoulli loss, the firmware stack."""
    return apply_dotted(api.load("contacts_ring", stack="firmware"), {
        "swarm.robots": n, "contacts.window_steps": 1, "swarm.speed_mps": 0.0,
        "radio.loss": "bernoulli", "radio.loss_p": loss, "run.duration_s": duration_s,
        "run.settle_s": settle_s, "stack.dissemination": policy}, "bench_load_at_consistency")


def main(argv: list[str] | None = None) -> int:
    """Print the table; return 0."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", type=int, default=6)
    ap.add_argument("--losses", default="0,0.2")
    ap.add_argument("--duration", type=float, default=70.0)
    ap.add_argument("--settle", type=float, default=5.0)
    ap.add_argument("--hall", action="store_true", help="also lab_hall_40, standing")
    args = ap.parse_args(argv)
    print(f"load average {os.getloadavg()[0]:.1f} at start (2 cores)")
    print(f"ring, B = 1, {args.robots} standing robots, {args.duration:g} s, settle at "
          f"{args.settle:g} s; window from agreement + {QUIET_S:g} s; B/s per robot")
    print(f"{'loss':>4} {'policy':8} {'agreed_s':>8} {'window_s':>8} {'beyond':>8} "
          f"{'model':>8} {'total':>8} {'model':>8} {'wall_s':>6}")
    for loss in (float(x) for x in args.losses.split(",") if x):
        beyond: dict[str, float] = {}
        for policy in POLICIES:
            cfg = ring(policy, args.robots, loss, args.duration, args.settle)
            t = time.monotonic()
            m = window(cfg)
            wall = time.monotonic() - t
            c = analyse(cfg)["dissemination"]["policies"][policy]["consistency"]
            if "frames" not in m:
                print(f"{loss:4.1f} {policy:8} {m['why'][:60]}")
                continue
            beyond[policy] = m["beyond_beacon_per_robot_s"]
            print(f"{loss:4.1f} {policy:8} {m['agreed_s']:8.2f} {m['span_s']:8.1f} "
                  f"{m['beyond_beacon_per_robot_s']:8.2f} {c['per_robot_map_bytes_per_s']:8.2f} "
                  f"{m['total_per_robot_s']:8.1f} {c['per_robot_bytes_per_s']:8.1f} {wall:6.0f}",
                  flush=True)
        if "refresh" in beyond and "digest" in beyond and beyond["refresh"] > 0:
            fall = 1.0 - beyond["digest"] / beyond["refresh"]
            print(f"     loss {loss:g}: bytes beyond the beacons (records and digests), digest "
                  f"against refresh: {fall:.1%} less")
    if args.hall:
        for policy in POLICIES:
            cfg = apply_dotted(api.load("lab_hall_40", stack="firmware"), {
                "swarm.speed_mps": 0.0, "run.duration_s": args.duration,
                "run.settle_s": args.settle, "stack.dissemination": policy},
                "bench_load_at_consistency")
            m = window(cfg)
            rep = analyse(cfg)
            c = rep["dissemination"]["policies"][policy]["consistency"]
            if "frames" not in m:
                print(f"lab_hall_40 {policy}: {m['why'][:80]}")
                continue
            access_s = m["frames"] / m["span_s"] * rep["access_overhead_us"] * 1e-6
            busy = m["airtime_share"] + access_s
            print(f"lab_hall_40 {policy}: agreed {m['agreed_s']:.2f} s; "
                  f"{m['total_per_robot_s']:.1f} B/s per robot (model "
                  f"{c['per_robot_bytes_per_s']:.1f}); frames on air x (airtime + idle access) "
                  f"{busy:.1%} of the medium (model {c['utilisation_max']:.1%}, the offered "
                  "load: deferred frames are not sent)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
