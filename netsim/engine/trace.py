"""Trace records, kept in plain lists during the run and turned into DataFrames at the end.

- frames: one row per frame handed to a MAC: frame_id, sender, bytes, enqueue_us, start_us
  (-1 if it never went on air), airtime_us, status ("sent", "queue_drop", "access_fail"),
  n_receivers, n_delivered.
- receptions: one row per (frame, station that got energy from it): frame_id, receiver,
  rssi_dbm, outcome (delivered, collided, below_sensitivity, burst_loss, rx_busy_tx).
- ticks: one row per robot tick: robot, tick, start_us, nominal_us, compute_us, overrun
  (compute longer than the period), slip_us (how late the tick started because the previous
  one overran).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

# Reception outcomes (the medium's codes; ordered so that a worse outcome is a larger code).
DELIVERED = 0
BURST_LOSS = 1
COLLIDED = 2
BELOW_SENSITIVITY = 3
RX_BUSY_TX = 4
OUTCOMES: tuple[str, ...] = (
    "delivered",
    "burst_loss",
    "collided",
    "below_sensitivity",
    "rx_busy_tx",
)

SENT = 0
QUEUE_DROP = 1
ACCESS_FAIL = 2
PENDING = 3
STATUSES: tuple[str, ...] = ("sent", "queue_drop", "access_fail", "pending")


class FrameLog:
    """Per-frame records (frame ids are list indices, assigned in enqueue order)."""

    def __init__(self) -> None:
        self.sender: list[int] = []
        self.n_bytes: list[int] = []
        self.enqueue_us: list[int] = []
        self.start_us: list[int] = []
        self.airtime_us: list[int] = []
        self.status: list[int] = []
        # the frames' bytes by id, kept only when asked for (a pcap): a long run has many
        self.payloads: list[bytes] | None = None

    def new(self, sender: int, n_bytes: int, now_us: int, airtime_us: int,
            payload: bytes = b"") -> int:
        """Record a frame handed to a MAC (its bytes too when `payloads` is a list)."""
        if self.payloads is not None:
            self.payloads.append(payload)
        self.sender.append(sender)
        self.n_bytes.append(n_bytes)
        self.enqueue_us.append(now_us)
        self.start_us.append(-1)
        self.airtime_us.append(airtime_us)
        self.status.append(PENDING)
        return len(self.sender) - 1

    def started(self, frame_id: int, now_us: int) -> None:
        """Record that the frame went on the air."""
        self.start_us[frame_id] = now_us
        self.status[frame_id] = SENT

    def dropped(self, frame_id: int, status: int) -> None:
        """Record that the frame never went on air (queue overflow, access failure)."""
        self.status[frame_id] = status

    def count(self, status: int) -> int:
        """Count the frames with a status."""
        return self.status.count(status)


class TickLog:
    """Per-tick robot records, one tuple per tick (see the module docstring for the fields)."""

    def __init__(self) -> None:
        self.rows: list[tuple[int, int, int, int, int, bool, int]] = []

    def add(
        self,
        robot: int,
        tick: int,
        start_us: int,
        nominal_us: int,
        compute_us: int,
        overrun: bool,
        slip_us: int,
    ) -> None:
        """Append one tick record."""
        self.rows.append((robot, tick, start_us, nominal_us, compute_us, overrun, slip_us))


def frames_frame(log: FrameLog, frame_rx_count: dict[int, tuple[int, int]]) -> pd.DataFrame:
    """Build the frames table (see the module docstring).

    `frame_rx_count` is the medium's frame id -> (receivers, delivered).
    """
    n = len(log.sender)
    nrx = np.zeros(n, dtype=np.int64)
    nok = np.zeros(n, dtype=np.int64)
    for fid, (k, ok) in frame_rx_count.items():
        nrx[fid] = k
        nok[fid] = ok
    return pd.DataFrame(
        {
            "frame_id": np.arange(n, dtype=np.int64),
            "sender": np.asarray(log.sender, dtype=np.int64),
            "bytes": np.asarray(log.n_bytes, dtype=np.int64),
            "enqueue_us": np.asarray(log.enqueue_us, dtype=np.int64),
            "start_us": np.asarray(log.start_us, dtype=np.int64),
            "airtime_us": np.asarray(log.airtime_us, dtype=np.int64),
            "status": pd.Categorical.from_codes(
                np.asarray(log.status, dtype=np.int64), categories=list(STATUSES)
            ),
            "n_receivers": nrx,
            "n_delivered": nok,
        }
    )


def receptions_frame(fid: np.ndarray, rx: np.ndarray, out: np.ndarray,
                     rssi: np.ndarray) -> pd.DataFrame:
    """Build the receptions table from the medium's `reception_arrays()` (may be empty)."""
    return pd.DataFrame(
        {
            "frame_id": fid,
            "receiver": rx,
            "rssi_dbm": rssi,
            "outcome": pd.Categorical.from_codes(out.astype(np.int64), categories=list(OUTCOMES)),
        }
    )


def ticks_frame(log: TickLog) -> pd.DataFrame:
    """Build the ticks table."""
    names = ("robot", "tick", "start_us", "nominal_us", "compute_us", "overrun", "slip_us")
    cols = list(zip(*log.rows, strict=True)) if log.rows else [()] * len(names)
    out = {name: np.asarray(col, dtype=np.int64) for name, col in zip(names, cols, strict=True)}
    out["overrun"] = out["overrun"].astype(np.bool_)
    return pd.DataFrame(out)
