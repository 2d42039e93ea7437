"""Authenticated frames (header flag AUTH): sealing, checking, replay state (docs/auth.md).

An authenticated frame is a plain frame with flag AUTH set in header byte 0 and a 14-byte
trailer between the last record and the CRC:

    header (AUTH set) | records | counter (u48 LE) | tag (8 B) | CRC-16

tag = the first `auth.tag_bytes` bytes of HMAC-SHA-256(swarm key, every byte before the tag).
The counter is per sender and strictly increasing; its high `counter_epoch_bits` are a boot
epoch the caller reads from non-volatile storage, its low bits count frames in that boot.

Sans-IO: keys, rosters, epochs and the replay state come in as arguments or objects the caller
owns; nothing here reads a clock, a file or a random source. Checks run in this order, after
the plain decoder's own first checks (oversize, short, crc, bad_version), so that both stacks
name the same reason: flags (no AUTH -> unauthenticated, any other bit -> bad_flags), short
(shorter than `auth.min_frame_bytes`), range (sender 65535), unknown_sender, bad_tag, replay,
then the records (and a DIGEST section) exactly as the plain decoder checks them.

Sender ids are u16 (wire v2). The roster and the replay table are sized by the configured
roster, never by the id space: a table indexed by id would be 65535 entries.
"""

from __future__ import annotations

import hashlib
import hmac
from collections.abc import Container, Iterable
from dataclasses import dataclass

import numpy as np
from netsim_protocol._generated import (
    AUTH_COUNTER_BYTES,
    AUTH_COUNTER_EPOCH_BITS,
    AUTH_COUNTER_FRAME_BITS,
    AUTH_FLAG,
    AUTH_KEY_BYTES,
    AUTH_MAX_ROSTER,
    AUTH_MIN_FRAME_BYTES,
    AUTH_TAG_BYTES,
    AUTH_TRAILER_BYTES,
    CRC_BYTES,
    DIGEST_FLAG,
    ERROR_CODES,
    LIMITS_BUDGET_MIN_BYTES,
    LIMITS_MAX_FRAME_BYTES,
    PACKET_OVERHEAD_BYTES,
    SENDER_ID_MAX,
    SENDER_ID_RESERVED,
)
from netsim_protocol.codec import check_envelope
from netsim_protocol.crc import crc16
from netsim_protocol.errors import LocalProtocolError, RemoteProtocolError

COUNTER_MAX = (1 << (8 * AUTH_COUNTER_BYTES)) - 1
EPOCH_MAX = (1 << AUTH_COUNTER_EPOCH_BITS) - 1
FRAME_MAX = (1 << AUTH_COUNTER_FRAME_BITS) - 1
# The persistent replay form: per roster id, ascending, u16 id then u48 next counter (LE).
REPLAY_ENTRY_BYTES = 2 + AUTH_COUNTER_BYTES
# The documented test key of the vectors (docs/auth.md): bytes 0x00..0x0f. Never deploy it.
TEST_KEY = bytes(range(AUTH_KEY_BYTES))
assert AUTH_TRAILER_BYTES == AUTH_COUNTER_BYTES + AUTH_TAG_BYTES
assert AUTH_MIN_FRAME_BYTES == PACKET_OVERHEAD_BYTES + AUTH_TRAILER_BYTES
assert AUTH_COUNTER_EPOCH_BITS + AUTH_COUNTER_FRAME_BITS == 8 * AUTH_COUNTER_BYTES


def _reject(reason: str, detail: str) -> RemoteProtocolError:
    return RemoteProtocolError(reason, detail)


@dataclass(frozen=True, slots=True)
class AuthConfig:
    """The swarm's shared authentication parameters.

    Attributes:
        key: the swarm key, exactly `auth.key_bytes` (16) bytes.
        roster: the robot ids allowed to send, each 0..65534, no duplicates, at most
            auth.max_roster of them (stored sorted).
    """

    key: bytes
    roster: tuple[int, ...]

    def __post_init__(self) -> None:
        if type(self.key) is not bytes or len(self.key) != AUTH_KEY_BYTES:
            raise LocalProtocolError(
                f"AuthConfig.key must be {AUTH_KEY_BYTES} bytes, got {self.key!r}")
        roster = _check_roster("AuthConfig.roster", self.roster)
        object.__setattr__(self, "roster", roster)

    def roster_set(self) -> frozenset[int]:
        """Return the roster as a set, the form `open_frame` looks senders up in."""
        return frozenset(self.roster)


