"""The channel-only experiment: N Poisson senders and one passive sink, all in range.

Load (docs/decisions/0201-what-load-counts.md): G is the number of NEW frames offered per
frame time, summed over all senders (each sender offers G / N). Nothing is ever retransmitted
(broadcast: no ACK), so for ALOHA G is also the attempt rate; CSMA deferrals and 802.15.4
channel-access failures never create frames. Throughput S is the number of frames decoded at
the sink per frame time. The measurement window is [0, duration): frames whose transmission
starts in it are counted; frames starting up to one frame time later still take part in
collisions.

Two paths give the same frames and outcomes from the same seed (a test checks it):
- the engine path runs the full SimPy engine (every MAC);
- the fast path (ALOHA and slotted ALOHA, whose transmit times do not depend on the channel)
  computes the same start times in closed form with numpy (back-to-back queueing per sender
  is s_k = k T + cummax(a_k - k T)) and the sink's overlaps from the sorted starts. It is used
  only when no sender's queue could overflow; otherwise the engine path runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from netsim_protocol import detmath

from netsim.engine import detmath_np as dnp
from netsim.engine import rng as rngmod
from netsim.engine.geometry import ArrayGeometry
from netsim.engine.loss import UnitDisk
from netsim.engine.mac import MacConfig, resolve
from netsim.engine.radio import profile
from netsim.engine.simulation import EngineConfig, Simulation
from netsim.engine.trace import COLLIDED, DELIVERED
from netsim.engine.traffic import poisson_arrivals_us
from netsim.errors import UsageError


@dataclass(frozen=True, slots=True)
class ChannelConfig:
    """Parameters of one channel experiment (validated; errors name the parameter).

    Attributes:
        mac: a MAC of `netsim.engine.mac.MACS` (aliases are stored canonical).
        nodes: number of Poisson senders.
        load: offered load G in frames per frame time (all senders together).
        frame_bytes: payload of every frame.
        sense_delay_us: CSMA/802.11 decision-to-detectable delay.
        duration_s: measurement window in simulated seconds.
        seed: the run's seed.
        radio: radio profile name; None = the one the MAC is bound to, else espnow-v1
            (`netsim.engine.mac.resolve`; stored canonical).
        queue_frames: per-sender TX queue capacity.
        fast: allow the closed-form fast path (ALOHA variants).
    """

    mac: str = "aloha"
    nodes: int = 50
    load: float = 0.5
    frame_bytes: int = 110
    sense_delay_us: int = 20
    duration_s: float = 10.0
    seed: int = 0
    radio: str | None = None
    queue_frames: int = 64
    fast: bool = True

    def __post_init__(self) -> None:
        mac, radio_name = resolve(self.mac, self.radio)
        object.__setattr__(self, "mac", mac)  # canonical names, for outputs and run ids
        object.__setattr__(self, "radio", radio_name)
        if not isinstance(self.nodes, int) or not 1 <= self.nodes <= 100_000:
            raise UsageError(f"--nodes must be an integer in 1..100000, got {self.nodes!r}")
        if not (math.isfinite(self.load) and 0.0 < self.load <= 100.0):
            raise UsageError(f"--load must be in (0, 100] frames per frame time, got {self.load}")
        radio = profile(radio_name)
        if not isinstance(self.frame_bytes, int) or not (
            1 <= self.frame_bytes <= radio.max_payload_bytes
        ):
            raise UsageError(
                f"--frame-bytes must be in 1..{radio.max_payload_bytes} for radio {radio.name},"
                f" got {self.frame_bytes}"
            )
        if not isinstance(self.sense_delay_us, int) or not 0 <= self.sense_delay_us <= 1_000_000:
            raise UsageError(
                f"--sense-delay-us must be an integer in 0..1000000, got {self.sense_delay_us!r}"
            )
        if not (math.isfinite(self.duration_s) and 0.0 < self.duration_s <= 100_000.0):
            raise UsageError(f"--duration must be in (0, 100000] seconds, got {self.duration_s}")
        if not isinstance(self.seed, int) or self.seed < 0:
            raise UsageError(f"--seed must be an integer >= 0, got {self.seed!r}")
        if not isinstance(self.queue_frames, int) or not 1 <= self.queue_frames <= 1_000_000:
            raise UsageError(f"queue_frames must be in 1..1000000, got {self.queue_frames!r}")

    @property
    def frame_time_us(self) -> int:
        """Airtime of one frame."""
        return profile(self.radio or "").airtime_us(self.frame_bytes)

    @property
    def duration_us(self) -> int:
        """The measurement window in microseconds."""
        return int(round(self.duration_s * 1e6))


def arrivals(cfg: ChannelConfig) -> list[np.ndarray]:
    """Every sender's arrival times (from its own traffic stream)."""
    streams = rngmod.Streams(cfg.seed)
    rate = cfg.load / (cfg.nodes * cfg.frame_time_us)
    return [
        poisson_arrivals_us(streams.generator(rngmod.TRAFFIC, i), rate, cfg.duration_us)
        for i in range(cfg.nodes)
    ]


