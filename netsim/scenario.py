"""Scenario files: the TOML schema, loading with tomllib, validation, and `SimConfig`.

A scenario is data a user edits. Loading validates the whole file before anything runs: an
unknown section or key, a value of the wrong type or an impossible value raises `UsageError`
naming the file, the key, what was given and what is allowed. Command-line overrides go
through the same checks and name the argument instead of the file.

Schema (every key optional; the defaults are in `SCHEMA`)::

    [scenario]  name, description
    [arena]     kind = randomized_clutter | tabletop | lab_hall | open | map,
                width_m, height_m, obstacles, thin_obstacles, map, map_m_per_px,
                map_loader = nav2 | map_server (whose pixel semantics; decision 0854),
                region = [x0, y0, x1, y1] (metres: run this part of the arena; decision 0886)
    [swarm]     robots, rate_hz, speed_mps, diameter_m
    [run]       duration_s, seed, settle_s, stop_after_agreement_s
    [sensor]    beams, max_range_m, noise_sd_m, dropout_p, specular_p (decision 0920)
    [radio]     profile, mac, range_m, channels, loss, loss_p, loss_p_good_bad,
                loss_p_bad_good, loss_p_bad,
                propagation = disk | log_distance, tx_power_dbm, ref_loss_db,
                path_loss_exponent, shadowing_sigma_db, wall_loss_db, sensitivity_dbm,
                capture = none | sinr, capture_db   (docs/radio.md, decisions 0880-0882)
    [contacts]  schedule = radio | ring | line | matching | healing_partition,
                window_steps, step_s, heal_at_s
    [stack]     impl = python | firmware, mapper, merge, budget_bytes, refresh_every_ticks,
                dissemination = paper | refresh | digest, ekf = consider | seed (0930)
    [stack.digest]  imin_ticks, imax_ticks, k, answer_blocks_per_tick, entries_per_tick,
                difference_answers (1018, Python stack only)
                (decision 0810; used when stack.dissemination = "digest")

A relative `arena.map` path is resolved against the scenario file's folder; a `--map`
override against the current directory.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from netsim_protocol._generated import (
    DISSEMINATION_DEFAULT,
    LIMITS_BUDGET_MIN_BYTES,
    SENDER_ID_MAX,
)
from netsim_protocol.dissemination import DISSEMINATIONS as DISSEMINATION_POLICIES
from netsim_protocol.ekf import EKF_FILTERS
from netsim_protocol.errors import LocalProtocolError
from netsim_protocol.lattice import MERGES as MERGE_RULES
from netsim_protocol.mappers import MAPPERS as MAPPER_CLASSES
from netsim_protocol.node import DigestConfig

from netsim.cstack import node as cnode
from netsim.engine.mac import MACS, macs_for
from netsim.engine.radio import PROFILES, RADIOS, profile
from netsim.errors import UsageError, read_text_file
from netsim.world.arenas import ARENAS
from netsim.world.rosmap import DEFAULT_MAP_LOADER, MAP_LOADERS
from netsim.world.world import SensorConfig

#: The built-in scenarios (and sweeps/) are package data of this package (decision 0800).
SCENARIO_PACKAGE = "netsim.scenarios"
DEFAULT_SCENARIO = "randomized_clutter"

# Arena kinds come from the world's arena registry (netsim.world.arenas).
ARENA_KINDS: tuple[str, ...] = tuple(ARENAS)
# Radio and MAC names come from the engine's registries (docs/decisions/0805-*.md). In a
# scenario, `mac = "default"` is the radio's own MAC; "csma" is its spelling from before the
# registry (it meant the radio's own carrier-sense access), so here it stays "default" and
# the registry's non-persistent `csma` is left to the channel experiment.
RADIO_PROFILES: tuple[str, ...] = tuple(PROFILES)
RADIO_ALIASES: dict[str, str] = {a: p.name for p in RADIOS for a in p.aliases}
DEFAULT_MAC = "default"
SCENARIO_MACS: tuple[str, ...] = (DEFAULT_MAC, *(m for m in MACS if m != "csma"))
MAC_ALIASES: dict[str, str] = {
    **{a: m.name for m in MACS.values() for a in m.aliases},
    "csma": DEFAULT_MAC,
}
LOSS_MODELS = ("none", "bernoulli", "gilbert_elliott")
PROPAGATIONS = ("disk", "log_distance")
CAPTURES = ("none", "sinr")
CONTACT_SCHEDULES = ("radio", "ring", "line", "matching", "healing_partition")
# The schedules whose window B the scenario states (all but the radio): decision 0866.
SCRIPTED_SCHEDULES = CONTACT_SCHEDULES[1:]
STACKS = ("python", "firmware")
# Mappers and merge rules are the stack's registries (netsim_protocol.mappers, .lattice);
# what the C firmware core implements of them is its own (netsim.cstack.node): log-odds and
# the mean merge are Python-only baselines. Checked when a scenario is built, so a bad pair
# stops before a run. Dissemination policies are the stack's registry too
# (netsim_protocol.dissemination); the firmware core runs every one of them.
MAPPERS: tuple[str, ...] = tuple(MAPPER_CLASSES)
DISSEMINATIONS: tuple[str, ...] = tuple(DISSEMINATION_POLICIES)
EKF_CHOICES: tuple[str, ...] = tuple(EKF_FILTERS)
FIRMWARE_DISSEMINATIONS: tuple[str, ...] = tuple(cnode.FIRMWARE_DISSEMINATIONS)
_DIGEST = DigestConfig()
# The scenario's [sensor] defaults are the world's (one place for each value).
_SENSOR_DEFAULTS = SensorConfig()
MERGES: tuple[str, ...] = tuple(MERGE_RULES)
FIRMWARE_MAPPERS: tuple[str, ...] = tuple(cnode.FIRMWARE_MAPPERS)
FIRMWARE_MERGES: tuple[str, ...] = cnode.FIRMWARE_MERGES
FIRMWARE_SUPPORTS = (
    f"the firmware stack supports mapper {' or '.join(FIRMWARE_MAPPERS)} with merge "
    f"{' or '.join(FIRMWARE_MERGES)}; the python stack supports every mapper and merge"
)
# The wire format's smallest useful budget (the spec's limits.budget_min_bytes): header 11 +
# CRC 2 + one FULL record 5 + 64 (wire v2).
BUDGET_MIN_BYTES: int = LIMITS_BUDGET_MIN_BYTES
# Robots are ids 0..n-1 and the wire allows 0..SENDER_ID_MAX. The schema caps a swarm lower,
# at 4096, a size the simulator's per-pair structures can still hold (decision 0812); the
# firmware stack refuses more robots than its neighbour table or roster holds only where that
# matters (auth), with an error naming the limit.
MAX_ROBOTS = min(4096, SENDER_ID_MAX + 1)


@dataclass(frozen=True, slots=True)
class Field:
    """One key of the schema: its type, default and allowed values."""

    kind: type
    default: Any
    lo: float | None = None
    hi: float | None = None
    choices: tuple[str, ...] | None = None
    lo_open: bool = False
    nullable: bool = False
    doc: str = ""
    aliases: Mapping[str, str] | None = None  # other spellings -> a choice

    def allowed(self) -> str:
        """Describe the allowed values in words, for error messages."""
        if self.choices is not None:
            names = ", ".join(repr(c) for c in self.choices)
            if self.aliases:
                names += " (or " + ", ".join(f"{a!r} = {c!r}" for a, c in self.aliases.items())
                names += ")"
            return "one of " + names
        if self.kind is tuple:
            return ("a list [x0, y0, x1, y1] of numbers (metres, the arena's frame) with "
                    "x0 < x1 and y0 < y1")
        name = {int: "an integer", float: "a number", str: "a string", bool: "true or false"}[
            self.kind
        ]
        if self.lo is not None and self.hi is not None:
            op = "<" if self.lo_open else "<="
            return f"{name} with {_fmt(self.lo)} {op} value <= {_fmt(self.hi)}"
        if self.lo is not None:
            op = ">" if self.lo_open else ">="
            return f"{name} {op} {_fmt(self.lo)}"
        return name


def _fmt(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else repr(x)


INF = math.inf
SCHEMA: dict[str, dict[str, Field]] = {
    "scenario": {
        "name": Field(str, "", doc="short name"),
        "description": Field(str, "", doc="one line shown by `netsim scenarios`"),
    },
    "arena": {
        "kind": Field(str, "randomized_clutter", choices=ARENA_KINDS),
        "width_m": Field(float, 2.0, lo=0.2, hi=100.0),
        "height_m": Field(float, 2.0, lo=0.2, hi=100.0),
        "obstacles": Field(int, 12, lo=0, hi=10_000, doc="solid blocks (randomized_clutter)"),
        "thin_obstacles": Field(int, 6, lo=0, hi=10_000, doc="1-2 cm poles"),
        "map": Field(str, "", doc="ROS map_server YAML (kind = map)"),
        "map_m_per_px": Field(
            float, 0.0, lo=0.0, hi=10.0, doc="rescale: metres per map pixel; 0 = the map's own"
        ),
        "map_loader": Field(str, DEFAULT_MAP_LOADER, choices=MAP_LOADERS,
                            doc="whose pixel semantics (alpha, raw mode): Nav2's map_io or ROS "
                                "1 map_server; decision 0854"),
        "region": Field(tuple, None, nullable=True,
                        doc="run only this rectangle of the arena (e.g. of a floor beyond the "
                            "wire's 65535 tiles); omit for all of it; decision 0886"),
    },
    "swarm": {
        "robots": Field(int, 8, lo=1, hi=MAX_ROBOTS),
        "rate_hz": Field(float, 20.0, lo=0.0, hi=1000.0, lo_open=True),
        "speed_mps": Field(float, 0.1, lo=0.0, hi=5.0),
        "diameter_m": Field(float, 0.05, lo=0.005, hi=2.0),
    },
    "run": {
        "duration_s": Field(float, 60.0, lo=0.0, hi=86_400.0, lo_open=True),
        "seed": Field(int, 0, lo=0, hi=2**63 - 1),
        "settle_s": Field(float, None, lo=0.0, hi=86_400.0, nullable=True,
                          doc="start of the settle phase: robots stop mapping, keep driving and "
                              "talking; < run.duration_s; omit for none"),
        "stop_after_agreement_s": Field(
            float, None, lo=0.0, hi=86_400.0, lo_open=True, nullable=True,
            doc="with run.settle_s: end the run at the first map sample at which every "
                "robot's view has been identical for this long after the settle start "
                "(decision 0963); omit to run to run.duration_s"),
    },
    "sensor": {
        "beams": Field(int, 8, lo=1, hi=360),
        "max_range_m": Field(float, 0.3, lo=0.0, hi=50.0, lo_open=True),
        "noise_sd_m": Field(float, 0.005, lo=0.0, hi=1.0),
        "dropout_p": Field(float, 0.02, lo=0.0, hi=1.0,
                           doc="probability a beam returns nothing (reads max range, no hit)"),
        "specular_p": Field(float, 0.0, lo=0.0, hi=1.0,
                            doc="probability a hitting beam reads a specular outlier: uniform "
                                "between its range and max range (decision 0920)"),
    },
    "radio": {
        "profile": Field(str, "espnow-v1", choices=RADIO_PROFILES, aliases=RADIO_ALIASES),
        "mac": Field(str, DEFAULT_MAC, choices=SCENARIO_MACS, aliases=MAC_ALIASES,
                     doc="'default' = the radio's own MAC"),
        "range_m": Field(float, 0.5, lo=0.0, hi=1000.0, lo_open=True),
        "channels": Field(int, 1, lo=1, hi=16),
        "loss": Field(str, "none", choices=LOSS_MODELS),
        "loss_p": Field(float, 0.0, lo=0.0, hi=1.0, doc="bernoulli loss probability"),
        "loss_p_good_bad": Field(float, 0.01, lo=0.0, hi=1.0),
        "loss_p_bad_good": Field(float, 0.2, lo=0.0, hi=1.0, lo_open=True),
        "loss_p_bad": Field(float, 1.0, lo=1.0, hi=1.0,
                            doc="bad-state loss probability; the engine loses every frame there"),
        "propagation": Field(str, "disk", choices=PROPAGATIONS,
                             doc="disk: range_m decides; log_distance: the path loss below "
                                 "(range_m stays the range the robots' planner assumes)"),
        "tx_power_dbm": Field(float, 0.0, lo=-40.0, hi=30.0, doc="log_distance"),
        "ref_loss_db": Field(float, 40.05, lo=0.0, hi=120.0,
                             doc="log_distance: path loss at 1 m (free space at 2.4 GHz: 40.05)"),
        "path_loss_exponent": Field(float, 3.0, lo=1.0, hi=8.0, doc="log_distance: n"),
        "shadowing_sigma_db": Field(float, 4.0, lo=0.0, hi=20.0,
                                    doc="log_distance: log-normal shadowing per robot pair, "
                                        "seeded, clipped at 3 sigma"),
        "wall_loss_db": Field(float, 3.0, lo=0.0, hi=100.0,
                              doc="log_distance: per wall (a run of arena wall cells) on the "
                                  "line of sight"),
        "sensitivity_dbm": Field(float, -94.0, lo=-150.0, hi=0.0,
                                 doc="log_distance: 50 % decode point and carrier sense; "
                                     "capture: the SINR's noise is sensitivity - capture_db"),
        "capture": Field(str, "none", choices=CAPTURES,
                         doc="none: any overlap loses both frames; sinr: a frame survives "
                             "with SINR >= capture_db against the sum of interferers"),
        "capture_db": Field(float, 10.0, lo=0.0, hi=60.0, doc="capture: SINR threshold"),
    },
    "contacts": {
        "schedule": Field(str, "radio", choices=CONTACT_SCHEDULES),
        "window_steps": Field(int, 1, lo=1, hi=100_000, doc="B: the base graph's union window"),
        "step_s": Field(float, 0.05, lo=0.0, hi=3600.0, lo_open=True),
        "heal_at_s": Field(float, 0.0, lo=0.0, hi=86_400.0),
    },
    "stack": {
        "impl": Field(str, "python", choices=STACKS),
        "mapper": Field(str, "atop", choices=MAPPERS),
        "merge": Field(str, "scc", choices=MERGES),
        "budget_bytes": Field(int, 110, lo=BUDGET_MIN_BYTES,
                              hi=max(p.max_payload_bytes for p in RADIOS)),
        "refresh_every_ticks": Field(int, 4, lo=1, hi=65_535),
        # The spec's dissemination.default (decision 0831).
        "dissemination": Field(str, DISSEMINATION_DEFAULT, choices=DISSEMINATIONS),
        "ekf": Field(str, "consider", choices=EKF_CHOICES,
                     doc="the pose filter: consider (the map's error as a consider state, "
                         "decision 0930) or seed (the seed paper's: the map taken as exact)"),
    },
    # A sub-table of [stack]: `[stack.digest]` in TOML, `stack.digest.k` as a dotted key.
    "stack.digest": {
        "imin_ticks": Field(int, _DIGEST.imin_ticks, lo=1, hi=65_535,
                            doc="Trickle's shortest interval"),
        "imax_ticks": Field(int, _DIGEST.imax_ticks, lo=1, hi=65_535 << 16,
                            doc="imin_ticks * 2^d, d in 0..16"),
        "k": Field(int, _DIGEST.k, lo=1, hi=255, doc="Trickle redundancy"),
        "answer_blocks_per_tick": Field(int, _DIGEST.answer_blocks_per_tick, lo=1, hi=255),
        "entries_per_tick": Field(int, _DIGEST.entries_per_tick, lo=1, hi=255),
        "difference_answers": Field(bool, _DIGEST.difference_answers,
                                    doc="decision 1018's prototype, Python stack only"),
    },
}


@dataclass(frozen=True, slots=True)
class ArenaConfig:
    """What the world is: a procedural arena or a ROS map (path + rescale)."""

    kind: str = "randomized_clutter"
    width_m: float = 2.0
    height_m: float = 2.0
    obstacles: int = 12
    thin_obstacles: int = 6
    map: str = ""
    map_m_per_px: float = 0.0
    map_loader: str = DEFAULT_MAP_LOADER
    region: tuple[float, float, float, float] | None = None

    def __post_init__(self) -> None:
        if self.region is not None:  # a list from code building configs: the same checks
            object.__setattr__(self, "region",
                               _check_box(SCHEMA["arena"]["region"], self.region, "arena.region"))
        _check_section("arena", self)
        if self.kind == "map" and not self.map:
            raise UsageError(
                "arena.map: kind = 'map' needs a ROS map_server YAML path (or --map PATH)"
            )


@dataclass(frozen=True, slots=True)
class SwarmConfig:
    """How many robots, their control rate, speed and size."""

    robots: int = 8
    rate_hz: float = 20.0
    speed_mps: float = 0.1
    diameter_m: float = 0.05

    def __post_init__(self) -> None:
        _check_section("swarm", self)


@dataclass(frozen=True, slots=True)
class RunConfig:
    """Simulated duration and the one seed every random stream is spawned from."""

    duration_s: float = 60.0
    seed: int = 0
    settle_s: float | None = None  # None: no settle phase (robots map to the end)
    # None: run to duration_s; else stop once agreement has held this long (decision 0963)
    stop_after_agreement_s: float | None = None

    def __post_init__(self) -> None:
        _check_section("run", self)
        if self.settle_s is not None and not self.settle_s < self.duration_s:
            raise UsageError(f"run.settle_s: got {self.settle_s!r}; allowed a number with "
                             f"0 <= value < run.duration_s = {self.duration_s:g}")
        if self.stop_after_agreement_s is not None and self.settle_s is None:
            # before the settle start robots still map: agreement then is not an end
            raise UsageError("run.stop_after_agreement_s: needs run.settle_s (agreement is "
                             "only an end once robots stop mapping); set both or neither")


@dataclass(frozen=True, slots=True)
class IrArrayConfig:
    """The radial IR range array; its defaults are the world's `SensorConfig` defaults."""

    beams: int = _SENSOR_DEFAULTS.beams
    max_range_m: float = _SENSOR_DEFAULTS.max_range_m
    noise_sd_m: float = _SENSOR_DEFAULTS.range_noise_sd_m
    dropout_p: float = _SENSOR_DEFAULTS.dropout_p
    specular_p: float = _SENSOR_DEFAULTS.specular_p

    def __post_init__(self) -> None:
        _check_section("sensor", self)