def _check_roster(owner: str, ids: Iterable[int]) -> tuple[int, ...]:
    """Return `ids` sorted after checking each is a robot id and none repeats."""
    if isinstance(ids, (str, bytes)) or not isinstance(ids, Iterable):
        raise LocalProtocolError(f"{owner} must be a sequence of robot ids, got {ids!r}")
    roster = tuple(ids)
    for r in roster:
        if type(r) is not int or not 0 <= r <= SENDER_ID_MAX:
            raise LocalProtocolError(
                f"{owner} entries must be ints in 0..{SENDER_ID_MAX}, got {r!r}")
    if len(set(roster)) != len(roster):
        raise LocalProtocolError(f"{owner} has duplicates: {roster!r}")
    if len(roster) > AUTH_MAX_ROSTER:
        raise LocalProtocolError(f"{owner} holds {len(roster)} ids > {AUTH_MAX_ROSTER}")
    return tuple(sorted(roster))


def make_counter(epoch: int, frame: int) -> int:
    """Return the 48-bit counter for boot `epoch` (0..2^24-1) and `frame` (0..2^24-1)."""
    if type(epoch) is not int or not 0 <= epoch <= EPOCH_MAX:
        raise LocalProtocolError(f"epoch must be an int in 0..{EPOCH_MAX}, got {epoch!r}")
    if type(frame) is not int or not 0 <= frame <= FRAME_MAX:
        raise LocalProtocolError(f"frame must be an int in 0..{FRAME_MAX}, got {frame!r}")
    return epoch << AUTH_COUNTER_FRAME_BITS | frame


def split_counter(counter: int) -> tuple[int, int]:
    """Return (epoch, frame) of a 48-bit counter."""
    return counter >> AUTH_COUNTER_FRAME_BITS, counter & FRAME_MAX


def compute_tag(key: bytes, data: bytes) -> bytes:
    """Return the truncated tag: the first `auth.tag_bytes` of HMAC-SHA-256(key, data)."""
    return hmac.new(key, data, hashlib.sha256).digest()[:AUTH_TAG_BYTES]


def seal_frame(plain: bytes, key: bytes, counter: int) -> bytes:
    """Turn a plain frame (as `encode_packet` writes it) into an authenticated one.

    Args:
        plain: a whole plain frame, CRC included (the CRC is recomputed, not checked).
        key: the swarm key.
        counter: this frame's 48-bit counter, 0..2^48-1.

    Returns:
        header with AUTH set | records | counter | tag | CRC; `auth.trailer_bytes` longer.

    Raises:
        LocalProtocolError: a frame that is too short, has a flag other than DIGEST, would exceed
            `limits.max_frame_bytes`, or a counter outside 0..2^48-1.
    """
    if not isinstance(plain, (bytes, bytearray)) or len(plain) < PACKET_OVERHEAD_BYTES:
        raise LocalProtocolError(f"plain must be a frame of >= {PACKET_OVERHEAD_BYTES} bytes")
    if plain[0] & 0x0F & ~DIGEST_FLAG:
        raise LocalProtocolError(
            f"plain frame has flags 0x{plain[0] & 0x0F:X}, expected 0 or DIGEST")
    if type(counter) is not int or not 0 <= counter <= COUNTER_MAX:
        raise LocalProtocolError(f"counter must be an int in 0..{COUNTER_MAX}, got {counter!r}")
    n = len(plain) + AUTH_TRAILER_BYTES
    if n > LIMITS_MAX_FRAME_BYTES:
        raise LocalProtocolError(
            f"sealed frame would be {n} bytes > limits.max_frame_bytes {LIMITS_MAX_FRAME_BYTES}")
    signed = (bytes((plain[0] | AUTH_FLAG,)) + bytes(plain[1:-CRC_BYTES])
              + counter.to_bytes(AUTH_COUNTER_BYTES, "little"))
    body = signed + compute_tag(key, signed)
    return body + crc16(body).to_bytes(CRC_BYTES, "little")