def theory(mac: str, load: float, a: float = 0.0) -> float | None:
    """Closed-form throughput where one exists (infinite population).

    Pure ALOHA G e^-2G, slotted ALOHA G e^-G, and non-persistent CSMA (Kleinrock and Tobagi
    1975) G e^-aG / (G (1 + 2a) + e^-aG) with a = sensing delay / frame time. For CSMA, G is
    the rate of carrier-sense attempts per frame time (new frames and re-senses), which the
    experiment measures (`attempt_load`): the formula is checked at the measured G.
    """
    if mac == "aloha":
        return load * detmath.exp(-2.0 * load)
    if mac == "slotted-aloha":
        return load * detmath.exp(-load)
    if mac == "csma":
        e = detmath.exp(-a * load)
        return load * e / (load * (1.0 + 2.0 * a) + e)
    return None


def fast_frames(cfg: ChannelConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Fast path: (sender, start_us, sink outcome code) per started frame, sorted by start.

    Returns None when the fast path does not apply (a MAC with feedback, or a queue that could
    overflow).
    """
    if cfg.mac not in ("aloha", "slotted-aloha"):
        return None
    t = cfg.frame_time_us
    senders, starts = [], []
    for i, a in enumerate(arrivals(cfg)):
        if len(a) == 0:
            continue
        k = np.arange(len(a), dtype=np.int64)
        if cfg.mac == "aloha":
            s = k * t + np.maximum.accumulate(a - k * t)
        else:
            q = -(-a // t)
            s = (k + np.maximum.accumulate(q - k)) * t
        # Frames waiting (not yet on air) when frame k arrives, as the engine's queue sees it.
        waiting = k - np.searchsorted(s, a, side="right") + (s == a)
        if len(waiting) and int(waiting.max()) >= cfg.queue_frames - 1:
            return None
        senders.append(np.full(len(a), i, dtype=np.int64))
        starts.append(s)
    if not starts:
        e = np.zeros(0, dtype=np.int64)
        return e, e.copy(), e.copy()
    sender = np.concatenate(senders)
    start = np.concatenate(starts)
    order = np.lexsort((sender, start))
    sender, start = sender[order], start[order]
    end = start + t
    # Equal frame times: a frame overlaps an earlier one iff it starts before the previous
    # frame's end, and a later one iff the next frame starts before its own end.
    hit = np.zeros(len(start), dtype=np.bool_)
    hit[1:] |= start[1:] < end[:-1]
    hit[:-1] |= start[1:] < end[:-1]
    out = np.where(hit, COLLIDED, DELIVERED).astype(np.int64)
    keep = start < cfg.duration_us
    return sender[keep], start[keep], out[keep]


def engine_frames(cfg: ChannelConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray, Simulation]:
    """Engine path: (sender, start_us, sink outcome) per started frame, sorted, and the run."""
    n = cfg.nodes
    angle = 2.0 * np.pi * np.arange(n) / max(n, 1)
    sin_a, cos_a = dnp.sincos(angle)
    pos = np.vstack([np.c_[cos_a, sin_a], [[0.0, 0.0]]])
    t = cfg.frame_time_us
    mac = MacConfig(
        kind=cfg.mac,
        queue_frames=cfg.queue_frames,
        sense_delay_us=cfg.sense_delay_us,
        slot_us=t if cfg.mac == "slotted-aloha" else None,
    )
    sim_cfg = EngineConfig(
        radio=cfg.radio or "",
        mac=mac,
        loss=UnitDisk(range_m=10.0),
        seed=cfg.seed,
        trace_receptions=False,
    )
    sim = Simulation(sim_cfg, ArrayGeometry(pos), [None] * (n + 1))
    sim.medium.observe(n)
    frame = bytes(cfg.frame_bytes)
    for i, a in enumerate(arrivals(cfg)):
        sim.add_traffic(i, a, frame)
    sim.run(cfg.duration_us + t + 1)
    log = sim.frame_log
    outcome = dict(sim.medium.observed)
    rows = [
        (log.sender[f], log.start_us[f], outcome[f])
        for f in range(len(log.sender))
        if 0 <= log.start_us[f] < cfg.duration_us
    ]
    rows.sort(key=lambda r: (r[1], r[0]))
    arr = np.asarray(rows, dtype=np.int64).reshape(-1, 3)
    return arr[:, 0], arr[:, 1], arr[:, 2], sim


#: The keys of `run_channel`'s result, in its order (a sweep checks its figure keys against
#: them before anything runs).
CHANNEL_RESULT_KEYS = (
    "mac", "radio", "nodes", "frame_bytes", "frame_time_us", "sense_delay_us", "duration_s",
    "seed", "path", "offered_load", "measured_offered_load", "throughput", "theory_throughput",
    "attempt_load", "frames_offered", "frames_sent", "frames_ok", "frames_collided",
    "collision_fraction", "queue_drops", "access_fails",
)


def run_channel(cfg: ChannelConfig) -> dict[str, object]:
    """Run the experiment and return its figures (the `--json` document)."""
    t = cfg.frame_time_us
    queue_drops = access_fails = 0
    attempt_load: float | None = None
    fast = fast_frames(cfg) if cfg.fast else None
    if fast is not None:
        sender, start, out = fast
        path = "fast"
    else:
        sender, start, out, sim = engine_frames(cfg)
        summ = sim.summary()
        queue_drops, access_fails = summ["queue_drops"], summ["access_fails"]
        path = "engine"
        if cfg.mac == "csma":
            senses = sum(getattr(m, "senses", 0) for m in sim.macs)  # int sum
            attempt_load = senses * t / cfg.duration_us
    offered = int(sum(len(a) for a in arrivals(cfg)))  # int sum
    sent = int(len(start))
    ok = int(np.count_nonzero(out == DELIVERED))
    collided = int(np.count_nonzero(out == COLLIDED))
    dur = cfg.duration_us
    if cfg.mac == "csma":
        th = theory("csma", attempt_load or 0.0, cfg.sense_delay_us / t)
    else:
        th = theory(cfg.mac, cfg.load)
    return {
        "mac": cfg.mac,
        "radio": cfg.radio,
        "nodes": cfg.nodes,
        "frame_bytes": cfg.frame_bytes,
        "frame_time_us": t,
        "sense_delay_us": cfg.sense_delay_us,
        "duration_s": cfg.duration_s,
        "seed": cfg.seed,
        "path": path,
        "offered_load": cfg.load,
        "measured_offered_load": offered * t / dur,
        "throughput": ok * t / dur,
        "theory_throughput": th,
        "attempt_load": attempt_load,
        "frames_offered": offered,
        "frames_sent": sent,
        "frames_ok": ok,
        "frames_collided": collided,
        "collision_fraction": collided / sent if sent else 0.0,
        "queue_drops": int(queue_drops),
        "access_fails": int(access_fails),
    }
