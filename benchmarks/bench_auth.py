"""What authentication costs and what it buys (issue 7; docs/auth.md has the figures).

    PYTHONPATH=. python benchmarks/bench_auth.py [--seeds 3] [--duration 30] [--figure PATH]

Prints, all measured here:
1. the wire cost: trailer bytes, record bytes per frame at the scenario's budget, and the
   measured packet sizes of honest runs with and without authentication;
2. CPU per frame: netsim_protocol.auth seal/open in Python, and the C ns_auth_seal/ns_auth_open
   (compiled here, called through cffi: the call overhead is included);
3. the forged-robot scenario (scenarios/forged_robot.toml: 6 robots, robot 0 forges) over
   several seeds, closed loop: clean, forged without auth, forged with auth, a keyed
   insider with and
   without the plausibility clip, and the clip's cost on a clean run;
4. consensus time with and without auth on a stationary variant (range 2 m, robots still),
   where the maps do reach agreement;
and writes a figure of how far and how fast the forgery spreads.
"""

from __future__ import annotations

import argparse
import dataclasses as dc
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from netsim_protocol._generated import AUTH_TRAILER_BYTES, PACKET_OVERHEAD_BYTES  # noqa: E402
from netsim_protocol.auth import TEST_KEY, AuthConfig, ReplayState, open_frame, seal_frame  # noqa: E402
from netsim_protocol.plausibility import DEFAULT_CAPS  # noqa: E402

from netsim.runs.forged import AdversarySpec, ForgedRun, run_forged  # noqa: E402
from netsim.scenario import SimConfig, load_scenario  # noqa: E402

SCENARIO = str(ROOT / "scenarios" / "forged_robot.toml")
CONFIGS: dict[str, AdversarySpec] = {
    "clean": AdversarySpec(forgers=()),
    "clean+auth": AdversarySpec(forgers=(), auth=True),
    "clean+clip": AdversarySpec(forgers=(), clip=DEFAULT_CAPS),
    "forged": AdversarySpec(),
    "forged+auth": AdversarySpec(auth=True),
    "insider+auth": AdversarySpec(auth=True, insider=True, attacks=("saturate",)),
    "insider+auth+clip": AdversarySpec(auth=True, insider=True, attacks=("saturate",),
                                       clip=DEFAULT_CAPS),
}


def _mean_sd(xs: list[float | None]) -> str:
    a = np.array([x for x in xs if x is not None], dtype=float)
    if len(a) == 0:
        return "n/a"
    return f"{a.mean():.3f} +- {a.std(ddof=1) if len(a) > 1 else 0.0:.3f}"


def cpu_python(n: int = 3000) -> tuple[float, float]:
    """Return (seal us, open us) per 110-byte frame in Python."""
    from netsim_protocol.codec import encode_packet
    from netsim_protocol.records import Packet, Pose, TileRecord

    rec = TileRecord(3, 1000, False, 0, False, (1 << 64) - 1, bytes(range(64)))
    plain = encode_packet(Packet(1, 0, Pose(0, 0, 0), (rec,)))
    roster = AuthConfig(TEST_KEY, (1,)).roster_set()
    t0 = time.perf_counter()
    frames = [seal_frame(plain, TEST_KEY, k) for k in range(n)]
    t1 = time.perf_counter()
    rp = ReplayState((1,))  # sized by the roster (wire v2)
    for f in frames:
        open_frame(f, TEST_KEY, roster, rp)
    t2 = time.perf_counter()
    return (t1 - t0) / n * 1e6, (t2 - t1) / n * 1e6