@dataclass(frozen=True, slots=True)
class RadioConfig:
    """Radio profile, MAC, range, channels, the loss model, propagation and capture."""

    profile: str = "espnow-v1"
    mac: str = DEFAULT_MAC
    range_m: float = 0.5
    channels: int = 1
    loss: str = "none"
    loss_p: float = 0.0
    loss_p_good_bad: float = 0.01
    loss_p_bad_good: float = 0.2
    loss_p_bad: float = 1.0
    propagation: str = "disk"
    tx_power_dbm: float = 0.0
    ref_loss_db: float = 40.05
    path_loss_exponent: float = 3.0
    shadowing_sigma_db: float = 4.0
    wall_loss_db: float = 3.0
    sensitivity_dbm: float = -94.0
    capture: str = "none"
    capture_db: float = 10.0

    def __post_init__(self) -> None:
        _check_section("radio", self)
        for key, aliases in (("profile", RADIO_ALIASES), ("mac", MAC_ALIASES)):
            value = getattr(self, key)
            object.__setattr__(self, key, aliases.get(value, value))  # canonical names
        if self.mac != DEFAULT_MAC and self.mac not in macs_for(self.profile):
            allowed = [DEFAULT_MAC, *(m for m in macs_for(self.profile) if m in SCENARIO_MACS)]
            raise UsageError(
                f"radio.mac: {self.mac!r} does not run on radio.profile {self.profile!r}; "
                f"allowed {', '.join(repr(m) for m in allowed)}"
            )

    @property
    def mac_kind(self) -> str:
        """The MAC the engine runs: `mac`, or the radio's default for 'default'."""
        return profile(self.profile).default_mac if self.mac == DEFAULT_MAC else self.mac

    @property
    def mtu_bytes(self) -> int:
        """Largest payload one frame of this radio carries (the radio profile's)."""
        return profile(self.profile).max_payload_bytes


