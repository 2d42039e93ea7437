"""MAC models: one state machine per station, driven by SimPy events through the medium.

Every MAC holds a bounded FIFO of frames not yet on the air (the frame contending for the
channel counts); a frame arriving at a full queue is dropped (`queue_drop`). Broadcast only:
no ACK, no retransmission. Timings and their sources: docs/decisions/0200-mac-timings.md.

- `aloha`: transmit at once; frames queued behind an own transmission go back to back.
- `slotted-aloha`: transmit at the next slot boundary (global slots of `slot_us`, i.e.
  perfectly synchronised clocks: the textbook idealisation).
- `csma`: non-persistent CSMA. Sense; if idle, commit, and the signal is on the air (and
  detectable) `sense_delay_us` later; if busy, sense again after a uniform random delay in
  [1, csma_backoff_max_us].
- `csma-ca-154`: IEEE 802.15.4 unslotted CSMA-CA: NB = 0, BE = macMinBE; wait
  random(0 .. 2^BE - 1) unit backoff periods (320 us), CCA for 128 us (busy iff any sensed
  signal overlaps the CCA window), then turnaround 192 us and transmit; on busy NB += 1,
  BE = min(BE + 1, macMaxBE), and after macMaxCSMABackoffs + 1 busy CCAs the frame is dropped
  (`access_fail`).
- `espnow`: 802.11 DCF broadcast as ESP-NOW uses it: draw k uniform in [0, CW], wait for the
  medium idle for DIFS then count k slots down, freezing while the medium is busy and resuming
  after it has been idle for DIFS again; at zero, the signal is on the air `sense_delay_us`
  later. No ACK, no retries, CW never doubles.

`MACS` is the one registry of MACs (docs/decisions/0805-one-name-per-radio.md): each entry
names its class and the radios it runs on (None: any radio), and each radio names its default
MAC in `netsim.engine.radio.RADIOS`. `resolve` turns a (MAC, radio) choice into canonical
names: a MAC bound to one radio implies that radio, a radio implies its default MAC, and a MAC
that does not run on the radio is a `UsageError` naming both. Adding a MAC is its class plus
one `MacSpec` entry. Each class also states its access time on an idle medium
(`idle_access`), which `netsim budget` and the trace reader use instead of their own figures.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from itertools import count
from typing import Any, ClassVar

import numpy as np
import simpy

from netsim.engine import medium as medium_mod
from netsim.engine.events import timers
from netsim.engine.medium import CMedium, Medium
from netsim.engine.radio import DEFAULT_RADIO, RADIOS, RadioProfile, profile
from netsim.engine.rng import BufferedUniform
from netsim.engine.trace import ACCESS_FAIL, QUEUE_DROP, FrameLog
from netsim.errors import Limit, UsageError, check_limits


@dataclass(frozen=True, slots=True)
class MacConfig:
    """MAC choice and timings (defaults: the standards' figures, see the decision note).

    Attributes:
        kind: a MAC of `MACS` (an alias is stored as its canonical name).
        queue_frames: TX queue capacity per station (frames not yet on air).
        sense_delay_us: csma/espnow: decision-to-detectable delay (CCA latency + turnaround).
        slot_us: slotted ALOHA slot; None = airtime of a radio-MTU frame.
        csma_backoff_max_us: non-persistent CSMA re-sense delay upper bound.
        min_be, max_be, max_csma_backoffs, unit_backoff_us, cca_us, turnaround_us: 802.15.4.
        difs_us, slot_time_us, cw: 802.11 DCF (802.11b figures).
    """

    kind: str = "espnow"
    queue_frames: int = 8
    sense_delay_us: int = 20
    slot_us: int | None = None
    csma_backoff_max_us: int = 5000
    min_be: int = 3
    max_be: int = 5
    max_csma_backoffs: int = 4
    unit_backoff_us: int = 320
    cca_us: int = 128
    turnaround_us: int = 192
    difs_us: int = 50
    slot_time_us: int = 20
    cw: int = 31

    # Each field's range (slot_us, which may be None, is checked on its own).
    LIMITS: ClassVar[tuple[Limit, ...]] = (
        Limit(("queue_frames", "unit_backoff_us", "slot_time_us"), 1, 1_000_000, integer=True),
        Limit(("sense_delay_us", "cca_us", "turnaround_us", "difs_us"), 0, 1_000_000,
              integer=True),
        Limit(("csma_backoff_max_us",), 1, 100_000_000, integer=True),
        Limit(("min_be", "max_be"), 0, 8, integer=True),
        Limit(("max_csma_backoffs",), 0, 5, integer=True),
        Limit(("cw",), 0, 1023, integer=True),
    )

    def __post_init__(self) -> None:
        # Accept any spelling of the registry; keep the canonical name.
        object.__setattr__(self, "kind", mac_spec(self.kind).name)
        check_limits(self, self.LIMITS)
        if self.min_be > self.max_be:
            raise UsageError(f"min_be ({self.min_be}) must be <= max_be ({self.max_be})")
        if self.slot_us is not None:
            check_limits(self, (Limit(("slot_us",), 1, 100_000_000, integer=True),))


@dataclass(frozen=True, slots=True)
class IdleAccess:
    """Time from a frame's arrival at an empty queue to its first bit on an idle medium.

    Attributes:
        mean_us: the mean over the MAC's random draws (uniform arrival times for slots).
        max_us: the longest it can take.
    """

    mean_us: float
    max_us: int


@dataclass(eq=False, repr=False)
class StationMac:
    """Base: the queue, and the hand-over to the medium.

    Constructed as ``Mac(station, cfg, medium, log, rng)``; the dataclass writes the
    constructor that stores them (eq and repr stay the object's own: a MAC is compared by
    identity, and its medium would fill a repr).
    """

    station: int
    cfg: MacConfig
    medium: Medium
    log: FrameLog
    rng: BufferedUniform
    queue: deque[tuple[int, bytes]] = field(init=False, default_factory=deque)
    on_air: bool = field(init=False, default=False)
    token: int = field(init=False, default=0)

    @staticmethod
    def idle_access(cfg: MacConfig, radio: RadioProfile) -> IdleAccess:
        """Access time on an idle medium under `cfg` (the state machine's, not a model's)."""
        raise NotImplementedError

    def __post_init__(self) -> None:
        # The environment's timer queue (decision 0954), bound once: a MAC arms a timer per
        # attempt, so the lookup stays off that path.
        self._timer = timers(self.medium.env).at

    def enqueue(self, frame_id: int, payload: bytes, now_us: int) -> None:
        """Hand a frame to the MAC (dropped and logged when the queue is full)."""
        if len(self.queue) >= self.cfg.queue_frames:
            self.log.dropped(frame_id, QUEUE_DROP)
            return
        self.queue.append((frame_id, payload))
        if len(self.queue) == 1 and not self.on_air:
            self.begin(now_us)

    def begin(self, now_us: int) -> None:
        """Start contending for the head frame."""
        raise NotImplementedError

    def transmit(self, now_us: int) -> None:
        """Put the head frame on the air now."""
        frame_id, payload = self.queue.popleft()
        self.on_air = True
        self.log.started(frame_id, now_us)
        self.medium.start_tx(self.station, frame_id, payload)

    def on_tx_end(self, now_us: int) -> None:
        """Our frame left the air: contend for the next one."""
        self.on_air = False
        if self.queue:
            self.begin(now_us)

    def on_cs_busy(self, now_us: int) -> None:
        """React to the medium becoming busy here (called only while `cs_watch` is set)."""

    def _at(self, t_us: int, fn: Callable[[simpy.Event], None]) -> None:
        self.token += 1
        self._timer(t_us, fn, self.token)

    def _go(self, ev: simpy.Event) -> None:
        # The callback that ends a wait before sending (sensing delay, turnaround): send now.
        self.transmit(int(self.medium.env.now))


class AlohaMac(StationMac):
    """Pure ALOHA."""

    @staticmethod
    def idle_access(cfg: MacConfig, radio: RadioProfile) -> IdleAccess:
        """No access delay: the frame goes out at once."""
        return IdleAccess(0.0, 0)

    def begin(self, now_us: int) -> None:
        """Transmit at once."""
        self.transmit(now_us)


class SlottedAlohaMac(StationMac):
    """Slotted ALOHA on global slots."""

    def __init__(self, *args: Any, **kw: Any) -> None:
        super().__init__(*args, **kw)
        self.slot_us = self.slot_length_us(self.cfg, self.medium.radio)

    @staticmethod
    def slot_length_us(cfg: MacConfig, radio: RadioProfile) -> int:
        """Return the slot: `cfg.slot_us`, or the airtime of a radio-MTU frame."""
        return cfg.slot_us or radio.airtime_us(radio.max_payload_bytes)

    @staticmethod
    def idle_access(cfg: MacConfig, radio: RadioProfile) -> IdleAccess:
        """Wait to the next slot boundary: 0 .. slot - 1 us, uniform for a uniform arrival."""
        slot = SlottedAlohaMac.slot_length_us(cfg, radio)
        return IdleAccess((slot - 1) / 2, slot - 1)

    def begin(self, now_us: int) -> None:
        """Wait for the next slot boundary (now, if now is one)."""
        t = -(-now_us // self.slot_us) * self.slot_us
        if t == now_us:
            self.transmit(now_us)
        else:
            self._at(t, self._fire)

    def _fire(self, ev: simpy.Event) -> None:
        self.transmit(int(self.medium.env.now))


class CsmaMac(StationMac):
    """Non-persistent CSMA with a sensing delay."""

    senses = 0  # carrier-sense attempts (the "G" of Kleinrock and Tobagi's analysis)

    @staticmethod
    def idle_access(cfg: MacConfig, radio: RadioProfile) -> IdleAccess:
        """Sense idle, then the sensing delay."""
        return IdleAccess(float(cfg.sense_delay_us), cfg.sense_delay_us)

    def begin(self, now_us: int) -> None:
        """Sense now."""
        self._sense(now_us)

    def _sense(self, now_us: int) -> None:
        self.senses += 1
        if self.medium.cs_busy_until[self.station] > now_us:
            delay = 1 + self.rng.integers(self.cfg.csma_backoff_max_us)
            self._at(now_us + delay, self._resense)
        elif self.cfg.sense_delay_us == 0:
            self.transmit(now_us)
        else:
            self._at(now_us + self.cfg.sense_delay_us, self._go)

    def _resense(self, ev: simpy.Event) -> None:
        self._sense(int(self.medium.env.now))


class CsmaCa154Mac(StationMac):
    """IEEE 802.15.4 unslotted CSMA-CA."""

    @staticmethod
    def idle_access(cfg: MacConfig, radio: RadioProfile) -> IdleAccess:
        """First backoff of 0 .. 2^macMinBE - 1 unit periods, one CCA, the turnaround."""
        fixed = cfg.cca_us + cfg.turnaround_us
        most_us = ((1 << cfg.min_be) - 1) * cfg.unit_backoff_us
        return IdleAccess(most_us / 2 + fixed, most_us + fixed)

    def begin(self, now_us: int) -> None:
        """Start the backoff procedure for the head frame."""
        self.nb = 0
        self.be = self.cfg.min_be
        self._backoff(now_us)

    def _backoff(self, now_us: int) -> None:
        periods = self.rng.integers(1 << self.be)
        self.cca_start = now_us + periods * self.cfg.unit_backoff_us
        self._at(self.cca_start + self.cfg.cca_us, self._cca_done)

    def _cca_done(self, ev: simpy.Event) -> None:
        now = int(self.medium.env.now)
        # Busy iff a sensed signal overlaps [cca_start, now): cs_busy_until is the latest end
        # of every signal sensed so far.
        if self.medium.cs_busy_until[self.station] > self.cca_start:
            self.nb += 1
            self.be = min(self.be + 1, self.cfg.max_be)
            if self.nb > self.cfg.max_csma_backoffs:
                frame_id, _ = self.queue.popleft()
                self.log.dropped(frame_id, ACCESS_FAIL)
                if self.queue:
                    self.begin(now)
                return
            self._backoff(now)
        else:
            self._at(now + self.cfg.turnaround_us, self._go)


class DcfMac(StationMac):
    """802.11 DCF broadcast (ESP-NOW): DIFS + frozen backoff countdown, no ACK."""

    @staticmethod
    def idle_access(cfg: MacConfig, radio: RadioProfile) -> IdleAccess:
        """DIFS, k of 0 .. CW slots (drawn for every frame), then the sensing delay."""
        fixed = cfg.difs_us + cfg.sense_delay_us
        return IdleAccess(cfg.cw / 2 * cfg.slot_time_us + fixed, cfg.cw * cfg.slot_time_us + fixed)

    def begin(self, now_us: int) -> None:
        """Draw the backoff counter and start waiting for an idle medium."""
        self.slots_left = self.rng.integers(self.cfg.cw + 1)
        self._attempt(now_us)

    def _attempt(self, now_us: int) -> None:
        medium = self.medium
        busy_until = medium.cs_busy_until[self.station]
        if busy_until > now_us:
            # Resume when the carrier clears (the medium batches resumes of one time).
            medium.defer_resume(self, busy_until)
            return
        self.count_start = now_us
        self.fire_at = now_us + self.cfg.difs_us + self.slots_left * self.cfg.slot_time_us
        medium.set_watch(self.station, True)
        medium.close_resumes_at(self.fire_at)
        self._at(self.fire_at, self._fire)

    def on_cs_busy(self, now_us: int) -> None:
        """Freeze the countdown: keep the slots not yet counted."""
        if now_us >= self.fire_at:
            return  # our countdown ends now: we transmit too (a collision)
        elapsed = now_us - self.count_start - self.cfg.difs_us
        if elapsed > 0:
            self.slots_left -= min(self.slots_left, elapsed // self.cfg.slot_time_us)
        self.medium.set_watch(self.station, False)
        self.medium.defer_resume(self, self.medium.cs_busy_until[self.station])

    def _fire(self, ev: simpy.Event) -> None:
        if ev._value != self.token:
            return
        self.medium.set_watch(self.station, False)
        now = int(self.medium.env.now)
        if self.cfg.sense_delay_us == 0:
            self.transmit(now)
        else:
            self._at(now + self.cfg.sense_delay_us, self._go)


class CompiledDcf:
    """The DCF of one medium's stations in C (`netsim._medium`'s nc_dcf, decision 1004).

    Made by the first `CDcfMac` on a `CMedium` (`CompiledDcf.of`). The stations' countdown
    state and the DCF's timers (batches of resumes, countdown ends) live in C; each step of
    the reference that schedules them (a station's `begin` after its draw, a frame start's
    carrier-sense onsets) is one C call, and the engine's timer loop runs the DCF's timers
    in C, merged with its own by key (`Timers._run_merged`), calling back here only for a
    countdown end that sends (`send`). Around every C call that may schedule, the engine
    counter is handed to C and back (`_enter`, `_leave`), so each DCF timer takes the number
    the reference's would and the merged order is the reference's (decision 0954).
    """

    #: Timers run in C to keep as (t, eid, kind) for tests (0: no trace).
    trace_cap = 0

    def __init__(self, medium: CMedium, cfg: MacConfig) -> None:
        ffi, lib = medium_mod._medium_ffi, medium_mod._medium_lib
        assert ffi is not None and lib is not None
        self.medium = medium
        self.env = medium.env
        self.cfg = cfg
        self._lib = lib
        n = medium.n
        size = max(n, 1)
        self._d = ffi.new("nc_dcf_t *")
        self._i64 = np.zeros(8 * size, dtype=np.int64)
        self._i32 = np.zeros(12 * size, dtype=np.int32)
        self._trace = np.zeros(3 * max(self.trace_cap, 1), dtype=np.int64)
        rc = lib.nc_dcf_init(self._d, n, cfg.difs_us, cfg.slot_time_us, medium.cs_busy_until,
                             medium.cs_watch, ffi.from_buffer("int64_t[]", self._i64),
                             ffi.from_buffer("int32_t[]", self._i32),
                             ffi.from_buffer("int64_t[]", self._trace) if self.trace_cap
                             else ffi.NULL, self.trace_cap)
        if rc != 0:
            raise UsageError(f"mac espnow: the compiled DCF refused n_stations = {n}")
        self._out5 = ffi.new("int64_t[5]")
        self._tq = timers(medium.env)
        if self._tq.aux is not None:
            raise UsageError("mac espnow: one compiled DCF per environment")
        self._tq.aux = self
        self._sense_delay_us = cfg.sense_delay_us

    @staticmethod
    def of(medium: CMedium, cfg: MacConfig) -> CompiledDcf:
        """Return the medium's compiled DCF (made on first use; one MAC configuration each)."""
        dcf = medium.dcf
        if dcf is None:
            dcf = CompiledDcf(medium, cfg)
            medium.dcf = dcf
        elif dcf.cfg != cfg:
            raise UsageError("mac espnow: the compiled DCF takes one MAC configuration per "
                             "medium; pass compiled=False for stations configured apart")
        return dcf

    def _enter(self) -> None:
        # C numbers the timers it schedules from the engine counter's next value ...
        self._d.eid_next = next(self.env._eid)

    def _leave(self, rc: int) -> None:
        # ... and the counter goes on after the last number C gave (the same numbers as the
        # reference's `Timers.at` calls in the same order).
        self.env._eid = count(self._d.eid_next)
        if rc < 0:
            raise RuntimeError(f"compiled DCF: step refused ({rc}): a station asked for a "
                               "second timer while one was waiting; use compiled=False")
        if not self._tq.running:
            d = self._d
            self._tq.guard(d.top_t, d.top_eid)

    def begin(self, station: int, slots: int, now_us: int) -> None:
        """`DcfMac.begin` after the draw of `slots`."""
        self._enter()
        self._leave(self._lib.nc_dcf_begin(self._d, station, slots, now_us))

    def freeze(self, now_us: int, w: int) -> None:
        """Freeze at a frame start's carrier-sense onsets: the medium's `w` watched stations."""
        self._enter()
        self._leave(self._lib.nc_dcf_freeze(self._d, now_us, w, self.medium._watched))

    def freeze_one(self, station: int, now_us: int) -> None:
        """One station's onset (`on_cs_busy` called by a driver of its own)."""
        ffi = medium_mod._medium_ffi
        assert ffi is not None
        self._enter()
        self._leave(self._lib.nc_dcf_freeze(self._d, now_us, 1,
                                            ffi.new("int32_t[1]", [station])))

    def run(self, lim_t: int, lim_eid: int) -> bool:
        """Run the DCF's timers before the key (lim_t, lim_eid); True if one sent a frame."""
        self._enter()
        rc = self._lib.nc_dcf_run(self._d, lim_t, lim_eid)
        self.env._eid = count(self._d.eid_next)
        if rc < 0:
            self._leave(rc)
        if rc == 1:
            d = self._d
            now = d.now_us
            self.env._now = now
            mac = self.medium.macs[d.fired]
            assert mac is not None
            if self._sense_delay_us == 0:
                mac.transmit(now)
            else:
                # DcfMac._fire's `_at`: its token guards nothing after a countdown end fired.
                self._tq.at(now + self._sense_delay_us, mac._go)
            return True
        return False

    def traced(self) -> list[tuple[int, int, int]]:
        """Return the timers run in C so far, (t_us, eid, kind), up to `trace_cap` of them."""
        n = int(self._d.trace_len)
        a = self._trace[:3 * n].tolist()
        return [(a[j], a[j + 1], a[j + 2]) for j in range(0, 3 * n, 3)]

    def counts(self) -> tuple[int, int]:
        """Return (timers run in C, countdown ends taken out at a freeze) so far."""
        return int(self._d.ran), int(self._d.removed)

    def state(self, station: int) -> tuple[int, int, int, int, int]:
        """Return a station's countdown state.

        (slots_left, count_start, fire_at, heap index of its countdown end or -1, the batch
        it waits in or -1).
        """
        if self._lib.nc_dcf_state(self._d, station, self._out5) != 0:
            raise UsageError(f"compiled DCF: station {station} is not in 0..{self.medium.n - 1}")
        o = self._out5
        return int(o[0]), int(o[1]), int(o[2]), int(o[3]), int(o[4])


