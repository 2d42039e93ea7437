"""The radio medium: the one object that decides who hears what, and when.

Stations are rows of the geometry (robots and passive stations such as a sink). A MAC asks
the medium to `start_tx`; the medium then, in ONE step per frame, walks the frame's
receivers (a cached, spatially indexed list) and decides for each whether the frame can still
be decoded, and schedules ONE engine timer at the frame's end that finalises every receiver's
outcome and hands the frame to the receivers' agents. There is no per-delivery event.
A batch sink (`set_batch_sink`) can take a frame for many stations in one call: the
firmware robots' reception is one C call per frame (decision 0842).
(Per-receiver state lives in plain lists: at the 5-20 receivers per frame of a swarm, a
Python loop beats numpy's per-call overhead; see docs/decisions/0205-performance-design.md.)

Per-receiver state (lists over stations): `tx_until` (half-duplex: a transmitting radio
receives nothing), `rx_end` (energy present until), `lock_buf`/`lock_idx`/`lock_end` (the
reception the radio is decoding), `cs_busy_until` (carrier sense). Intervals are half-open
[start, end): a frame that ends at t and one that starts at t do not overlap.

Outcomes, by precedence (the most fundamental cause wins when several apply):
`rx_busy_tx` (4) > `below_sensitivity` (3, the PER draw failed) > `collided` (2, overlapped
another reception at this receiver and was not captured) > `burst_loss` (1, Gilbert-Elliott
bad state) > `delivered` (0).

Capture (optional, `capture_db`; decision 0880): SINR against the SUM of the interference.
Each receiver keeps the signals present on its antenna (end time, power in mW, in arrival
order). When a frame arrives at r, with I = noise + the sum of every other signal present
(summed in arrival order, the newcomer included for the frame in progress):
the reception in progress survives if its power >= capture x I (the newcomer is lost);
otherwise it is lost, and the newcomer takes the radio if its power >= capture x (noise + every
signal present before it), else it is lost too. Interference only grows at arrivals, so
checking there is checking the whole frame. `noise_mw` is the receiver's noise, the
sensitivity less the capture threshold (a lone frame at the sensitivity has SINR = capture);
lone frames are decided by the link's decode probability alone. Without capture any overlap
loses both frames.

`Medium` is the reference, in Python. `CMedium` (below; `Medium(...)` makes it when
`netsim._medium` is built) does the same per-frame work in C, one call per frame start and
one per frame end, with the same results (decision 0990).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import numpy as np
import simpy

from netsim.engine.events import call_at, timers
from netsim.engine.links import LinkProvider, LinkSet
from netsim.engine.loss import GilbertElliott, db_to_ratio
from netsim.engine.radio import RadioProfile
from netsim.engine.rng import LINK_GE, PER, BufferedUniform, Streams
from netsim.engine.trace import (
    BELOW_SENSITIVITY,
    BURST_LOSS,
    COLLIDED,
    DELIVERED,
    OUTCOMES,
    RX_BUSY_TX,
)
from netsim.errors import UsageError

try:  # the compiled medium is optional: without a build the reference medium runs
    from netsim._medium import ffi as _medium_ffi
    from netsim._medium import lib as _medium_lib
except ImportError:  # pragma: no cover - depends on the build
    _medium_ffi = None
    _medium_lib = None

_NEVER = -(2**62)


class FrameSink(Protocol):
    """The receiving side of an agent (see netsim.engine.clock.Agent)."""

    def on_frame(self, frame: bytes, now_us: int, rssi_dbm: float) -> None:
        """Handle a frame decoded at this station."""
        ...


class FrameBatchSink(Protocol):
    """A receiving side that takes a finished frame for many stations in one call."""

    def on_frames(self, frame: bytes, now_us: int, receivers: list[int],
                  outcomes: bytearray) -> None:
        """Handle a frame for every station of `receivers` it serves whose outcome is 0."""
        ...


class ResumeListener(Protocol):
    """A MAC whose backoff resumes the medium batches (netsim.engine.mac.DcfMac)."""

    token: int

    def _attempt(self, now_us: int) -> None:
        """Handle a resume: start counting down, or wait again while the medium is busy."""
        ...


class CarrierListener(Protocol):
    """What the medium calls on a station's MAC (netsim.engine.mac.StationMac)."""

    def on_cs_busy(self, now_us: int) -> None:
        """Handle the carrier turning busy at this station."""
        ...

    def on_tx_end(self, now_us: int) -> None:
        """Handle the end of the station's own transmission."""
        ...