@dataclass(frozen=True, slots=True)
class ContactConfig:
    """Who can talk to whom: the radio itself, or a scripted contact schedule.

    Scripted schedules replace radio range (the medium still applies airtime and loss); each
    holds for `step_s`, and its measured B is `window_steps` steps (netsim.engine.connectivity):
    `ring` (n >= 3; n >= 2B when B > 1) and `line` (B <= n - 1) activate the base graph's edges
    one group per step, so the union over every B consecutive steps is the base graph;
    `matching` (2 <= B <= n - 1) activates matchings drawn from a seeded random path;
    `healing_partition` keeps two halves (ids below n/2 and the rest, each a path) apart until
    `heal_at_s`, then joins them.
    """

    schedule: str = "radio"
    window_steps: int = 1
    step_s: float = 0.05
    heal_at_s: float = 0.0

    def __post_init__(self) -> None:
        _check_section("contacts", self)


@dataclass(frozen=True, slots=True)
class StackConfig:
    """The protocol stack a robot runs and its knobs."""

    impl: str = "python"
    mapper: str = "atop"
    merge: str = "scc"
    budget_bytes: int = 110
    refresh_every_ticks: int = 4
    dissemination: str = DISSEMINATION_DEFAULT
    ekf: str = "consider"

    def __post_init__(self) -> None:
        _check_section("stack", self)
        if self.impl == "firmware" and (
            self.mapper not in FIRMWARE_MAPPERS or self.merge not in FIRMWARE_MERGES
        ):
            raise UsageError(
                f"stack: impl 'firmware' with mapper {self.mapper!r} and merge "
                f"{self.merge!r} (--stack/--mapper/--merge or [stack]); {FIRMWARE_SUPPORTS}"
            )