def dcf_compiled_available() -> bool:
    """Whether `netsim._medium` is built with the compiled DCF."""
    lib = medium_mod._medium_lib
    return lib is not None and hasattr(lib, "nc_dcf_init")


class CDcfMac(DcfMac):
    """`DcfMac` with its state and arithmetic in C (`CompiledDcf`, decision 1004).

    The same draws (this station's stream, in `begin`), the same timers in the same order,
    so the same runs. Needs the compiled medium (`CMedium`).
    """

    def __post_init__(self) -> None:
        super().__post_init__()
        if not isinstance(self.medium, CMedium) or not dcf_compiled_available():
            raise UsageError("mac espnow: the compiled DCF needs the compiled medium "
                             "(netsim._medium built, Medium(compiled=True)); pass "
                             "compiled=False for the reference DcfMac")
        self.dcf = CompiledDcf.of(self.medium, self.cfg)

    def begin(self, now_us: int) -> None:
        """Draw the backoff counter (as the reference) and start waiting for an idle medium."""
        self.dcf.begin(self.station, self.rng.integers(self.cfg.cw + 1), now_us)

    def on_cs_busy(self, now_us: int) -> None:
        """Freeze the countdown (the compiled medium calls `CompiledDcf.freeze` instead)."""
        self.dcf.freeze_one(self.station, now_us)