class Medium:
    """Shared radio channel of one simulation.

    Args:
        env: the SimPy environment (integer microseconds).
        n_stations: number of stations (rows of the geometry).
        radio: the radio profile (airtime, MTU).
        links: the link provider (geometry or schedule).
        streams: the run's seeded streams (PER draws, Gilbert-Elliott links).
        gilbert: optional burst-loss chain per directed link.
        capture_db: optional SINR capture threshold in dB (None: no capture).
        noise_dbm: the receiver noise in the SINR's denominator (None: none; needs capture).
        trace_receptions: keep one record per (frame, receiver).
        compiled: True: the compiled medium `CMedium` (an error if `netsim._medium` is not
            built); False: this class, the pure-Python reference; None: compiled when built
            (decision 0990).

    `Medium(...)` makes the implementation `compiled` asks for; both give the same results.
    """

    def __new__(cls, *args: object, compiled: bool | None = None, **kwargs: object) -> Medium:
        """Make the implementation `compiled` asks for (see the class)."""
        if cls is Medium:
            if compiled is None:
                compiled = _medium_lib is not None
            if compiled:
                cls = CMedium
        return super().__new__(cls)

    def __init__(
        self,
        env: simpy.Environment,
        n_stations: int,
        radio: RadioProfile,
        links: LinkProvider,
        streams: Streams,
        gilbert: GilbertElliott | None = None,
        capture_db: float | None = None,
        trace_receptions: bool = True,
        noise_dbm: float | None = None,
        compiled: bool | None = None,
    ) -> None:
        self.env = env
        self.n = n_stations
        self.radio = radio
        self.links = links
        self.streams = streams
        self.gilbert = gilbert
        self.capture_db = capture_db
        # The SINR test as products (power >= ratio x interference): no division, no log.
        self._cap_ratio = None if capture_db is None else db_to_ratio(capture_db)
        self.noise_mw = 0.0 if noise_dbm is None else db_to_ratio(noise_dbm)
        self.trace_receptions = trace_receptions
        n = n_stations
        self.tx_until = [_NEVER] * n
        self.rx_end = [_NEVER] * n
        self.lock_end = [_NEVER] * n
        self.lock_buf: list[bytearray] = [bytearray(1)] * n
        self.lock_idx = [0] * n
        self.lock_mw = [0.0] * n
        # SINR capture only: the signals present at each receiver, [end_us, power_mw] in
        # arrival order (pruned at the next arrival), and which of them is being decoded.
        self.present: list[list[tuple[int, float]]] = [[] for _ in range(n)]
        self.lock_sig: list[tuple[int, float] | None] = [None] * n
        self.cs_busy_until = [_NEVER] * n
        self.sinks: list[FrameSink | None] = [None] * n
        self.macs: list[CarrierListener | None] = [None] * n
        # Stations whose MAC wants to hear about carrier-sense onsets (802.11 backoff freeze).
        self.cs_watch = [False] * n
        self.watchers = 0  # how many entries of cs_watch are True (0: skip the checks)
        self._inflight: dict[int, tuple[int, bytes, list[int], bytearray, list[float]]] = {}
        self._per = streams.generator(PER, 0)
        self._ge_state: dict[tuple[int, int], list] = {}
        self._airtime: dict[int, int] = {}
        self.outcome_counts = [0] * len(OUTCOMES)
        self.delivered_to = [0] * n
        # trace chunks: (frame_id, receivers, outcomes, rssi)
        self._trace: list[tuple[int, list[int], bytearray, list[float]]] = []
        self.frame_rx_count: dict[int, tuple[int, int]] = {}
        self._observe: int | None = None
        self.observed: list[tuple[int, int]] = []
        # Stations whose frames go to a batch sink (one call per frame), not to sinks[r].
        self.batch: FrameBatchSink | None = None
        self.batched = [False] * n
        self._all_batched = False  # every station with a sink is batched: no per-rx calls
        self._timer = timers(env).at
        # The MACs' resume timers opened in the current step (start_tx's carrier-sense loop or
        # a batch of resumes), by time; None outside those steps (decision 0954).
        self._resumes: dict[int, list[tuple[ResumeListener, int]]] | None = None

    def set_batch_sink(self, batch: FrameBatchSink, stations: list[int]) -> None:
        """Hand the frames of `stations` to `batch.on_frames`, one call per finished frame.

        Those stations' `sinks[r].on_frame` are no longer called: the batch does their whole
        reception. Stations not listed keep their per-receiver `on_frame`. The batch is called
        after them, with every receiver and outcome of the frame; the receivers' states are
        independent of each other, so the order between the two does not matter
        (decision 0842).
        """
        if self.batch is not None:
            raise UsageError("set_batch_sink: the medium already has a batch sink")
        for r in stations:
            if not 0 <= r < self.n:
                raise UsageError(f"set_batch_sink: station {r} is not in 0..{self.n - 1}")
        for r in stations:
            self.batched[r] = True
        self.batch = batch
        self._all_batched = all(self.batched[r] or self.sinks[r] is None for r in range(self.n))

    def observe(self, station: int) -> None:
        """Record (frame_id, outcome) in `observed` for every frame reaching `station`."""
        self._observe = station

    # ---- scheduling helper -----------------------------------------------------------------
    def call_at(self, t_us: int, fn: Callable[[simpy.Event], None], value: object = None) -> None:
        """Run `fn(event)` at absolute time `t_us` (one engine timer; `event._value` = value)."""
        call_at(self.env, t_us, fn, value)

    def airtime_us(self, n_bytes: int) -> int:
        """Airtime of a frame of `n_bytes` on this radio (cached)."""
        a = self._airtime.get(n_bytes)
        if a is None:
            a = self.radio.airtime_us(n_bytes)
            self._airtime[n_bytes] = a
        return a

    def set_watch(self, station: int, on: bool) -> None:
        """Ask for (or stop) `on_cs_busy` calls to the station's MAC at carrier-sense onsets."""
        if self.cs_watch[station] != on:
            self.cs_watch[station] = on
            self.watchers += 1 if on else -1

    def busy(self, station: int, now_us: int) -> bool:
        """Tell whether `station` senses a transmission on the air (carrier sense)."""
        return self.cs_busy_until[station] > now_us

    # ---- transmission ----------------------------------------------------------------------
    def start_tx(self, sender: int, frame_id: int, payload: bytes) -> int:
        """Put a frame on the air now; returns its end time. The MAC gets `on_tx_end`."""
        now = int(self.env._now)
        end = now + self.airtime_us(len(payload))
        lock_end = self.lock_end
        # Half-duplex: whatever the sender was decoding is lost.
        if lock_end[sender] > now:
            buf = self.lock_buf[sender]
            i = self.lock_idx[sender]
            if buf[i] < RX_BUSY_TX:
                buf[i] = RX_BUSY_TX
            lock_end[sender] = _NEVER
        self.tx_until[sender] = end
        ls = self.links.links(sender, now)
        rxl = ls.rx_list
        k = len(rxl)
        out = bytearray(k)
        rssi = ls.rssi_list
        if k:
            if ls.p_ok_list is not None:
                u = self._per.random(k).tolist()
                for i, p in enumerate(ls.p_ok_list):
                    if u[i] >= p:
                        out[i] = BELOW_SENSITIVITY
            if self.gilbert is not None:
                self._burst(sender, rxl, out)
            if self._cap_ratio is None:
                self._place(now, end, rxl, out)
            else:
                self._place_sinr(now, end, rxl, ls.power_mw_list(), out)
        self._inflight[frame_id] = (sender, payload, rxl, out, rssi)
        cs_busy = self.cs_busy_until
        if self.watchers:
            watch = self.cs_watch
            # The MACs frozen here schedule their resumes only in this loop: those of one time
            # share one timer (`defer_resume`), closed before the end-of-frame timer below.
            self._resumes = {}
            try:
                for c in ls.cs_list:
                    if cs_busy[c] < end:
                        cs_busy[c] = end
                    if watch[c]:
                        mac = self.macs[c]
                        if mac is not None:
                            mac.on_cs_busy(now)
            finally:
                self._resumes = None
        else:
            for c in ls.cs_list:
                if cs_busy[c] < end:
                    cs_busy[c] = end
        call_at(self.env, end, self._end, frame_id)
        return end

    def defer_resume(self, mac: ResumeListener, t_us: int) -> None:
        """Call `mac._attempt(t_us)` at `t_us` unless the MAC schedules another timer first.

        Bumps `mac.token` as the MAC's own timers do. Within one step (start_tx's carrier-sense
        loop, or a batch of resumes being run) the resumes of one time share ONE timer that runs
        them in the order they were asked for: as separate timers they would have been
        scheduled back to back, with no other timer of that time between them (the MAC closes a
        batch when it schedules another timer at its time: `close_resumes_at`), so they would
        have run back to back in that order too, and a run stays bit-identical (decision 0954).
        Outside those steps a resume gets a timer of its own.
        """
        mac.token += 1
        open_ = self._resumes
        if open_ is None:
            self._timer(t_us, self._run_resumes, [(mac, mac.token)])
            return
        batch = open_.get(t_us)
        if batch is None:
            batch = []
            open_[t_us] = batch
            self._timer(t_us, self._run_resumes, batch)
        batch.append((mac, mac.token))

    def close_resumes_at(self, t_us: int) -> None:
        """Close the open batch of resumes at `t_us` (a MAC schedules another timer then)."""
        open_ = self._resumes
        if open_ and t_us in open_:
            del open_[t_us]

    def _run_resumes(self, ev: simpy.Event) -> None:
        batch: list[tuple[ResumeListener, int]] = ev._value
        now = int(self.env._now)
        self._resumes = {}
        try:
            for mac, token in batch:
                if mac.token == token:  # no other timer of this MAC since (a stale resume)
                    mac._attempt(now)
        finally:
            self._resumes = None

    def _place(self, now: int, end: int, rxl: list[int], out: bytearray) -> None:
        """Place a frame at its receivers without capture: any overlap loses both."""
        tx_until = self.tx_until
        rx_end = self.rx_end
        lock_end = self.lock_end
        lock_buf = self.lock_buf
        lock_idx = self.lock_idx
        for i, r in enumerate(rxl):
            if tx_until[r] > now:
                out[i] = RX_BUSY_TX
            elif rx_end[r] > now:
                # Energy already present at r: the receptions overlap.
                if lock_end[r] > now:
                    ob = lock_buf[r]
                    oi = lock_idx[r]
                    if ob[oi] < COLLIDED:
                        ob[oi] = COLLIDED
                    lock_end[r] = _NEVER
                if out[i] < COLLIDED:
                    out[i] = COLLIDED
            else:
                # Nothing on r's antenna (rx_end <= now < end): the radio takes the frame.
                lock_end[r] = end
                lock_buf[r] = out
                lock_idx[r] = i
                rx_end[r] = end
                continue
            if rx_end[r] < end:
                rx_end[r] = end

    def _place_sinr(self, now: int, end: int, rxl: list[int], power_mw: list[float],
                    out: bytearray) -> None:
        """Place a frame at its receivers with SINR capture against the summed interference."""
        tx_until = self.tx_until
        rx_end = self.rx_end
        lock_end = self.lock_end
        lock_mw = self.lock_mw
        lock_sig = self.lock_sig
        present = self.present
        ratio = self._cap_ratio
        assert ratio is not None
        noise = self.noise_mw
        for i, r in enumerate(rxl):
            p = power_mw[i]
            sig = (end, p)
            if rx_end[r] > now:
                pres = [e for e in present[r] if e[0] > now]
            else:
                pres = []
            if tx_until[r] > now:
                out[i] = RX_BUSY_TX
            elif pres:
                # Energy already present at r: the receptions overlap.
                survives = False
                if lock_end[r] > now:
                    locked = lock_sig[r]
                    interference = noise
                    for e in pres:
                        if e is not locked:
                            interference += e[1]
                    # The reception in progress against noise + the others + the newcomer.
                    survives = lock_mw[r] >= ratio * (interference + p)
                    if not survives:
                        self._lose_lock(r)
                captured = False
                if not survives:
                    interference = noise
                    for e in pres:
                        interference += e[1]
                    captured = p >= ratio * interference
                if captured:
                    # The new frame's SINR over everything present: it takes the radio.
                    self._lock(r, out, i, sig)
                elif out[i] < COLLIDED:
                    out[i] = COLLIDED
            else:
                # Nothing on the antenna (the common case, inlined): the radio takes the frame.
                lock_end[r] = end
                self.lock_buf[r] = out
                self.lock_idx[r] = i
                lock_mw[r] = p
                lock_sig[r] = sig
            pres.append(sig)
            present[r] = pres
            if rx_end[r] < end:
                rx_end[r] = end

    def _lock(self, r: int, out: bytearray, i: int, sig: tuple[int, float]) -> None:
        """Make receiver r decode entry i of `out`, the signal `sig` (end_us, power_mw)."""
        self.lock_end[r] = sig[0]
        self.lock_buf[r] = out
        self.lock_idx[r] = i
        self.lock_mw[r] = sig[1]
        self.lock_sig[r] = sig

    def _lose_lock(self, r: int) -> None:
        """Mark the reception receiver r is decoding as collided (SINR under the threshold)."""
        ob = self.lock_buf[r]
        oi = self.lock_idx[r]
        if ob[oi] < COLLIDED:
            ob[oi] = COLLIDED
        self.lock_end[r] = _NEVER
        self.lock_sig[r] = None

    def _burst(self, sender: int, rx_list: list[int], out: bytearray) -> None:
        g = self.gilbert
        assert g is not None
        for i, r in enumerate(rx_list):
            st = self._ge_state.get((sender, r))
            if st is None:
                st = [False, BufferedUniform(self.streams.generator(LINK_GE, sender, r))]
                self._ge_state[(sender, r)] = st
            u = st[1].next()
            # Transition first, then emit: the stationary loss rate is p / (p + r).
            st[0] = (u >= g.r) if st[0] else (u < g.p)
            if st[0] and out[i] < BURST_LOSS:
                out[i] = BURST_LOSS

    def _end(self, ev: simpy.Event) -> None:
        frame_id = ev._value
        sender, payload, rxl, out, rssi = self._inflight.pop(frame_id)
        now = int(self.env._now)
        counts = self.outcome_counts
        delivered_to = self.delivered_to
        sinks = self.sinks
        n_ok = out.count(DELIVERED)
        counts[DELIVERED] += n_ok
        if self.batch is not None:
            self._end_batched(payload, now, rxl, out, rssi, n_ok)
        elif n_ok == len(rxl):
            for r, p in zip(rxl, rssi, strict=True):
                delivered_to[r] += 1
                s = sinks[r]
                if s is not None:
                    s.on_frame(payload, now, p)
        else:
            for code in range(1, len(counts)):
                counts[code] += out.count(code)
            for r, o, p in zip(rxl, out, rssi, strict=True):
                if o == DELIVERED:
                    delivered_to[r] += 1
                    s = sinks[r]
                    if s is not None:
                        s.on_frame(payload, now, p)
        self._close(frame_id, sender, rxl, out, rssi, n_ok, now)

    def _close(self, frame_id: int, sender: int, rxl: list[int], out: bytearray,
               rssi: list[float], n_ok: int, now: int) -> None:
        """Finish a frame after its hand-over: the records, then the sender's MAC."""
        self.frame_rx_count[frame_id] = (len(rxl), n_ok)
        if self.trace_receptions and rxl:
            self._trace.append((frame_id, rxl, out, rssi))
        if self._observe is not None and self._observe in rxl:
            self.observed.append((frame_id, out[rxl.index(self._observe)]))
        mac = self.macs[sender]
        if mac is not None:
            mac.on_tx_end(now)

    def _end_batched(self, payload: bytes, now: int, rxl: list[int], out: bytearray,
                     rssi: list[float], n_ok: int) -> None:
        """Hand a finished frame over when a batch sink serves stations (`_end`'s counts)."""
        counts = self.outcome_counts
        delivered_to = self.delivered_to
        if n_ok == len(rxl):
            for r in rxl:
                delivered_to[r] += 1
        else:
            for code in range(1, len(counts)):
                counts[code] += out.count(code)
            for r, o in zip(rxl, out, strict=True):
                if o == DELIVERED:
                    delivered_to[r] += 1
        if not n_ok:
            return
        if not self._all_batched:
            sinks = self.sinks
            batched = self.batched
            for r, o, p in zip(rxl, out, rssi, strict=True):
                if o == DELIVERED and not batched[r]:
                    s = sinks[r]
                    if s is not None:
                        s.on_frame(payload, now, p)
        self.batch.on_frames(payload, now, rxl, out)  # type: ignore[union-attr]

    def reception_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """All traced receptions so far: (frame_id, receiver, outcome code, rssi_dbm)."""
        if not self._trace:
            e = np.zeros(0, dtype=np.int64)
            return e, e.copy(), np.zeros(0, dtype=np.int8), np.zeros(0)
        fid = np.concatenate([np.full(len(t[1]), t[0], dtype=np.int64) for t in self._trace])
        return (
            fid,
            np.concatenate([np.asarray(t[1], dtype=np.int64) for t in self._trace]),
            np.concatenate([np.frombuffer(bytes(t[2]), dtype=np.int8) for t in self._trace]),
            np.concatenate([np.asarray(t[3], dtype=np.float64) for t in self._trace]),
        )