class ReplayState:
    """The highest counter accepted from each roster sender (the receiver's replay window).

    The window is "strictly above the last accepted counter": a frame travels one hop and is
    never relayed, so frames from one sender arrive in the order they were sent, and a lost
    frame only skips counter values. There is one entry per roster id (the table is sized by
    the roster, not by the 65535 possible ids). The state is exported as one 8-byte entry per
    roster id in ascending id order: u16 id, then u48 (last counter accepted from it) + 1, both
    little-endian, 0 = nothing accepted yet; the C twin (`ns_auth_replay_t`) exports the same
    bytes, so a port can persist and restore it. Carrying the ids lets a restore refuse a
    state saved under another roster instead of silently shifting every sender's counter.

    Args:
        roster: the roster ids this state tracks (any order, no duplicates).
    """

    __slots__ = ("_ids", "_slot", "_next")

    def __init__(self, roster: Iterable[int] = ()) -> None:
        self._ids = _check_roster("ReplayState roster", roster)
        self._slot = {r: i for i, r in enumerate(self._ids)}
        self._next = [0] * len(self._ids)  # the smallest counter still acceptable, per slot

    @property
    def roster(self) -> tuple[int, ...]:
        """The ids this state tracks, ascending."""
        return self._ids

    def acceptable(self, sender: int, counter: int) -> bool:
        """Return True if `counter` from `sender` is above everything accepted from it.

        A sender outside the roster is never acceptable (`open_frame` refuses it earlier as
        unknown_sender).
        """
        slot = self._slot.get(sender)
        return slot is not None and counter >= self._next[slot]

    def accept(self, sender: int, counter: int) -> None:
        """Record that `counter` from `sender` was accepted (call only after the merge)."""
        slot = self._slot.get(sender) if type(sender) is int else None
        if slot is None:
            raise LocalProtocolError(f"sender must be a roster id, got {sender!r}")
        if type(counter) is not int or not 0 <= counter <= COUNTER_MAX:
            raise LocalProtocolError(f"counter must be in 0..{COUNTER_MAX}, got {counter!r}")
        # A counter of 2^48-1 leaves next = 2^48, which no counter reaches: the sender is done.
        self._next[slot] = max(self._next[slot], counter + 1)

    def last(self, sender: int) -> int | None:
        """Return the last counter accepted from `sender`, or None (also for a non-member)."""
        slot = self._slot.get(sender)
        nxt = self._next[slot] if slot is not None else 0
        return nxt - 1 if nxt else None

    def export_bytes(self) -> bytes:
        """Return the persistent form (8 bytes per roster id, see the class docstring)."""
        width = AUTH_COUNTER_BYTES
        # next can be 2^48 after the last counter; stored saturated (it still rejects all).
        return b"".join(r.to_bytes(2, "little") + min(v, COUNTER_MAX).to_bytes(width, "little")
                        for r, v in zip(self._ids, self._next, strict=True))

    @classmethod
    def import_bytes(cls, data: bytes, roster: Iterable[int] | None = None) -> ReplayState:
        """Restore a state from `export_bytes` output.

        Args:
            data: the persistent form.
            roster: when given, the ids `data` must hold (a state saved under another roster
                is refused); None takes the roster from `data`.

        Raises:
            LocalProtocolError: `data` is not whole 8-byte entries with strictly ascending
                ids 0..65534, or its ids are not `roster`.
        """
        width = AUTH_COUNTER_BYTES
        if not isinstance(data, (bytes, bytearray)) or len(data) % REPLAY_ENTRY_BYTES:
            raise LocalProtocolError(
                f"replay state must be a multiple of {REPLAY_ENTRY_BYTES} bytes")
        ids = [int.from_bytes(data[i:i + 2], "little")
               for i in range(0, len(data), REPLAY_ENTRY_BYTES)]
        ascending = all(a < b for a, b in zip(ids, ids[1:], strict=False))
        if not ascending or (ids and ids[-1] > SENDER_ID_MAX):
            raise LocalProtocolError("replay state ids must be strictly ascending robot ids")
        if roster is not None and tuple(ids) != _check_roster("roster", roster):
            raise LocalProtocolError("replay state was saved under another roster")
        state = cls(ids)
        state._next = [int.from_bytes(data[i + 2:i + 2 + width], "little")
                       for i in range(0, len(data), REPLAY_ENTRY_BYTES)]
        return state


