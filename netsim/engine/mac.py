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
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import simpy

from netsim.engine.events import call_at
from netsim.engine.rng import BufferedUniform
from netsim.engine.trace import ACCESS_FAIL, QUEUE_DROP, FrameLog
from netsim.errors import UsageError

if TYPE_CHECKING:
    from netsim.engine.medium import Medium

MAC_KINDS: tuple[str, ...] = ("aloha", "slotted-aloha", "csma", "csma-ca-154", "espnow")


@dataclass(frozen=True, slots=True)
class MacConfig:
    """MAC choice and timings (defaults: the standards' figures, see the decision note).

    Attributes:
        kind: one of MAC_KINDS.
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

    def __post_init__(self) -> None:
        if self.kind not in MAC_KINDS:
            raise UsageError(f"mac must be one of {', '.join(MAC_KINDS)}; got {self.kind!r}")
        limits = {
            "queue_frames": (1, 1_000_000),
            "sense_delay_us": (0, 1_000_000),
            "csma_backoff_max_us": (1, 100_000_000),
            "min_be": (0, 8),
            "max_be": (0, 8),
            "max_csma_backoffs": (0, 5),
            "unit_backoff_us": (1, 1_000_000),
            "cca_us": (0, 1_000_000),
            "turnaround_us": (0, 1_000_000),
            "difs_us": (0, 1_000_000),
            "slot_time_us": (1, 1_000_000),
            "cw": (0, 1023),
        }
        for name, (lo, hi) in limits.items():
            v = getattr(self, name)
            if not isinstance(v, int) or not lo <= v <= hi:
                raise UsageError(f"{name} must be an integer in {lo}..{hi}, got {v!r}")
        if self.min_be > self.max_be:
            raise UsageError(f"min_be ({self.min_be}) must be <= max_be ({self.max_be})")
        if self.slot_us is not None and not (
            isinstance(self.slot_us, int) and 1 <= self.slot_us <= 100_000_000
        ):
            raise UsageError(f"slot_us must be an integer in 1..100000000, got {self.slot_us!r}")


class StationMac:
    """Base: the queue, and the hand-over to the medium."""

    def __init__(
        self, station: int, cfg: MacConfig, medium: Medium, log: FrameLog, rng: BufferedUniform
    ) -> None:
        self.station = station
        self.cfg = cfg
        self.medium = medium
        self.log = log
        self.rng = rng
        self.queue: deque[tuple[int, bytes]] = deque()
        self.on_air = False
        self.token = 0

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
        call_at(self.medium.env, t_us, fn, self.token)


class AlohaMac(StationMac):
    """Pure ALOHA."""

    def begin(self, now_us: int) -> None:
        """Transmit at once."""
        self.transmit(now_us)


class SlottedAlohaMac(StationMac):
    """Slotted ALOHA on global slots."""

    def __init__(self, *args: Any, slot_us: int, **kw: Any) -> None:
        super().__init__(*args, **kw)
        self.slot_us = slot_us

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

    def _go(self, ev: simpy.Event) -> None:
        self.transmit(int(self.medium.env.now))


class CsmaCa154Mac(StationMac):
    """IEEE 802.15.4 unslotted CSMA-CA."""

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

    def _go(self, ev: simpy.Event) -> None:
        self.transmit(int(self.medium.env.now))


class DcfMac(StationMac):
    """802.11 DCF broadcast (ESP-NOW): DIFS + frozen backoff countdown, no ACK."""

    def begin(self, now_us: int) -> None:
        """Draw the backoff counter and start waiting for an idle medium."""
        self.slots_left = self.rng.integers(self.cfg.cw + 1)
        self._attempt(now_us)

    def _attempt(self, now_us: int) -> None:
        busy_until = int(self.medium.cs_busy_until[self.station])
        if busy_until > now_us:
            self._at(busy_until, self._resume)
            return
        self.count_start = now_us
        self.fire_at = now_us + self.cfg.difs_us + self.slots_left * self.cfg.slot_time_us
        self.medium.set_watch(self.station, True)
        self._at(self.fire_at, self._fire)

    def _resume(self, ev: simpy.Event) -> None:
        if ev._value == self.token:
            self._attempt(int(self.medium.env.now))

    def on_cs_busy(self, now_us: int) -> None:
        """Freeze the countdown: keep the slots not yet counted."""
        if now_us >= self.fire_at:
            return  # our countdown ends now: we transmit too (a collision)
        elapsed = now_us - self.count_start - self.cfg.difs_us
        if elapsed > 0:
            self.slots_left -= min(self.slots_left, elapsed // self.cfg.slot_time_us)
        self.medium.set_watch(self.station, False)
        self._at(int(self.medium.cs_busy_until[self.station]), self._resume)

    def _fire(self, ev: simpy.Event) -> None:
        if ev._value != self.token:
            return
        self.medium.set_watch(self.station, False)
        now = int(self.medium.env.now)
        if self.cfg.sense_delay_us == 0:
            self.transmit(now)
        else:
            self._at(now + self.cfg.sense_delay_us, self._go)

    def _go(self, ev: simpy.Event) -> None:
        self.transmit(int(self.medium.env.now))


def make_mac(
    station: int,
    cfg: MacConfig,
    medium: Medium,
    log: FrameLog,
    rng: BufferedUniform,
) -> StationMac:
    """Build the MAC of one station."""
    if cfg.kind == "aloha":
        return AlohaMac(station, cfg, medium, log, rng)
    if cfg.kind == "slotted-aloha":
        slot = cfg.slot_us or medium.airtime_us(medium.radio.max_payload_bytes)
        return SlottedAlohaMac(station, cfg, medium, log, rng, slot_us=slot)
    if cfg.kind == "csma":
        return CsmaMac(station, cfg, medium, log, rng)
    if cfg.kind == "csma-ca-154":
        return CsmaCa154Mac(station, cfg, medium, log, rng)
    return DcfMac(station, cfg, medium, log, rng)