class CMedium(Medium):
    """The medium with its per-frame work in C (`netsim._medium`, decision 0990).

    One C call per frame start (`nc_medium_start_tx`: half-duplex, the PER outcomes from the
    same uniforms `Medium` draws, placement and collisions, the carrier-sense update, and
    which watched stations sensed the onset) and one per frame end (`nc_medium_end`: the
    outcome counts and deliveries). The callbacks stay here, in the reference's order: the
    MACs' `on_cs_busy` in carrier-sense order, then at the end the receivers' agents, the
    batch sink, the records and the sender's `on_tx_end`. Gilbert-Elliott draws stay in
    Python (into the frame's outcomes before the C call). SINR capture is compiled too: each
    receiver's signals present live in a C pool of n_stations + 1 entries (room for one frame
    on air per station, which the MACs guarantee; a RuntimeError if a driver overlaps more).

    With the compiled DCF (`netsim.engine.mac.CDcfMac`, decision 1004) the carrier-sense
    onsets of a frame start go to it in one call (`CompiledDcf.freeze`) instead of one
    `on_cs_busy` per watching station.

    The per-station state is C memory this object owns: `tx_until`, `rx_end`, `lock_end`,
    `cs_busy_until` and `cs_watch` read as sequences of ints (cffi arrays), `delivered_to` is
    an int64 numpy array and `outcome_counts` the C struct's counts (read with `list(...)`).
    The deliveries of a frame are counted before its receivers' `on_frame` run (the
    reference interleaves the two; no agent reads the count while it handles a frame).
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        """Take `Medium`'s arguments, then make the C state."""
        super().__init__(*args, **kwargs)
        if _medium_lib is None or _medium_ffi is None:
            raise UsageError("Medium(compiled=True): the compiled medium netsim._medium is not "
                             "built; run `pip install -e .` (scripts/setup.sh) or pass "
                             "compiled=False")
        ffi, lib = _medium_ffi, _medium_lib
        self._ffi, self._lib = ffi, lib
        n = self.n
        size = max(n, 1)
        self._m = ffi.new("nc_medium_t *")
        # One int64 block of 5 rows (nc_medium_init): the four time rows read as cffi arrays
        # (their items are Python ints, as the reference's lists give), the deliveries as numpy.
        self._rows = np.zeros(5 * size, dtype=np.int64)
        self._lock_out = ffi.new("uint8_t *[]", size)
        self.cs_watch = ffi.new("uint8_t[]", size)
        rc = lib.nc_medium_init(self._m, n, _NEVER, ffi.from_buffer("int64_t[]", self._rows),
                                self._lock_out, self.cs_watch)
        if rc != 0:
            raise UsageError(f"Medium: the compiled medium refused n_stations = {n}")
        (self.tx_until, self.rx_end, self.lock_end,
         self.cs_busy_until) = [ffi.from_buffer("int64_t[]", self._rows[j * n:(j + 1) * n])
                                for j in range(4)]
        self.delivered_to = self._rows[4 * n:5 * n]  # type: ignore[assignment]
        self.outcome_counts = self._m.counts
        # Python state the compiled medium does not use.
        del self.lock_buf, self.lock_idx, self.lock_mw, self.present, self.lock_sig
        if self._cap_ratio is not None:
            # The signals present at each receiver: n + 1 entries each (untouched pages of
            # numpy's zeroed memory cost nothing).
            cap = n + 1
            self._present_cap = cap
            self._pres = (np.zeros(size, dtype=np.int32), np.zeros(size * cap, dtype=np.int64),
                          np.zeros(size * cap), ffi.new("uint8_t *[]", size * cap),
                          np.zeros(size))
            n_pres, p_end, p_mw, p_out, l_mw = self._pres
            sinr = ffi.new("nc_sinr_t *", {
                "cap": cap, "n_present": ffi.from_buffer("int32_t[]", n_pres),
                "pres_end": ffi.from_buffer("int64_t[]", p_end),
                "pres_mw": ffi.from_buffer("double[]", p_mw), "pres_out": p_out,
                "lock_mw": ffi.from_buffer("double[]", l_mw), "ratio": self._cap_ratio,
                "noise_mw": self.noise_mw})
            rc = lib.nc_medium_capture(self._m, sinr)
            if rc != 0:
                raise UsageError(f"Medium: the compiled medium refused capture at n = {n}")
        self._watched = ffi.new("int32_t[]", size)
        self._null = ffi.NULL
        # The compiled DCF of this medium's stations (netsim.engine.mac.CompiledDcf), set by
        # the first CDcfMac made on it; it then owns the watch flags (`watchers` stays 0).
        self.dcf: Any = None
        # frame id -> (sender, payload, receivers, outcomes, rssi, outcomes' C view, rx's)
        self._cinflight: dict[int, tuple] = {}

    def _c_links(self, ls: LinkSet) -> tuple:
        """Return the C views of a link set (made once per set, cached with it)."""
        ffi = self._ffi
        c = ls._c
        # A set cached by a medium without capture has no powers: made again with them.
        if c is None or (self._cap_ratio is not None and c[5] == ffi.NULL):
            rx = np.ascontiguousarray(ls.rx, dtype=np.int64)
            cs = np.ascontiguousarray(ls.cs, dtype=np.int64)
            p_ok = ffi.NULL if ls.p_ok is None else ffi.from_buffer(
                "double[]", np.ascontiguousarray(ls.p_ok, dtype=np.float64))
            # Capture's powers: the reference's list, as doubles (the same values).
            power = ffi.NULL if self._cap_ratio is None else ffi.from_buffer(
                "double[]", np.array(ls.power_mw_list(), dtype=np.float64))
            c = (ffi.from_buffer("int64_t[]", rx), p_ok, ffi.from_buffer("int64_t[]", cs),
                 len(rx), len(cs), power)
            ls._c = c
        return c

    def start_tx(self, sender: int, frame_id: int, payload: bytes) -> int:
        """Put a frame on the air now; returns its end time. The MAC gets `on_tx_end`."""
        now = int(self.env._now)
        end = now + self.airtime_us(len(payload))
        ls = self.links.links(sender, now)
        rx_c, p_ok_c, cs_c, k, n_cs, power_c = self._c_links(ls)
        out = bytearray(k)
        u_c = self._null
        if k:
            # The reference's draws: the same stream, count and order (Gilbert-Elliott after).
            if p_ok_c != self._null:
                u_c = self._ffi.from_buffer("double[]", self._per.random(k))
            if self.gilbert is not None:
                self._burst(sender, ls.rx_list, out)
        out_c = self._ffi.from_buffer("uint8_t[]", out)
        self._cinflight[frame_id] = (sender, payload, ls.rx_list, out, ls.rssi_list, out_c, rx_c)
        dcf = self.dcf
        if dcf is None and self.watchers:
            # As the reference: resumes of one time asked for in this step share one timer.
            self._resumes = {}
            try:
                w = self._lib.nc_medium_start_tx(self._m, sender, now, end, k, rx_c, p_ok_c, u_c,
                                                 power_c, out_c, n_cs, cs_c, self._watched)
                if w < 0:
                    self._pool_full()
                if w:
                    macs = self.macs
                    watched = self._watched
                    for j in range(w):
                        mac = macs[watched[j]]
                        if mac is not None:
                            mac.on_cs_busy(now)
            finally:
                self._resumes = None
        else:
            w = self._lib.nc_medium_start_tx(self._m, sender, now, end, k, rx_c, p_ok_c, u_c,
                                             power_c, out_c, n_cs, cs_c, self._watched)
            if w < 0:
                self._pool_full()
            if w and dcf is not None:
                # The compiled DCF (decision 1004) owns the watch flags: its onsets, one call.
                dcf.freeze(now, w)
        call_at(self.env, end, self._end, frame_id)
        return end

    def _pool_full(self) -> None:
        raise RuntimeError(f"compiled medium: more than {self._present_cap} signals present at "
                           "one receiver (several frames of one station on air at once); the "
                           "run cannot go on: use Medium(..., compiled=False)")

    def _end(self, ev: simpy.Event) -> None:
        frame_id = ev._value
        sender, payload, rxl, out, rssi, out_c, rx_c = self._cinflight.pop(frame_id)
        now = int(self.env._now)
        k = len(rxl)
        n_ok = self._lib.nc_medium_end(self._m, k, rx_c, out_c)
        if n_ok:
            batch = self.batch
            if batch is None or not self._all_batched:
                sinks = self.sinks
                batched = self.batched
                if n_ok == k and batch is None:
                    for r, p in zip(rxl, rssi, strict=True):
                        s = sinks[r]
                        if s is not None:
                            s.on_frame(payload, now, p)
                else:
                    for r, o, p in zip(rxl, out, rssi, strict=True):
                        if o == DELIVERED and not batched[r]:
                            s = sinks[r]
                            if s is not None:
                                s.on_frame(payload, now, p)
            if batch is not None:
                batch.on_frames(payload, now, rxl, out)
        self._close(frame_id, sender, rxl, out, rssi, n_ok, now)