@dataclass(frozen=True, slots=True)
class StackDigestConfig:
    """The digest policy's parameters, `[stack.digest]` (decision 0810)."""

    imin_ticks: int = _DIGEST.imin_ticks
    imax_ticks: int = _DIGEST.imax_ticks
    k: int = _DIGEST.k
    answer_blocks_per_tick: int = _DIGEST.answer_blocks_per_tick
    entries_per_tick: int = _DIGEST.entries_per_tick
    difference_answers: bool = _DIGEST.difference_answers

    def __post_init__(self) -> None:
        _check_section("stack.digest", self)
        try:
            self.protocol()
        except LocalProtocolError as exc:
            # "DigestConfig.imax_ticks must be ..." -> "stack.digest.imax_ticks must be ..."
            raise UsageError(str(exc).replace("DigestConfig.", "stack.digest.", 1)) from None

    def protocol(self) -> DigestConfig:
        """Return the stack's DigestConfig of these values."""
        return DigestConfig(self.imin_ticks, self.imax_ticks, self.k,
                            self.answer_blocks_per_tick, self.entries_per_tick,
                            self.difference_answers)


@dataclass(frozen=True, slots=True)
class SimConfig:
    """One run, fully specified: built from a validated scenario (and overrides).

    `name`/`description` label the run; `source` is the scenario file it came from (for
    messages and for resolving relative paths; it does not affect results).
    """

    name: str = DEFAULT_SCENARIO
    description: str = ""
    arena: ArenaConfig = dataclasses.field(default_factory=ArenaConfig)
    swarm: SwarmConfig = dataclasses.field(default_factory=SwarmConfig)
    run: RunConfig = dataclasses.field(default_factory=RunConfig)
    sensor: IrArrayConfig = dataclasses.field(default_factory=IrArrayConfig)
    radio: RadioConfig = dataclasses.field(default_factory=RadioConfig)
    contacts: ContactConfig = dataclasses.field(default_factory=ContactConfig)
    stack: StackConfig = dataclasses.field(default_factory=StackConfig)
    stack_digest: StackDigestConfig = dataclasses.field(default_factory=StackDigestConfig)
    source: str = ""

    def __post_init__(self) -> None:
        self._check_schedule()
        self._check_digest_window()
        if self.stack_digest.difference_answers and self.stack.impl == "firmware":
            # 1018: the C stack has no difference answers; refuse rather than ignore.
            raise UsageError("stack.digest.difference_answers: true needs stack.impl "
                             "'python' (decision 1018: not in the firmware)")

    def check_fits_radio(self) -> None:
        """Refuse a packet budget above the radio's MTU (a run could not send its frames).

        Not part of `__post_init__`: `netsim budget` builds such a config on purpose, to
        report that it does not fit (exit 1) rather than call it bad input.
        """
        mtu = self.radio.mtu_bytes
        if self.stack.budget_bytes > mtu:
            raise UsageError(
                f"stack.budget_bytes: {self.stack.budget_bytes} does not fit radio "
                f"{self.radio.profile!r}; allowed {BUDGET_MIN_BYTES}..{mtu}"
            )

    def _check_schedule(self) -> None:
        # The engine's schedules exist only for these (n, B); say so before anything runs.
        c, n = self.contacts, self.swarm.robots
        b = c.window_steps
        need = {
            "ring": ("n >= 3 and (B = 1 or n >= 2B)", n >= 3 and (b == 1 or n >= 2 * b)),
            "line": ("n >= 2 and B <= n - 1", n >= 2 and b <= n - 1),
            "matching": ("2 <= B <= n - 1", 2 <= b <= n - 1),
            "healing_partition": (
                "n >= 2 and step_s <= heal_at_s < run.duration_s",
                n >= 2 and c.step_s <= c.heal_at_s < self.run.duration_s,
            ),
        }
        if c.schedule in need and not need[c.schedule][1]:
            raise UsageError(
                f"contacts: schedule {c.schedule!r} with swarm.robots n = {n}, "
                f"contacts.window_steps B = {b}, heal_at_s = {c.heal_at_s:g}; "
                f"allowed {need[c.schedule][0]}"
            )

    def _check_digest_window(self) -> None:
        """Decision 0839's precondition where B is known: imax_ticks >= 2 B (B in ticks).

        At I = imax the root fires at s + [I/2, I), s a multiple of I, so with a smaller imax
        every fire can fall on a tick a scripted link is down (decision 0866).
        """
        c = self.contacts
        if self.stack.dissemination != "digest" or c.schedule not in SCRIPTED_SCHEDULES:
            return
        step_us = round(c.step_s * 1e6)
        period_us = round(1e6 / self.swarm.rate_hz)
        window_ticks = -(-c.window_steps * step_us // period_us)  # int ceil
        imax = self.stack_digest.imax_ticks
        if imax < 2 * window_ticks:
            raise UsageError(
                f"stack.digest.imax_ticks: got {imax}; the scripted contacts' window "
                f"B = {c.window_steps} steps of {c.step_s:g} s is {window_ticks} ticks at "
                f"{self.swarm.rate_hz:g} Hz, and digest needs imax_ticks >= 2 B = "
                f"{2 * window_ticks} (decisions 0839, 0866); raise it or shorten the window")

    # Short aliases the simulator and reports use most.
    @property
    def robots(self) -> int:
        """Number of robots."""
        return self.swarm.robots

    @property
    def seed(self) -> int:
        """The run's seed."""
        return self.run.seed

    @property
    def duration_s(self) -> float:
        """Simulated duration in seconds."""
        return self.run.duration_s

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """Return the scenario as nested plain data (sections -> keys), TOML-shaped."""
        out: dict[str, dict[str, Any]] = {
            "scenario": {"name": self.name, "description": self.description}
        }
        for section in SCHEMA:
            if section != "scenario":
                out[section] = dataclasses.asdict(getattr(self, section_attr(section)))
        return out


_SECTION_TYPES: dict[str, type] = {
    "arena": ArenaConfig,
    "swarm": SwarmConfig,
    "run": RunConfig,
    "sensor": IrArrayConfig,
    "radio": RadioConfig,
    "contacts": ContactConfig,
    "stack": StackConfig,
    "stack.digest": StackDigestConfig,
}


def section_attr(section: str) -> str:
    """SimConfig's attribute for a schema section ("stack.digest" -> "stack_digest")."""
    return section.replace(".", "_")


def _check_section(section: str, obj: Any) -> None:
    """Validate a constructed section (so code building configs gets the same checks)."""
    for key, spec in SCHEMA[section].items():
        check_value(spec, getattr(obj, key), f"{section}.{key}")


def _check_box(spec: Field, value: Any, where: str) -> tuple[float, float, float, float]:
    """Check a rectangle [x0, y0, x1, y1] (finite, x0 < x1, y0 < y1); return it as floats."""
    ok = (isinstance(value, (list, tuple)) and len(value) == 4
          and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                  for v in value))
    if not ok or not (value[0] < value[2] and value[1] < value[3]):
        raise UsageError(f"{where}: got {value!r}; allowed {spec.allowed()}")
    return (float(value[0]), float(value[1]), float(value[2]), float(value[3]))