@dataclass(frozen=True, slots=True)
class Opened:
    """An authenticated frame that passed every auth check.

    Attributes:
        plain: the equivalent plain frame (flags 0, no trailer, fresh CRC) for the node.
        sender: the sender id.
        counter: the frame's counter; accept it into the replay state after the merge.
    """

    plain: bytes
    sender: int
    counter: int


def open_frame(frame: bytes, key: bytes, roster: Container[int],
               replay: ReplayState) -> Opened:
    """Check an authenticated frame's envelope and return its plain equivalent.

    The records themselves are checked when the node decodes `Opened.plain` (the plain
    decoder's checks, same reasons). The replay state is not changed here.

    Args:
        frame: the received bytes.
        key: the swarm key.
        roster: the roster ids (`AuthConfig.roster_set()`; any container of ints).
        replay: the receiver's replay state.

    Raises:
        RemoteProtocolError: oversize, short, crc, bad_version, unauthenticated, bad_flags,
            range, unknown_sender, bad_tag or replay.
    """
    frame = check_envelope(frame)
    n = len(frame)
    end = n - CRC_BYTES
    control = frame[0]
    flags = control & 0x0F
    if flags == 0:
        raise _reject("unauthenticated", "flag AUTH is not set")
    if flags & ~(AUTH_FLAG | DIGEST_FLAG):
        raise _reject("bad_flags", f"flags 0x{flags:X}")
    if n < AUTH_MIN_FRAME_BYTES:
        raise _reject("short", f"{n} bytes < {AUTH_MIN_FRAME_BYTES} (header + trailer + CRC)")
    sender = frame[1] | frame[2] << 8
    if sender == SENDER_ID_RESERVED:
        raise _reject("range", f"sender_id {SENDER_ID_RESERVED} is reserved")
    if sender not in roster:
        raise _reject("unknown_sender", f"sender {sender} is not in the roster")
    tag_at = end - AUTH_TAG_BYTES
    if not hmac.compare_digest(compute_tag(key, frame[:tag_at]), frame[tag_at:end]):
        raise _reject("bad_tag", "tag does not match the swarm key")
    counter_at = tag_at - AUTH_COUNTER_BYTES
    counter = int.from_bytes(frame[counter_at:tag_at], "little")
    if not replay.acceptable(sender, counter):
        raise _reject("replay", f"counter {counter} <= last accepted {replay.last(sender)}")
    # The plain equivalent keeps every flag but AUTH (a DIGEST section stays in place).
    body = bytes((control & ~AUTH_FLAG & 0xFF,)) + frame[1:counter_at]
    return Opened(body + crc16(body).to_bytes(CRC_BYTES, "little"), sender, counter)


class SenderCounter:
    """A sender's frame counter for one boot: epoch (from NVS) << 24 | frames sent.

    The port increments the epoch in non-volatile storage once per boot, before the first
    authenticated frame; if that write fails it must not send authenticated frames (with a
    reused epoch its counters would repeat old values and every receiver would drop them as
    replays until they passed the old high-water mark).
    """

    __slots__ = ("epoch", "frames")

    def __init__(self, epoch: int) -> None:
        make_counter(epoch, 0)  # validates the epoch
        self.epoch = epoch
        self.frames = 0

    def next(self) -> int:
        """Return the next counter.

        Raises:
            LocalProtocolError: 2^24 frames were sent in this boot (9.7 days at 20 Hz): the
                robot must reboot (a new epoch) before it sends again.
        """
        if self.frames > FRAME_MAX:
            raise LocalProtocolError(
                f"frame counter exhausted for epoch {self.epoch}: reboot for a new epoch")
        c = make_counter(self.epoch, self.frames)
        self.frames += 1
        return c


def record_budget(wire_budget_bytes: int) -> int:
    """Return the plain-frame budget that keeps a sealed frame within `wire_budget_bytes`.

    Raises:
        LocalProtocolError: the result would be below `limits.budget_min_bytes`.
    """
    inner = wire_budget_bytes - AUTH_TRAILER_BYTES
    lo = LIMITS_BUDGET_MIN_BYTES + AUTH_TRAILER_BYTES
    if type(wire_budget_bytes) is not int or not lo <= wire_budget_bytes <= LIMITS_MAX_FRAME_BYTES:
        raise LocalProtocolError(
            f"budget_bytes with auth must be an int in {lo}..{LIMITS_MAX_FRAME_BYTES}, "
            f"got {wire_budget_bytes!r}")
    return inner


