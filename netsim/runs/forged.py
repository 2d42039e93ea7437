"""Forged, replaying and garbage-sending transmitters on the engine (issue 7, docs/auth.md).

A forger sits on an honest robot (it shares its radio and position) and adds one attack
frame to every tick of that robot. The attack frames cycle through three kinds:
- `saturate`: records that claim occ 15 on every cell of a tile at the maximum version,
  walking over the whole map (7 tiles a frame at the 110-byte budget). Without a key it can
  only send plain frames, or AUTH-flagged frames with a tag it guessed and a spoofed id;
- `replay`: a frame it heard earlier from a teammate, re-broadcast byte for byte;
- `garbage`: random bytes with a correct CRC (the decoder must reject them, never crash).

`run_forged(cfg, spec)` runs `netsim.runs.engine_run.run_simulation` with some robots carrying
forgers and with every node behind `netsim_protocol.auth.SecureNode` when `spec.auth` is on,
through run_simulation's `node_factory` argument (the swarm is built by netsim.runs.swarm).

Observers: `spec.sample_every_s` samples record, per honest robot, the fraction of map tiles
"blacked out" (at least 60 of 64 coarse cells with occ 15): honest mapping practically never
produces such a tile (walls are lines; docs/auth.md gives the measured exceptions), the
saturating forgery always does.

The command line is `netsim forged` (netsim/commands/forged.py, through `netsim.api.forged`):

    netsim forged forged_robot --auth on --json
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from netsim_protocol._generated import (
    AUTH_TAG_BYTES,
    AUTH_TRAILER_BYTES,
    GEOMETRY_COUNTER_MAX,
    LIMITS_BUDGET_DEFAULT_BYTES,
    PACKET_OVERHEAD_BYTES,
    SENDER_ID_MAX,
    VERSION_MAX_VALUE,
)
from netsim_protocol.auth import TEST_KEY, AuthConfig, SecureNode, record_budget, seal_frame
from netsim_protocol.codec import encode_packet
from netsim_protocol.crc import crc16
from netsim_protocol.records import Packet, Pose, TileRecord

from netsim.engine.rng import FORGER, Streams
from netsim.errors import UsageError
from netsim.runs.engine_run import RunResult, run_simulation
from netsim.runs.swarm import NodeFactory, make_node
from netsim.scenario import SimConfig

ATTACKS = ("saturate", "replay", "garbage")
BLACKOUT_CELLS = 60
SATURATED = GEOMETRY_COUNTER_MAX << 4  # occ 15, free 0
# A saturated block is a MAJ record with no exceptions: 5-byte header + majority + bitmap.
_SATURATED_RECORD_BYTES = 5 + 1 + 8


@dataclass(frozen=True, slots=True)
class AdversarySpec:
    """What to attack with.

    Attributes:
        forgers: robot ids that carry a forging transmitter (each must be < robots).
        attacks: the attack kinds cycled per tick, from ATTACKS.
        auth: every honest node seals and checks frames (swarm key, roster = all robots).
        key: the swarm key (16 bytes); the forgers never know it.
        spoof: the forged frames claim this sender id (None: the forger's own robot id).
        clip: receive-side plausibility caps (occ, free) for every honest node, or None.
        insider: the forger holds the key (a faulty or captured teammate): its saturating
            frames are sealed with its robot's own counter and pass authentication; only
            the plausibility clip limits them. Needs auth.
        sample_every_s: how often the blackout observer samples, > 0.
    """

    forgers: tuple[int, ...] = (0,)
    attacks: tuple[str, ...] = ATTACKS
    auth: bool = False
    key: bytes = TEST_KEY
    spoof: int | None = None
    clip: tuple[int, int] | None = None
    insider: bool = False
    sample_every_s: float = 0.5

    def __post_init__(self) -> None:
        for a in self.attacks:
            if a not in ATTACKS:
                raise UsageError(f"AdversarySpec.attacks: {a!r} is not one of {ATTACKS}")
        if not self.attacks and self.forgers:
            raise UsageError("AdversarySpec.attacks must not be empty when there are forgers")
        for f in self.forgers:
            if type(f) is not int or not 0 <= f <= SENDER_ID_MAX:
                raise UsageError(
                    f"AdversarySpec.forgers: {f!r} is not a robot id in 0..{SENDER_ID_MAX}")
        if self.spoof is not None and not 0 <= self.spoof <= SENDER_ID_MAX:
            raise UsageError(
                f"AdversarySpec.spoof must be in 0..{SENDER_ID_MAX}, got {self.spoof}")
        if self.insider and not self.auth:
            raise UsageError("AdversarySpec.insider needs auth=True (an insider holds the key)")
        if not self.sample_every_s > 0:
            raise UsageError(f"AdversarySpec.sample_every_s must be > 0, got "
                             f"{self.sample_every_s}")


class ForgerNode:
    """An honest robot's node plus a forging transmitter that shares its radio.

    The honest part (`inner`) is what the robot maps, merges and reports to the observers;
    `on_tick` returns its frame followed by one attack frame.
    """

    __slots__ = ("inner", "robot_id", "attacks", "auth", "spoof", "n_tiles", "rng", "heard",
                 "tick", "next_tile", "sent", "insider_key")

    def __init__(self, inner: Any, robot_id: int, n_tiles: int, spec: AdversarySpec,
                 rng: np.random.Generator) -> None:
        self.inner = inner
        self.robot_id = robot_id
        self.attacks = spec.attacks
        self.auth = spec.auth
        self.spoof = spec.spoof
        self.n_tiles = n_tiles
        self.rng = rng
        self.heard: list[bytes] = []  # frames overheard, for replay (bounded)
        self.tick = 0
        self.next_tile = 0
        self.sent = dict.fromkeys(ATTACKS, 0)
        self.insider_key = spec.key if spec.insider else None

    def on_tick(self, now_ms: int, pose: Pose, beams: Any) -> list[bytes]:
        """Run the honest node's tick, then append this tick's attack frame."""
        frames: list[bytes] = list(self.inner.on_tick(now_ms, pose, beams))
        kind = self.attacks[self.tick % len(self.attacks)]
        self.tick += 1
        attack = self._attack(kind, pose)
        if attack is not None:
            self.sent[kind] += 1
            frames.append(attack)
        return frames

    def on_packet(self, frame: bytes, now_ms: int) -> None:
        """Overhear (for later replay) and let the honest node merge."""
        if len(self.heard) < 64:
            self.heard.append(bytes(frame))
        else:
            self.heard[int(self.rng.integers(64))] = bytes(frame)
        self.inner.on_packet(frame, now_ms)

    def _attack(self, kind: str, pose: Pose) -> bytes | None:
        if kind == "replay":
            if not self.heard:
                return None
            return self.heard[int(self.rng.integers(len(self.heard)))]
        if kind == "garbage":
            n = int(self.rng.integers(12, 110))
            body = self.rng.integers(0, 256, n - 2, dtype=np.uint8).tobytes()
            return body + crc16(body).to_bytes(2, "little")
        return self._saturate(pose)

    def _saturate(self, pose: Pose) -> bytes:
        # As many 14-byte MAJ records as the default budget holds (wire v2: 6 plain, 5 with
        # the auth trailer); computed from the spec so that a frame never exceeds it.
        room = (LIMITS_BUDGET_DEFAULT_BYTES - PACKET_OVERHEAD_BYTES
                - (AUTH_TRAILER_BYTES if self.auth else 0))
        per_frame = room // _SATURATED_RECORD_BYTES
        recs = []
        for _ in range(min(per_frame, self.n_tiles)):
            recs.append(TileRecord(self.next_tile, VERSION_MAX_VALUE, False, 0, False,
                                   (1 << 64) - 1, bytes([SATURATED]) * 64))
            self.next_tile = (self.next_tile + 1) % self.n_tiles
        sender = self.robot_id if self.spoof is None else self.spoof
        plain = encode_packet(Packet(sender, int(self.rng.integers(65536)), pose, tuple(recs)))
        if not self.auth:
            return plain
        if self.insider_key is not None:
            # A keyed teammate: a genuine tag and the next value of its robot's own counter.
            return seal_frame(plain, self.insider_key, self.inner.counter.next())
        # Without the key the best it can do: the AUTH layout with a fresh counter and a
        # guessed tag (right with probability 2^-64).
        counter = (1 << 47) + self.tick
        body = (bytes((plain[0] | 1,)) + plain[1:-2] + counter.to_bytes(6, "little")
                + self.rng.integers(0, 256, AUTH_TAG_BYTES, dtype=np.uint8).tobytes())
        return body + crc16(body).to_bytes(2, "little")

    @property
    def rejected(self) -> dict[str, int]:
        """The honest node's rejections."""
        return dict(self.inner.rejected)

    @property
    def frames_applied(self) -> int:
        """The honest node's merged frames."""
        return int(self.inner.frames_applied)

    @property
    def grid(self) -> Any:
        """The honest node's map."""
        return self.inner.grid

    def classify(self) -> np.ndarray:
        """Return the honest node's classified view."""
        return self.inner.classify()


def blacked_out_fraction(grid: Any) -> float:
    """Return the fraction of a node's tiles with >= 60 of 64 coarse cells at occ 15."""
    coarse = np.frombuffer(bytes(grid.coarse), dtype=np.uint8)
    n = grid.n_tiles
    if n == 0:
        return 0.0
    occ = (coarse[: n * 64].reshape(n, 64) >> 4) == GEOMETRY_COUNTER_MAX
    return float((occ.sum(axis=1) >= BLACKOUT_CELLS).mean())


@dataclass
class ForgedRun:
    """A run with forgers: the simulator's result plus the adversary's own observations.

    Attributes:
        result: what `run_simulation` returned.
        times_s: the blackout observer's sample times.
        blackout: (samples, robots) fraction of tiles blacked out in each robot's map.
        sent: attack frames sent, by kind, over all forgers.
        nodes: the nodes the run built, by robot id.
    """

    result: RunResult
    times_s: list[float] = field(default_factory=list)
    blackout: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    sent: dict[str, int] = field(default_factory=dict)
    nodes: list[Any] = field(default_factory=list)


def _node_factory(cfg: SimConfig, spec: AdversarySpec, nodes: list[Any]) -> NodeFactory:
    """Build the factory that wraps each node in its defences and, for forgers, the attack."""
    n = cfg.swarm.robots
    auth = AuthConfig(spec.key, tuple(range(n))) if spec.auth else None
    # Each forger's own stream, category FORGER of the run's one seed root: adding a forger
    # never changes the draws of the run's other components (netsim.engine.rng).
    root = Streams(cfg.run.seed)
    streams = {robot: root.generator(FORGER, robot) for robot in sorted(spec.forgers)}
    inner_cfg = cfg
    if spec.auth:
        # The sealed frame keeps the scenario's wire budget; the records get 14 bytes fewer.
        import dataclasses

        inner_cfg = dataclasses.replace(cfg, stack=dataclasses.replace(
            cfg.stack, budget_bytes=record_budget(cfg.stack.budget_bytes)))

    def make(cfg: SimConfig, robot_id: int, tiles_x: int, tiles_y: int) -> Any:
        node: Any = make_node(inner_cfg, robot_id, tiles_x, tiles_y)
        if auth is not None or spec.clip is not None:
            # Boot epoch 1: a first boot after the NVS epoch was set up.
            node = SecureNode(node, auth, boot_epoch=1, clip=spec.clip)
        if robot_id in streams:
            node = ForgerNode(node, robot_id, tiles_x * tiles_y, spec, streams[robot_id])
        nodes.append(node)
        return node

    return make


def run_forged(cfg: SimConfig, spec: AdversarySpec, drive: np.ndarray | None = None) -> ForgedRun:
    """Run `cfg` with the forgers and defences of `spec`.

    `drive` (the `RunResult.commands` of another run of the same scenario and seed) makes the
    robots follow that run's trajectories, so that two runs differ only in what their radios
    carry and their nodes accept.

    Raises:
        UsageError: a forger id that is not a robot of the scenario.
    """
    for f in spec.forgers:
        if f >= cfg.swarm.robots:
            raise UsageError(f"AdversarySpec.forgers: robot {f} does not exist; the scenario "
                             f"has robots 0..{cfg.swarm.robots - 1}")
    nodes: list[Any] = []
    times: list[float] = []
    rows: list[list[float]] = []

    def observe(sim_s: float, _wall_s: float) -> None:
        times.append(sim_s)
        rows.append([blacked_out_fraction(n.grid) for n in nodes])

    result = run_simulation(cfg, progress=observe, sample_every_s=spec.sample_every_s,
                            drive=drive, node_factory=_node_factory(cfg, spec, nodes))
    sent: dict[str, int] = dict.fromkeys(ATTACKS, 0)
    for n in nodes:
        if isinstance(n, ForgerNode):
            for k, v in n.sent.items():
                sent[k] += v
    return ForgedRun(result, times, np.array(rows), sent, nodes)


def summary(run: ForgedRun) -> dict[str, Any]:
    """Return the headline figures of a forged run (JSON-ready)."""
    s = run.result.summary
    last = run.blackout[-1].tolist() if len(run.blackout) else []
    return {
        "iou": s["iou"], "tfrr": s["tfrr"], "consensus_time_s": s["consensus_time_s"],
        "disagreement_final": s["disagreement_final"],
        "packet_bytes_p50": s["packet_bytes_p50"], "packet_bytes_max": s["packet_bytes_max"],
        "frames_rejected": s["frames_rejected"], "attack_frames_sent": run.sent,
        "blackout_final_max": max(last) if last else 0.0,
        "auth_trailer_bytes": AUTH_TRAILER_BYTES,
    }