def cpu_c(n: int = 20000) -> tuple[float, float] | None:
    """Return (seal us, open us) per 110-byte frame in C through cffi, or None (no compiler)."""
    cc = shutil.which("clang-14") or shutil.which("gcc")
    if cc is None:
        return None
    import cffi

    from tests.firmware.test_auth_differential import CDEF, MAX_ROSTER

    fw = ROOT / "firmware"
    with tempfile.TemporaryDirectory() as tmp:
        lib_path = Path(tmp) / "libnsauth.so"
        srcs = sorted(str(p) for p in (fw / "src").glob("*.c")) + [
            str(fw / "port/host/ns_port_host.c")]
        subprocess.run([cc, "-std=c99", "-O2", "-shared", "-fPIC", "-o", str(lib_path),
                        f"-DNS_CFG_AUTH_MAX_ROSTER={MAX_ROSTER}",  # the cdef's struct size
                        f"-I{fw / 'include'}", f"-I{fw / 'src'}", f"-I{fw / 'port/host'}",
                        *srcs], check=True, capture_output=True)
        ffi = cffi.FFI()
        ffi.cdef(CDEF)
        lib = ffi.dlopen(str(lib_path))
        cfg = ffi.new("ns_auth_config_t *")
        ids = ffi.new("uint16_t[]", [1])  # wire v2: 16-bit sender ids
        assert lib.ns_auth_config_init(cfg, TEST_KEY, ids, 1) == 0
        rp = ffi.new("ns_auth_replay_t *")
        assert lib.ns_auth_replay_init(rp, cfg) == 0
        from netsim_protocol.codec import encode_packet
        from netsim_protocol.records import Packet, Pose, TileRecord

        rec = TileRecord(3, 1000, False, 0, False, (1 << 64) - 1, bytes(range(64)))
        plain = encode_packet(Packet(1, 0, Pose(0, 0, 0), (rec,)))
        out = ffi.new("uint8_t[1470]")
        back = ffi.new("uint8_t[1470]")
        ln = ffi.new("size_t *")
        ln2 = ffi.new("size_t *")
        who = ffi.new("uint16_t *")
        ctr = ffi.new("uint64_t *")
        t0 = time.perf_counter()
        for k in range(n):
            lib.ns_auth_seal(cfg, k, plain, len(plain), out, 1470, ln)
        t1 = time.perf_counter()
        for _ in range(n):
            lib.ns_auth_open(cfg, rp, out, ln[0], back, 1470, ln2, who, ctr)
        t2 = time.perf_counter()
        # the timed calls must have succeeded (a rejection returns early and would time less)
        assert lib.ns_auth_seal(cfg, n, plain, len(plain), out, 1470, ln) == 0
        assert lib.ns_auth_open(cfg, rp, out, ln[0], back, 1470, ln2, who, ctr) == 0
        del lib
    return (t1 - t0) / n * 1e6, (t2 - t1) / n * 1e6


def _stationary(cfg: SimConfig) -> SimConfig:
    return dc.replace(cfg, swarm=dc.replace(cfg.swarm, speed_mps=0.0),
                      radio=dc.replace(cfg.radio, range_m=2.0))


def first_agreement_s(run: ForgedRun) -> float | None:
    """Return the first sample time at which every robot's classified map agrees."""
    ts = run.result.timeseries
    hit = ts[ts["disagreement"] == 0]
    return float(hit["t_s"].iloc[0]) if len(hit) else None