def check_value(spec: Field, value: Any, where: str) -> Any:
    """Check one value against its schema field; return it coerced (int -> float).

    Args:
        spec: the schema field.
        value: what was given.
        where: how to name it in an error ("file.toml: radio.range_m" or "--robots").

    Raises:
        UsageError: naming `where`, the value given and what is allowed.
    """
    if spec.nullable and value is None:
        return None  # the key was left out: the feature it enables is off
    if spec.kind is tuple:
        return _check_box(spec, value, where)
    if spec.kind is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    ok_type = isinstance(value, spec.kind) and not (
        spec.kind is not bool and isinstance(value, bool)
    )
    if not ok_type:
        raise UsageError(f"{where}: got {value!r} ({_tname(value)}); allowed {spec.allowed()}")
    if spec.aliases and value in spec.aliases:
        value = spec.aliases[value]  # outputs carry the canonical name
    if spec.choices is not None and value not in spec.choices:
        raise UsageError(f"{where}: got {value!r}; allowed {spec.allowed()}")
    if spec.kind in (int, float):
        bad = (
            (isinstance(value, float) and not math.isfinite(value))
            or (spec.lo is not None and (value <= spec.lo if spec.lo_open else value < spec.lo))
            or (spec.hi is not None and value > spec.hi)
        )
        if bad:
            raise UsageError(f"{where}: got {value!r}; allowed {spec.allowed()}")
    return value