@dataclass(frozen=True, slots=True)
class MacSpec:
    """One MAC of the registry.

    Attributes:
        name: canonical name (what outputs print).
        cls: its state machine.
        radios: canonical names of the radios it runs on; None = any radio.
        max_throughput: the best share of airtime that carries decoded frames (1 for the
            carrier-sense MACs, an optimistic bound; 1/(2e) and 1/e for pure and slotted
            ALOHA, Abramson and Roberts); `netsim budget` divides capacity by it.
        aliases: other spellings accepted on input.
    """

    name: str
    cls: type[StationMac]
    radios: tuple[str, ...] | None = None
    max_throughput: float = 1.0
    aliases: tuple[str, ...] = ()

    def runs_on(self, radio: str) -> bool:
        """Whether this MAC runs on the radio of canonical name `radio`."""
        return self.radios is None or radio in self.radios


MACS: dict[str, MacSpec] = {
    m.name: m
    for m in (
        MacSpec("aloha", AlohaMac, max_throughput=1 / (2 * math.e)),
        MacSpec("slotted-aloha", SlottedAlohaMac, max_throughput=1 / math.e),
        MacSpec("csma", CsmaMac),
        MacSpec("csma-ca-154", CsmaCa154Mac, radios=("ieee802154",)),
        MacSpec("espnow", DcfMac, radios=("espnow-v1", "espnow-v2")),
    )
}
MAC_KINDS: tuple[str, ...] = tuple(MACS)
_BY_SPELLING: dict[str, MacSpec] = {**{a: m for m in MACS.values() for a in m.aliases}, **MACS}