class SecureNode:
    """A node (Python `Node` or `FirmwareNode`) behind authentication and/or plausibility.

    It has the node interface (`on_tick`, `on_packet`, `rejected`, `frames_applied`,
    `tick_index`, `grid`, `classify()`), so `netsim_protocol.robot.Robot` takes it as a node.
    Build the inner node with `budget_bytes = record_budget(wire budget)` so that sealed
    frames keep the wire budget.

    Args:
        node: the inner node; it sees only plain frames.
        auth: the swarm's key and roster, or None (no authentication: plain frames in/out).
        boot_epoch: this boot's epoch, 0..2^24-1 (from the port's NVS); ignored without auth.
        replay: the replay state to start from (e.g. restored from NVS), or a fresh one.
        clip: optional (occ_cap, free_cap) receive-side plausibility limits
            (`netsim_protocol.plausibility.clip_frame`); None leaves received cells as they are.
    """

    __slots__ = ("node", "auth", "counter", "replay", "clip", "_roster", "_own_rejected")

    def __init__(self, node: object, auth: AuthConfig | None, boot_epoch: int = 0,
                 replay: ReplayState | None = None,
                 clip: tuple[int, int] | None = None) -> None:
        if auth is not None and not isinstance(auth, AuthConfig):
            raise LocalProtocolError(f"auth must be an AuthConfig or None, got {auth!r}")
        self.node = node
        self.auth = auth
        self.counter = SenderCounter(boot_epoch)
        if replay is None:
            replay = ReplayState(auth.roster if auth is not None else ())
        elif auth is not None and replay.roster != auth.roster:
            raise LocalProtocolError("replay must track exactly the roster of auth")
        self.replay = replay
        self.clip = clip
        if clip is not None:
            from netsim_protocol.plausibility import check_caps

            check_caps(*clip)
        self._roster: frozenset[int] = auth.roster_set() if auth is not None else frozenset()
        # The envelope's rejections, every reason (the inner node counts what it decodes).
        self._own_rejected = dict.fromkeys(ERROR_CODES, 0)

    def on_tick(self, now_ms: int, pose: object, beams: object) -> list[bytes]:
        """Run the inner node's tick and seal its frames."""
        frames: list[bytes] = self.node.on_tick(now_ms, pose, beams)  # type: ignore[attr-defined]
        if self.auth is None:
            return frames
        key = self.auth.key
        return [seal_frame(f, key, self.counter.next()) for f in frames]

    def on_packet(self, frame: bytes, now_ms: int) -> None:
        """Check authentication, apply the plausibility limits, hand the plain frame on."""
        inner = self.node
        opened: Opened | None = None
        if self.auth is not None:
            try:
                opened = open_frame(frame, self.auth.key, self._roster, self.replay)
            except RemoteProtocolError as err:
                self._own_rejected[err.reason] += 1
                return
            frame = opened.plain
        if self.clip is not None:
            from netsim_protocol.plausibility import clip_frame

            frame = clip_frame(frame, *self.clip)
        before = inner.frames_applied  # type: ignore[attr-defined]
        inner.on_packet(frame, now_ms)  # type: ignore[attr-defined]
        if opened is not None and inner.frames_applied > before:  # type: ignore[attr-defined]
            self.replay.accept(opened.sender, opened.counter)

    @property
    def rejected(self) -> dict[str, int]:
        """Frames rejected, by reason: the inner node's counts plus the auth reasons."""
        out = dict(self.node.rejected)  # type: ignore[attr-defined]
        for k, v in self._own_rejected.items():
            out[k] = out.get(k, 0) + v
        return out

    @property
    def frames_applied(self) -> int:
        """Frames accepted and merged by the inner node."""
        return int(self.node.frames_applied)  # type: ignore[attr-defined]

    @property
    def tick_index(self) -> int:
        """Ticks run so far."""
        return int(self.node.tick_index)  # type: ignore[attr-defined]

    @property
    def grid(self) -> object:
        """The inner node's map."""
        return self.node.grid  # type: ignore[attr-defined]

    def classify(self) -> np.ndarray:
        """Return the inner node's classified view."""
        return self.node.classify()  # type: ignore[attr-defined]


def roster_of(ids: Iterable[int]) -> tuple[int, ...]:
    """Return `ids` as a sorted roster tuple (a convenience for configs)."""
    return tuple(sorted(ids))