def _tname(value: Any) -> str:
    return {bool: "boolean", int: "integer", float: "number", str: "string"}.get(
        type(value), type(value).__name__
    )


def scenario_dir() -> Path:
    """Return the folder of the built-in scenarios, found through `importlib.resources`.

    The same call works for an editable install (the files stay in the checkout's
    scenarios/), a wheel and an sdist-built install: each puts the package on disk, where
    `files()` is a real folder. A relative `arena.map` in a built-in resolves against it.
    """
    return Path(str(resources.files(SCENARIO_PACKAGE)))


def builtin_scenarios() -> dict[str, Path]:
    """Built-in scenario names -> files, in name order."""
    return {p.stem: p for p in sorted(scenario_dir().glob("*.toml"))}


def builtin_sweeps() -> dict[str, Path]:
    """Built-in sweep names (`netsim sweep NAME`) -> files, in name order."""
    return {p.stem: p for p in sorted((scenario_dir() / "sweeps").glob("*.toml"))}


def describe_builtins() -> list[tuple[str, str]]:
    """(name, one-line description) for every built-in scenario, in name order."""
    out = []
    for name, path in builtin_scenarios().items():
        raw = _read_toml(path)
        desc = raw.get("scenario", {}).get("description", "")
        out.append((name, str(desc)))
    return out