def figure(runs: dict[str, ForgedRun], path: Path) -> None:
    """Write the spread figure: blackout per robot (left), mean IoU (right)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    f = runs["forged"]
    for k in range(f.blackout.shape[1]):
        label = "robot 0 (carries the forger)" if k == 0 else ("honest robots" if k == 1 else None)
        ax1.plot(f.times_s, f.blackout[:, k] * 100, color="C3" if k else "k", alpha=0.8,
                 label=label)
    fa = runs["forged+auth"]
    ax1.plot(fa.times_s, fa.blackout.max(axis=1) * 100, color="C2", lw=2,
             label="with auth (max over robots)")
    ax1.set_xlabel("simulated time (s)")
    ax1.set_ylabel("tiles blacked out in the robot's map (%)")
    ax1.set_title("How far and how fast the forgery spreads")
    ax1.legend(loc="center right")
    for name, color in (("clean", "C0"), ("forged", "C3"), ("forged+auth", "C2"),
                        ("clean+auth", "C1")):
        ts = runs[name].result.timeseries
        ax2.plot(ts["t_s"], ts["iou"], color=color, label=name,
                 ls="--" if name == "clean+auth" else "-")
    ax2.set_xlabel("simulated time (s)")
    ax2.set_ylabel("mean IoU over robots")
    ax2.set_title("Map quality (6 robots, robot 0 forges)")
    ax2.legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print its figures."""
    p = argparse.ArgumentParser()
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--duration", type=float, default=30.0)
    p.add_argument("--figure", type=Path, default=ROOT / "docs/figures/auth_forged_robot.png")
    a = p.parse_args(argv)

    base = load_scenario(SCENARIO)
    budget = base.stack.budget_bytes
    print("== wire cost")
    print(f"trailer (counter 6 B + tag 8 B): {AUTH_TRAILER_BYTES} B per frame; forgery odds "
          f"2^-64 per frame")
    plain_rec = budget - PACKET_OVERHEAD_BYTES
    print(f"at budget {budget} B: record bytes {plain_rec} -> {plain_rec - AUTH_TRAILER_BYTES} "
          f"({AUTH_TRAILER_BYTES / plain_rec:.1%} fewer map bytes per frame)")

    print("== CPU per frame (110-byte class frame, one 64-cell record)")
    ps, po = cpu_python()
    print(f"python: seal {ps:.1f} us, open {po:.1f} us")
    c = cpu_c()
    if c is not None:
        print(f"C via cffi (host, -O2, call overhead included): seal {c[0]:.2f} us, "
              f"open {c[1]:.2f} us")

    print(f"== forged-robot scenario: {a.seeds} seeds x {a.duration:g} s, 6 robots")
    results: dict[str, list[ForgedRun]] = {k: [] for k in CONFIGS}
    driven: list[ForgedRun] = []
    wall0 = time.perf_counter()
    for seed in range(1, a.seeds + 1):
        cfg = load_scenario(SCENARIO, duration=a.duration, seed=seed)
        for name, spec in CONFIGS.items():
            # Closed loop: the attack also acts through the robots' motion (TFC reads the
            # poisoned map and the neighbour table), so no variant is driven here.
            results[name].append(run_forged(cfg, spec))
        # The insider with the clip once more, driven along the clean run's trajectories:
        # what the clip does for the map when the attack cannot change the motion.
        driven.append(run_forged(cfg, CONFIGS["insider+auth+clip"],
                                 drive=results["clean"][-1].result.commands))
    print(f"(ran in {time.perf_counter() - wall0:.0f} s wall)")
    hdr = f"{'config':<18} {'iou':>16} {'tfrr':>16} {'coverage':>16} {'blackout':>8} " \
          f"{'bytes p50':>9} {'bytes mean':>10}"
    print(hdr)
    for name, runs in results.items():
        s = [r.result.summary for r in runs]
        sizes = np.concatenate([r.result.packets.loc[r.result.packets["start_us"] >= 0,
                                                     "bytes"].to_numpy() for r in runs])
        black = max(float(r.blackout[-1][1:].max()) for r in runs)
        print(f"{name:<18} {_mean_sd([x['iou'] for x in s]):>16} "
              f"{_mean_sd([x['tfrr'] for x in s]):>16} "
              f"{_mean_sd([x['coverage'] for x in s]):>16} {black:>8.2f} "
              f"{np.median(sizes):>9.0f} {sizes.mean():>10.1f}")
    d = [r.result.summary for r in driven]
    print(f"{'insider+auth+clip, driven along clean trajectories':<50} iou "
          f"{_mean_sd([x['iou'] for x in d])}, coverage {_mean_sd([x['coverage'] for x in d])}")
    for name in ("forged", "forged+auth", "insider+auth"):
        rej: dict[str, int] = {}
        for r in results[name]:
            for k, v in r.result.summary["frames_rejected"].items():
                if v:
                    rej[k] = rej.get(k, 0) + int(v)
        sent: dict[str, int] = {}
        for r in results[name]:
            for k, v in r.sent.items():
                sent[k] = sent.get(k, 0) + v
        print(f"{name}: attack frames sent {sent}; rejected {dict(sorted(rej.items()))}")
    f = results["forged"][0]
    half = [next((f.times_s[i] for i, v in enumerate(f.blackout[:, k]) if v >= 0.5), None)
            for k in range(1, f.blackout.shape[1])]
    print(f"forged, seed 1: time until half the tiles are blacked out, honest robots 1..5: "
          f"{half} s")

    print("== consensus time, stationary variant (range 2 m, robots still), 15 s")
    for name in ("clean", "clean+auth"):
        firsts: list[float | None] = []
        good: list[float | None] = []
        for seed in range(1, a.seeds + 1):
            cfg = _stationary(load_scenario(SCENARIO, duration=15.0, seed=seed))
            r = run_forged(cfg, dc.replace(CONFIGS[name], sample_every_s=0.25))  # robots still
            firsts.append(first_agreement_s(r))
            good.append(r.result.summary["consensus_time_s"])
        print(f"{name:<11} first full agreement {firsts} s (mean {_mean_sd(firsts)}); "
              f"consensus_time_s (for good) {good}")

    figure({k: v[0] for k, v in results.items()}, a.figure)
    shown = a.figure.relative_to(ROOT) if a.figure.is_relative_to(ROOT) else a.figure.name
    print(f"figure: {shown}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