def mac_names() -> str:
    """List the MAC names for help texts and errors, each with the radios it is bound to."""
    return ", ".join(
        m.name + "".join(f" (= {a})" for a in m.aliases)
        + (f" [{'/'.join(m.radios)} only]" if m.radios is not None else "")
        for m in MACS.values()
    )


def mac_spec(name: str, where: str = "mac") -> MacSpec:
    """Look a MAC up by its canonical name or an alias.

    Raises:
        UsageError: unknown name, naming `where` and the known MACs.
    """
    try:
        return _BY_SPELLING[name]
    except (KeyError, TypeError):
        raise UsageError(f"{where}: got {name!r}; allowed one of {mac_names()}") from None


def macs_for(radio: str) -> list[str]:
    """Canonical names of the MACs that run on the radio `radio` (canonical name)."""
    return [m.name for m in MACS.values() if m.runs_on(radio)]


def resolve(
    mac: str | None,
    radio: str | None,
    mac_where: str = "--mac",
    radio_where: str = "--radio",
) -> tuple[str, str]:
    """Canonical (MAC, radio) for a choice of either, both or neither.

    No radio: the one radio the MAC is bound to, else `DEFAULT_RADIO` (the first of its
    radios if it is not among them). No MAC: the radio's default MAC.

    Raises:
        UsageError: an unknown name, or a MAC that does not run on the radio (naming both
            and what the radio allows).
    """
    spec = mac_spec(mac, mac_where) if mac is not None else None
    if radio is None:
        if spec is not None and spec.radios is not None and DEFAULT_RADIO not in spec.radios:
            radio = spec.radios[0]
        else:
            radio = DEFAULT_RADIO
    rp = profile(radio, radio_where)
    if spec is None:
        return rp.default_mac, rp.name
    if not spec.runs_on(rp.name):
        bound = "/".join(spec.radios or ())
        raise UsageError(
            f"{mac_where} {spec.name!r} does not run on {radio_where} {rp.name!r} (it runs on "
            f"{bound}); allowed on {rp.name}: {', '.join(macs_for(rp.name))}"
        )
    return spec.name, rp.name