def resolve_scenario(name_or_path: str | None) -> Path:
    """Find a scenario: a built-in name, or a path to a .toml file.

    Raises:
        UsageError: if neither exists, listing the built-in names.
    """
    name = name_or_path or DEFAULT_SCENARIO
    builtins = builtin_scenarios()
    if name in builtins:
        return builtins[name]
    path = Path(name)
    if path.suffix == ".toml" and path.is_file():
        return path
    raise UsageError(
        f"scenario: {name!r} is neither a built-in nor a .toml file; "
        f"built-ins: {', '.join(builtins)}"
    )


def read_toml_file(path: Path, what: str) -> dict[str, Any]:
    """Read a TOML file (`what` names it in errors: "scenario", "sweep file").

    Raises:
        UsageError: one line naming the file when it cannot be read, is not UTF-8 text (TOML
            is UTF-8 by definition) or is not valid TOML.
    """
    # tomllib.load would decode the same bytes the same way (UTF-8, newlines as they are).
    text = read_text_file(path, what, "a UTF-8 TOML file")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise UsageError(f"{path}: not valid TOML: {exc}") from None


def _read_toml(path: Path) -> dict[str, Any]:
    return read_toml_file(path, "scenario")


def validate_raw(raw: Mapping[str, Any], origin: str) -> dict[str, dict[str, Any]]:
    """Check a TOML-shaped mapping against `SCHEMA`; return it complete with defaults.

    Args:
        raw: sections -> keys -> values, as tomllib returns them.
        origin: how to name the source in errors (a file path).

    Raises:
        UsageError: on an unknown section or key, a wrong type or an impossible value.
    """
    out: dict[str, dict[str, Any]] = {}
    raw = _flatten_subtables(raw)
    for section, table in raw.items():
        if section not in SCHEMA:
            raise UsageError(
                f"{origin}: unknown section [{section}]; allowed sections: {', '.join(SCHEMA)}"
            )
        if not isinstance(table, Mapping):
            raise UsageError(
                f"{origin}: {section}: got {table!r} ({_tname(table)}); allowed a table [{section}]"
            )
        for key in table:
            if key not in SCHEMA[section]:
                raise UsageError(
                    f"{origin}: unknown key {section}.{key}; allowed keys in [{section}]: "
                    f"{', '.join(SCHEMA[section])}"
                )
    for section, fields in SCHEMA.items():
        table = raw.get(section, {})
        out[section] = {}
        for key, spec in fields.items():
            value = table[key] if key in table else spec.default
            out[section][key] = check_value(spec, value, f"{origin}: {section}.{key}")
    return out


def _flatten_subtables(raw: Mapping[str, Any]) -> dict[str, Any]:
    """Move sub-tables such as [stack.digest] (raw["stack"]["digest"]) to "stack.digest"."""
    out = dict(raw)
    for dotted in SCHEMA:
        parent, _, child = dotted.partition(".")
        table = out.get(parent)
        if child and isinstance(table, Mapping) and child in table:
            sub = table[child]
            out[parent] = {k: v for k, v in table.items() if k != child}
            out[dotted] = sub
    return out


def build_config(data: Mapping[str, Mapping[str, Any]], origin: str,
                 fit_radio: bool = True) -> SimConfig:
    """Build a `SimConfig` from validated sections; cross-field errors name `origin`.

    `fit_radio=False` skips `SimConfig.check_fits_radio` (for `netsim budget` only).
    """
    sections = {k: dict(v) for k, v in data.items()}
    arena = sections["arena"]
    if arena["kind"] == "map" and arena["map"]:
        map_path = Path(arena["map"])
        if map_path.suffix not in (".yaml", ".yml") or not map_path.is_file():
            raise UsageError(
                f"{origin}: arena.map: {arena['map']!r} is not a readable file; allowed "
                "a ROS map_server .yaml file"
            )
    try:
        cfg = SimConfig(
            name=sections["scenario"]["name"],
            description=sections["scenario"]["description"],
            source=origin,
            **{section_attr(s): cls(**sections[s]) for s, cls in _SECTION_TYPES.items()},
        )
        if fit_radio:
            cfg.check_fits_radio()
        return cfg
    except UsageError as exc:
        raise UsageError(f"{origin}: {exc}") from None


#: One command-line override in command-line order: (section.key, value, how to name it).
#: A `--set` value is the text after `=`; a shorthand flag's (`--robots 4`) is already typed.
Override = tuple[str, Any, str]


def parse_set_value(spec: Field, text: str) -> Any:
    """Read a `--set` value: a TOML literal (6, 0.1, true, "x"), else the bare text.

    `none` (or an empty value) is None for a key that may be left out (nullable).
    """
    if spec.nullable and text.strip().lower() in ("", "none", "null"):
        return None
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text  # a bare word such as firmware or ring


def split_set(text: str) -> tuple[str, str]:
    """Split `section.key=value`; raise UsageError naming `--set` when it is not that shape."""
    dotted, eq, value = text.partition("=")
    dotted = dotted.strip()
    if not eq or not dotted:
        raise UsageError(
            f"--set: got {text!r}; allowed section.key=value, e.g. --set radio.loss_p=0.1 "
            "(see `netsim scenarios --schema`)"
        )
    return dotted, value.strip()