def idle_access(cfg: MacConfig, radio: RadioProfile) -> IdleAccess:
    """Access time of the MAC `cfg.kind` on an idle medium of `radio`."""
    return MACS[cfg.kind].cls.idle_access(cfg, radio)


def _check_registry() -> None:
    # A radio whose default MAC does not exist or does not run on it would fail only at run
    # time; refuse it at import instead.
    for r in RADIOS:
        if r.default_mac not in MACS or not MACS[r.default_mac].runs_on(r.name):
            raise RuntimeError(f"radio {r.name}: default MAC {r.default_mac!r} does not run on it")
    for m in MACS.values():
        for name in m.radios or ():
            if profile(name).name != name:
                raise RuntimeError(f"mac {m.name}: {name!r} is not a canonical radio name")


_check_registry()


def make_mac(
    station: int,
    cfg: MacConfig,
    medium: Medium,
    log: FrameLog,
    rng: BufferedUniform,
    compiled: bool | None = None,
) -> StationMac:
    """Build the MAC of one station.

    `compiled` (the DCF only; decision 1004): True, `CDcfMac` (an error without the compiled
    medium); False, the reference `DcfMac`; None, `CDcfMac` when `medium` is a `CMedium` and
    `netsim._medium` has the DCF.
    """
    cls = MACS[cfg.kind].cls
    if cls is DcfMac:
        if compiled is None:
            compiled = isinstance(medium, CMedium) and dcf_compiled_available()
        if compiled:
            cls = CDcfMac
    return cls(station, cfg, medium, log, rng)