def _apply_overrides(data: dict[str, dict[str, Any]], overrides: Sequence[Override]) -> None:
    for dotted, value, origin in overrides:
        section, _, key = dotted.rpartition(".")
        if section not in SCHEMA:
            raise UsageError(
                f"{origin}: unknown section {section or dotted!r}; allowed sections: "
                f"{', '.join(SCHEMA)}"
            )
        if key not in SCHEMA[section]:
            raise UsageError(
                f"{origin}: unknown key {dotted!r}; allowed keys in [{section}]: "
                f"{', '.join(SCHEMA[section])}"
            )
        spec = SCHEMA[section][key]
        if isinstance(value, str) and origin.startswith("--set"):
            value = parse_set_value(spec, value)
        data[section][key] = check_value(spec, value, origin)
        if origin == "--map" and value:
            data["arena"]["kind"] = "map"  # the shorthand's own meaning (see _apply_flags)


def load_scenario(
    name_or_path: str | None = None,
    fit_radio: bool = True,
    *,
    sets: Sequence[Override] = (),
    **flags: Any,
) -> SimConfig:
    """Load and validate a scenario (a built-in name or a .toml path) into a `SimConfig`.

    Args:
        name_or_path: built-in name or .toml path; None = the default scenario.
        fit_radio: refuse a packet budget above the radio's MTU (False for `netsim budget`,
            which reports it as "does not fit").
        sets: `--set section.key=value` overrides and their shorthands in command-line
            order (`Override`), applied after `flags` (so the command line's order wins) and
            validated like the file, errors naming the `--set` or flag.
        **flags: command-line overrides (see `with_overrides`), applied before the
            cross-field checks so that e.g. `real_map` gets its `--map`.

    Raises:
        UsageError: naming the file (or flag), the key, the value given and what is allowed.
    """
    path = resolve_scenario(name_or_path)
    raw = _read_toml(path)
    data = validate_raw(raw, str(path))
    if not data["scenario"]["name"]:
        data["scenario"]["name"] = path.stem
    if data["arena"]["map"] and not Path(data["arena"]["map"]).is_absolute():
        data["arena"]["map"] = str(path.parent / data["arena"]["map"])
    _apply_flags(data, flags)
    _apply_overrides(data, sets)
    return build_config(data, str(path), fit_radio)


# Command-line flags -> (section, key); the flag names errors mention.
OVERRIDE_FLAGS: dict[str, tuple[str, str]] = {
    "robots": ("swarm", "robots"),
    "duration": ("run", "duration_s"),
    "seed": ("run", "seed"),
    "stack": ("stack", "impl"),
    "mapper": ("stack", "mapper"),
    "merge": ("stack", "merge"),
    "radio": ("radio", "profile"),
    "map": ("arena", "map"),
    "map_loader": ("arena", "map_loader"),
    "budget": ("stack", "budget_bytes"),
    "dissemination": ("stack", "dissemination"),
    "rate": ("swarm", "rate_hz"),
}


def _apply_flags(data: dict[str, dict[str, Any]], flags: Mapping[str, Any]) -> None:
    for flag, value in flags.items():
        if value is None:
            continue
        if flag not in OVERRIDE_FLAGS:
            raise UsageError(f"--{flag}: not an override; allowed: {', '.join(OVERRIDE_FLAGS)}")
        section, key = OVERRIDE_FLAGS[flag]
        data[section][key] = check_value(SCHEMA[section][key], value,
                                         "--" + flag.replace("_", "-"))
        if flag == "map":
            data["arena"]["kind"] = "map"


def with_overrides(cfg: SimConfig, **flags: Any) -> SimConfig:
    """Apply command-line overrides (None = keep) to a config, validating each.

    Keys are flag names from `OVERRIDE_FLAGS` (`robots`, `duration`, `seed`, `map`...). A
    `--map` on a scenario whose arena is not a map turns it into one; a relative `--map` is
    taken relative to the current directory.

    Raises:
        UsageError: naming the flag (`--robots`), the value and the allowed range.
    """
    data = cfg.to_dict()
    _apply_flags(data, flags)
    return build_config(data, cfg.source or "<overrides>")


def apply_dotted(cfg: SimConfig, params: Mapping[str, Any], origin: str) -> SimConfig:
    """Apply `section.key = value` overrides (a sweep point) with schema checks.

    Raises:
        UsageError: naming `origin` and the dotted key.
    """
    data = cfg.to_dict()
    for dotted, value in params.items():
        section, _, key = dotted.rpartition(".")
        if section not in SCHEMA or key not in SCHEMA[section]:
            raise UsageError(
                f"{origin}: unknown parameter {dotted!r}; allowed: section.key with sections "
                f"{', '.join(SCHEMA)} (see `netsim scenarios --schema`)"
            )
        data[section][key] = check_value(SCHEMA[section][key], value, f"{origin}: {dotted}")
    return build_config(data, origin)


def schema_lines() -> list[str]:
    """Return the schema as text lines: `section.key = default: allowed (doc)`."""
    lines = []
    for section, fields in SCHEMA.items():
        for key, spec in fields.items():
            doc = f"  ({spec.doc})" if spec.doc else ""
            lines.append(f"{section}.{key} = {spec.default!r}: {spec.allowed()}{doc}")
    return lines
