"""Consensus metrics: update latency, what the contacts allow, and consensus time.

Definitions are in docs/metrics.md ("Consensus"); the choices behind them in decisions
0823 (update meter: resolution, sampling bound) and 0824 (the lower bounds). In short:

- the unit of state is a tile's **coarse view** (its 64 coarse cells: the coarse block of an
  unstored tile, down(fine) of a stored one), which is what every robot exports cheaply and
  what the classified maps are made of;
- an **update** is a change of a tile's coarse view at robot i made by i's own tick (its
  mapper's write; merges happen between ticks, so they never count as updates);
- its **latency** to robot j is the first time j's view of the tile dominates the update's
  state cell-wise (both nibbles >=: the lattice order); the origin counts as reached at once;
- the views are read at every robot tick (before it, to see the merges since the last one,
  and after it, to see its own writes): latencies are exact to the receiver's tick (50 ms).

`UpdateMeter` is fed by `MeteredAgent`, a transparent wrapper around an engine agent of
either stack; nothing it computes reaches a robot. `UpdateMeter.finish` adds what the
run's recorded deliveries allowed (foremost journeys, a bandwidth bound) and returns the
summary keys and the per-update DataFrame.
"""

from __future__ import annotations

from array import array
from collections.abc import Callable, Mapping, Sequence
from operator import attrgetter
from typing import Any

import numpy as np
import pandas as pd
from netsim_protocol._generated import (
    CRC_BYTES,
    HEADER_BYTES,
    LIMITS_MAX_RECORDS,
    PACKET_OVERHEAD_BYTES,
    RECORD_HEADER_BYTES,
)
from netsim_protocol.records import MAJ_PREFIX_BYTES

from netsim.errors import UsageError

try:  # the compiled meter is optional: without a build the reference meter runs
    from netsim._meter import ffi as _meter_ffi
    from netsim._meter import lib as _meter_lib
except ImportError:  # pragma: no cover - exercised only without a build
    _meter_ffi = None
    _meter_lib = None

def _meter_current() -> bool:
    """Tell whether netsim._meter is built and reads tile-major views (decision 1006)."""
    return _meter_lib is not None and getattr(_meter_lib, "NM_VIEWS_TILE_MAJOR", 0) == 1


NEVER = np.iinfo(np.int64).max  # "no journey": larger than any time in microseconds
DEFAULT_MAX_TRACKED = 20_000
FINISH_BLOCK_UPDATES = 2048  # updates per block of UpdateMeter.finish's (updates x robots) tables
FULL_RECORD_BYTES = RECORD_HEADER_BYTES + 64


def full_records_per_frame(budget_bytes: int) -> int:
    """Full-block records that fit one frame of `budget_bytes` (header and CRC off the top)."""
    return max(0, (budget_bytes - HEADER_BYTES - CRC_BYTES) // FULL_RECORD_BYTES)


def max_records_per_frame(budget_bytes: int) -> int:
    """Return the most records a frame of `budget_bytes` can hold (a header and >= 1 cell each)."""
    return max(1, min(LIMITS_MAX_RECORDS,
                      (budget_bytes - HEADER_BYTES - CRC_BYTES) // (RECORD_HEADER_BYTES + 1)))


#: The fewest body bytes of one RLE record carrying k cells: a pair count, one (skip, take)
#: pair and the k cell bytes (decision 0937).
RLE_MIN_OVERHEAD_BYTES = 3


def min_record_bytes(lacking_cells: int) -> int:
    """Return the fewest record bytes that can raise `lacking_cells` coarse cells of one tile.

    Decision 0937. A record raises a cell only by carrying it: RLE carries its cells as bytes
    (body >= 3 + cells raised: a fine record's cell lies in one coarse cell, so raising r
    coarse cells needs >= r carried cells), FULL and MAJ cover every cell but their bodies are
    at least MAJ_PREFIX_BYTES (FULL: 64). Two records of one tile cost more than one (each has
    its header), so per tile the cheapest is one record: header + min(3 + k, MAJ prefix).
    """
    if lacking_cells <= 0:
        return 0
    return RECORD_HEADER_BYTES + min(RLE_MIN_OVERHEAD_BYTES + lacking_cells, MAJ_PREFIX_BYTES)


def lacking_record_bytes(lacking_cells_per_tile: np.ndarray) -> int:
    """Return the fewest record bytes that bring a robot's view to the join (0937).

    `lacking_cells_per_tile`: per tile, the coarse cells the robot's view lacks against the
    join (int array). Records of different tiles are different records, so the bytes add up.
    """
    k = lacking_cells_per_tile.astype(np.int64)
    per = np.where(k > 0, RECORD_HEADER_BYTES
                   + np.minimum(RLE_MIN_OVERHEAD_BYTES + k, MAJ_PREFIX_BYTES), 0)
    return int(per.sum())  # integers: the order of the sum does not matter


def record_bytes_per_frame(budget_bytes: int) -> int:
    """Return the most record bytes one frame of `budget_bytes` carries (header and CRC off)."""
    return max(1, budget_bytes - PACKET_OVERHEAD_BYTES)


def dominates(a: np.ndarray, b: np.ndarray) -> bool:
    """Return True when block `a` dominates block `b` in the lattice order (uint8 cells).

    A cell byte holds two 4-bit counters; the join is the nibble-wise max, so a >= b exactly
    when both nibbles of every cell are >=.
    """
    return not (((a & 0xF0) < (b & 0xF0)) | ((a & 0x0F) < (b & 0x0F))).any()


#: Bit 4 of every byte of a 64-cell block: the guard bit of the SWAR nibble comparison.
_GUARD = int.from_bytes(b"\x10" * 64, "little")


def nibble_lanes(block: np.ndarray) -> tuple[int, int]:
    """Return a 64-cell block's (free, occupied) nibbles as 512-bit ints, one cell per byte.

    With these, `a` dominates `b` exactly when, for both lanes, `((a | G) - b) & G == G`
    (G = bit 4 of every byte): each byte is a + 16 - b >= 1, so nothing borrows across bytes,
    and its bit 4 is set iff a >= b. The same order as `dominates`, in a few big-int steps
    instead of a handful of numpy calls (decision 0843).
    """
    return (int.from_bytes((block & 0x0F).tobytes(), "little"),
            int.from_bytes((block >> 4).tobytes(), "little"))


def coarse_bytes(node: Any) -> bytes:
    """Return a node's coarse view, tile-major (tile t is bytes [t*64, t*64+64))."""
    get = getattr(node, "coarse_bytes", None)
    if get is not None:
        return bytes(get())
    return bytes(node.grid.coarse)


#: The low nibble of every byte of a 64-cell block (a block read as one little-endian int).
_LOW = int.from_bytes(b"\x0f" * 64, "little")


class _Update:
    """One tracked update: its origin, tile, time, and per robot when it was reached."""

    __slots__ = ("origin", "tile", "t0_us", "state", "reach", "reach_us", "missing")

    def __init__(self, origin: int, tile: int, t0_us: int, state: bytes | None,
                 reach: array, missing: int) -> None:
        self.origin = origin
        self.tile = tile
        self.t0_us = t0_us
        self.state = state  # the 64 cells; None once closed (every robot reached, or thinned)
        # Per robot, -1 = not yet. `reach` is an array('q') (fast element access from the
        # reach test), `reach_us` a numpy view of the same memory (the result tables).
        self.reach = reach
        self.reach_us = np.frombuffer(reach, dtype=np.int64)
        self.missing = missing  # robots not reached yet: closed at 0


class _Chain:
    """The open updates of one origin on one tile, oldest first, and each robot's place in it.

    One origin's updates of one tile are snapshots of its view, so what a robot has reached
    is tracked as a prefix: `ptr[j]` is the first update robot j has not passed (the reach
    test only compares the robot's view with that one, and walks on while it dominates).
    `free` and `occ` hold each update's nibble lanes (see `nibble_lanes`).
    """

    __slots__ = ("ids", "free", "occ", "ptr", "ptr_np")

    def __init__(self, n_robots: int) -> None:
        self.ids: list[int] = []
        self.free: list[int] = []
        self.occ: list[int] = []
        self.ptr = array("q", bytes(8 * n_robots))
        self.ptr_np = np.frombuffer(self.ptr, dtype=np.int64)  # the same memory, for masks


class UpdateMeter:
    """Update latencies and state agreement at tick resolution, memory bounded.

    Memory: one coarse view per robot, plus at most `max_tracked` updates (each its 64-cell
    state while open and one reach time per robot). Updates are numbered as they happen;
    update k is tracked when k % stride == 0. When the tracked set would exceed
    `max_tracked`, stride doubles and the updates it no longer selects are dropped, open or
    closed: the tracked set stays a deterministic, evenly spread sample of every update of
    the run (`updates_seen`, `updates_tracked`, `update_sample_stride` in the summary).

    The work per tick is incremental (decision 0875): the tiles whose view changed are found
    by a compare with the view kept from the robot's last read; only those tiles are tested,
    each against the first update of every open chain the robot has not passed, and the
    agreement count moves by the changed tiles only.

    Two implementations with the same results (decision 0966): `CUpdateMeter`, the per-read
    work in one compiled call (`netsim._meter`), and `PyUpdateMeter`, the pure-Python
    reference. `UpdateMeter(...)` makes the compiled one when it is built (or `compiled`
    says so), else the reference; the results (summary, table, live figures) are the same.

    Args:
        n_robots: robots, in id order.
        n_tiles: tiles of the map.
        max_tracked: the bound on tracked updates, >= 2.
        compiled: True: the compiled meter (an error if `netsim._meter` is not built);
            False: the pure-Python reference; None: compiled when built.
    """

    def __new__(cls, n_robots: int, n_tiles: int, max_tracked: int = DEFAULT_MAX_TRACKED,
                compiled: bool | None = None) -> UpdateMeter:
        """Make the implementation `compiled` asks for (see the class)."""
        if cls is UpdateMeter:
            if compiled is None:
                compiled = _meter_current()
            cls = CUpdateMeter if compiled else PyUpdateMeter
        return object.__new__(cls)

    def __init__(self, n_robots: int, n_tiles: int, max_tracked: int = DEFAULT_MAX_TRACKED,
                 compiled: bool | None = None) -> None:
        if n_robots < 1 or n_tiles < 1:
            raise UsageError(f"UpdateMeter: n_robots = {n_robots}, n_tiles = "
                             f"{n_tiles}; allowed >= 1 each")
        if max_tracked < 2:
            raise UsageError(f"UpdateMeter.max_tracked = {max_tracked}; allowed >= 2")
        self.n_robots = n_robots
        self.n_tiles = n_tiles
        self.max_tracked = max_tracked
        self.views = np.zeros((n_robots, n_tiles, 64), dtype=np.uint8)
        self.settle_us: int | None = None
        self.lacking_at_settle: list[int] | None = None
        self.lacking_bytes_at_settle: list[int] | None = None

    # ---- the live figures, read from one state record `_st` with the same field names in
    # both implementations: the reference meter's `_PyState`, the compiled meter's C struct.
    _st: Any
    _tracked: Mapping[int, Any]
    updates_seen = property(attrgetter("_st.updates_seen"),
                            doc="Updates numbered so far (every update, tracked or not).")
    stride = property(attrgetter("_st.stride"), doc="Update k is tracked when k % stride == 0.")
    n_differing = property(attrgetter("_st.n_differing"),
                           doc="Tiles whose views differ between robots.")
    open_updates = property(attrgetter("_st.n_open"),
                            doc="Tracked updates that have not reached every robot yet.")

    @property
    def agreed_since_us(self) -> int | None:
        """When the views last became identical (None: they differ)."""
        st = self._st
        return int(st.agreed_since_us) if st.agreed else None

    @property
    def tracked(self) -> Mapping[int, Any]:
        """The tracked updates by number."""
        return self._tracked

    @property
    def last_update_us(self) -> list[int]:
        """Per origin, the time of its last update (-1 = none)."""
        return self._last_updates()

    def _last_updates(self) -> list[int]:
        return list(self._st.last_update_us)

    def _tracked_table(self) -> tuple[list[int], np.ndarray, np.ndarray, np.ndarray,
                                      Callable[[int, int], np.ndarray]]:
        """Return the tracked updates in number order: (numbers, origins, tiles, t0_us, rows).

        rows(i, j) gives the reach times of updates i .. j-1 as (j - i, n_robots) int64.
        """
        raise NotImplementedError

    def _read(self, robot: int, t_us: int, tiles: Sequence[int] | None, views: bytes,
              after: bool) -> None:
        raise NotImplementedError

    def before_tick(self, robot: int, t_us: int, data: bytes) -> None:
        """Robot `robot` is about to tick at t_us: take in what it merged since its last tick.

        `data` is the robot's whole coarse view (tile-major, `coarse_bytes`).
        """
        self._read(robot, t_us, None, data, False)

    def after_tick(self, robot: int, t_us: int, data: bytes) -> None:
        """Robot `robot` ticked at t_us: its own writes become updates (`data`: whole view)."""
        self._read(robot, t_us, None, data, True)

    def before_tick_changes(self, robot: int, t_us: int, tiles: Sequence[int] | None,
                            views: bytes) -> None:
        """`before_tick` from what changed: the views of `tiles` (ascending, 64 bytes each).

        `tiles` must hold every tile whose view changed since this robot's last read (more
        is allowed: unchanged tiles are dropped); None means `views` is the whole view.
        The same results as `before_tick` with the whole view (decision 0910).
        """
        self._read(robot, t_us, tiles, views, False)

    def after_tick_changes(self, robot: int, t_us: int, tiles: Sequence[int] | None,
                           views: bytes) -> None:
        """`after_tick` from what changed (see `before_tick_changes`)."""
        self._read(robot, t_us, tiles, views, True)

    def _check_size(self, data: bytes) -> None:
        if len(data) != self.n_tiles * 64:
            raise UsageError(f"coarse view of {len(data)} bytes; this meter needs "
                             f"{self.n_tiles * 64} ({self.n_tiles} tiles)")

    def _check_views(self, tiles: Sequence[int], views: bytes) -> None:
        if len(views) != len(tiles) * 64:
            raise UsageError(f"{len(views)} bytes of views for {len(tiles)} tiles; "
                             f"allowed: 64 per tile")

    def _view_of(self, data: bytes) -> np.ndarray:
        self._check_size(data)
        return np.frombuffer(data, dtype=np.uint8).reshape(self.n_tiles, 64)

    def settle(self, t_us: int, views: Sequence[bytes]) -> None:
        """Start the settle phase at t_us: count the tiles each robot lacks (fresh views)."""
        arr = np.stack([self._view_of(v) for v in views])
        join = (arr & 0xF0).max(axis=0) | (arr & 0x0F).max(axis=0)
        cells = ((arr & 0xF0) < (join & 0xF0)) | ((arr & 0x0F) < (join & 0x0F))
        lack = cells.any(axis=2)
        self.settle_us = t_us
        self.lacking_at_settle = [int(x) for x in lack.sum(axis=1).tolist()]
        per_tile = cells.sum(axis=2)  # (robots, tiles): lacking coarse cells
        self.lacking_bytes_at_settle = [lacking_record_bytes(per_tile[j])
                                        for j in range(len(views))]

    # ---- results -------------------------------------------------------------------------
    def finish(self, packets: pd.DataFrame, receptions: pd.DataFrame, end_us: int,
               budget_bytes: int) -> tuple[dict[str, Any], pd.DataFrame]:
        """Return (summary keys, one row per tracked update) once the run has ended."""
        n = self.n_robots
        deliveries = delivered_frames(packets, receptions)
        keys, origin_all, tile_all, t0_all, reach_rows = self._tracked_table()
        pairs_ot = list(zip(origin_all.tolist(), t0_all.tolist(), strict=True))
        queries = sorted(set(pairs_ot)
                         | {(i, t) for i, t in enumerate(self.last_update_us) if t >= 0})
        ea = foremost_arrivals(n, deliveries, queries)
        hops = _LifetimeHops(n, deliveries, end_us)
        lat: list[int] = []
        bound: list[int] = []
        by_hops: dict[str, list[int]] = {}
        cols = ["update", "origin", "tile", "t_s", "reached", "reached_all", "latency_all_s",
                "bound_all_s"]
        parts = []
        # One row per update, one column per robot, a block of updates at a time (bounded
        # memory): the same pairs, in the same order, as a loop over updates and robots.
        for i in range(0, len(keys), FINISH_BLOCK_UPDATES):
            j = min(i + FINISH_BLOCK_UPDATES, len(keys))
            block = pairs_ot[i:j]  # (origin, t0_us) of each update
            origin = origin_all[i:j]
            t0 = t0_all[i:j]
            reach = reach_rows(i, j)
            arr = np.stack([ea[ot] for ot in block])
            reached = reach >= 0
            all_in = reached.all(axis=1)
            end = np.where(all_in, reach.max(axis=1), end_us)
            dist = np.stack([hops.from_origin(o, t, int(e))
                             for (o, t), e in zip(block, end.tolist(), strict=True)])
            pair = reached.copy()
            pair[np.arange(len(block)), origin] = False
            lat_np = (reach - t0[:, None])[pair]
            lat += lat_np.tolist()
            bound += np.maximum(0, arr - t0[:, None])[pair & (arr != NEVER)].tolist()
            h_of = dist[pair]
            for h in np.unique(h_of).tolist():
                by_hops.setdefault(str(h) if h >= 0 else "none", []).extend(
                    lat_np[h_of == h].tolist())
            finite_all = (arr != NEVER).all(axis=1)
            parts.append(pd.DataFrame({
                "update": np.array(keys[i:j], dtype=np.int64),
                "origin": origin,
                "tile": tile_all[i:j],
                "t_s": t0 / 1e6, "reached": reached.sum(axis=1).astype(np.int64),
                "reached_all": all_in,
                "latency_all_s": np.where(all_in, (end - t0) / 1e6, np.nan),
                "bound_all_s": np.where(finite_all, (arr.max(axis=1) - t0) / 1e6, np.nan),
            }, columns=cols))
        if parts:
            table = pd.concat(parts, ignore_index=True) if len(parts) > 1 else parts[0]
            n_all = int(np.count_nonzero(table["reached_all"].to_numpy()))
        else:
            table = pd.DataFrame([], columns=cols)
            n_all = 0
        out: dict[str, Any] = {
            "updates_seen": self.updates_seen,
            "updates_tracked": len(keys),
            "update_sample_stride": self.stride,
            "updates_reached_all_share": round(n_all / len(keys), 4) if keys else None,
        }
        pairs = len(keys) * (n - 1)
        out["update_pairs_reached_share"] = round(len(lat) / pairs, 4) if pairs else None
        for name, values in (("update_latency", lat), ("update_latency_bound", bound)):
            for key, q in (("p50", 50), ("p95", 95), ("max", 100)):
                out[f"{name}_{key}_s"] = _pct_s(values, q)
        if not lat:
            out["update_latency_reason"] = ("no tracked update reached another robot" if keys
                                            else "no robot changed its map by its own sensing")
        elif not bound:
            out["update_latency_bound_reason"] = ("no delivered frame could carry a reached "
                                                  "update (reached only by own sensing)")
        out["update_latency_by_hops"] = {
            h: {"pairs": len(v), "p50_s": _pct_s(v, 50), "p95_s": _pct_s(v, 95),
                "max_s": _pct_s(v, 100)}
            for h, v in sorted(by_hops.items(), key=lambda kv: (kv[0] == "none", kv[0].zfill(4)))
        }
        out.update(self._consensus_bounds(ea, deliveries, end_us, budget_bytes))
        return out, table

    def _consensus_bounds(self, ea: dict[tuple[int, int], np.ndarray],
                          deliveries: np.ndarray, end_us: int,
                          budget_bytes: int) -> dict[str, Any]:
        ref_us = self.settle_us if self.settle_us is not None else 0
        out: dict[str, Any] = {}
        # Foremost journeys: EA(i, t, j) never decreases with t, so each origin's last update
        # bounds all of its updates; every robot must hold every update for the states to agree.
        flood: int | None = 0
        flood_reason = None
        for i, t in enumerate(self.last_update_us):
            if t < 0:
                continue
            worst = int(ea[(i, t)].max())
            if worst == NEVER:
                j = int(np.argmax(ea[(i, t)]))
                flood, flood_reason = None, (f"the contacts never carried robot {i}'s last update "
                                             f"(t = {t / 1e6:g} s) to robot {j}")
                break
            assert flood is not None
            flood = max(flood, worst - ref_us)
        out["consensus_flood_bound_s"] = flood / 1e6 if flood is not None else None
        bw: float | None = None
        by: float | None = None
        bw_reason = by_reason = None
        if self.lacking_at_settle is None or self.lacking_bytes_at_settle is None:
            bw_reason = "needs run.settle_s: while robots map, what they lack keeps growing"
        else:
            # A record carries one block, so a robot lacking L tiles needs >= L records, and a
            # frame holds at most `max_records_per_frame` of them (the smallest record is a
            # header and one cell): it cannot agree before its ceil(L / that)-th frame heard
            # after the settle start arrived. 0937: likewise it needs >= lacking_bytes record
            # bytes (min_record_bytes per lacking tile), a frame carrying at most budget -
            # header - CRC of them.
            def why(lack: list[int], what: str) -> Callable[[int, int, int], str]:
                return lambda j, heard, need: (f"robot {j} lacks {lack[j]} {what} and heard "
                                               f"{heard} frames after the settle start "
                                               f"(needs >= {need})")

            (bw, bw_reason), (by, by_reason) = (
                _nth_frame_bound(deliveries, ref_us, [-(-x // unit) for x in lack],
                                 why(lack, what))
                for lack, unit, what in (
                    (self.lacking_at_settle, max_records_per_frame(budget_bytes), "tiles"),
                    (self.lacking_bytes_at_settle, record_bytes_per_frame(budget_bytes),
                     "record bytes")))
            out["lacking_tiles_at_settle_max"] = max(self.lacking_at_settle)
            out["lacking_bytes_at_settle_max"] = max(self.lacking_bytes_at_settle)
        out["consensus_bandwidth_bound_s"] = bw
        out["consensus_bytes_bound_s"] = by
        parts = [x for x in (out["consensus_flood_bound_s"], bw, by) if x is not None]
        out["consensus_lower_bound_s"] = max(parts) if parts and flood is not None else None
        # The bound before 0937 (flood and record count only), kept beside the new one.
        old = [x for x in (out["consensus_flood_bound_s"], bw) if x is not None]
        out["consensus_lower_bound_0824_s"] = max(old) if old and flood is not None else None
        reasons = [r for r in (flood_reason, bw_reason, by_reason) if r]
        if reasons:
            out["consensus_bound_note"] = "; ".join(reasons)
        # State agreement, exact to the tick: every robot's coarse view identical, to the end.
        if self.agreed_since_us is not None:
            out["state_consensus_time_s"] = max(0, self.agreed_since_us - ref_us) / 1e6
        else:
            out["state_consensus_time_s"] = None
            out["state_consensus_reason"] = (f"{self.n_differing} tiles still differ between "
                                             f"robots at the end ({end_us / 1e6:g} s)")
        return out


class _PyState:
    """The reference meter's counters, under the compiled meter's field names (nm_meter_t)."""

    __slots__ = ("updates_seen", "stride", "n_differing", "agreed", "agreed_since_us",
                 "n_open", "last_update_us")

    def __init__(self, n_robots: int) -> None:
        self.updates_seen = 0
        self.stride = 1
        self.n_differing = 0
        self.agreed = 1  # the views start identical (all bottom) at time 0
        self.agreed_since_us = 0
        self.n_open = 0
        self.last_update_us = [-1] * n_robots  # per origin, -1 = none


class PyUpdateMeter(UpdateMeter):
    """The pure-Python update meter: the reference the compiled one is tested against.

    Its state: the kept views (`views`, and as uint64 words for the change test), per tile
    the robots whose view equals robot 0's, the tracked updates, and per tile and origin the
    chain of open updates (`_Chain`); the reach test is a few big-int steps per open chain of
    a changed tile (decision 0875).
    """

    def __init__(self, n_robots: int, n_tiles: int, max_tracked: int = DEFAULT_MAX_TRACKED,
                 compiled: bool | None = None) -> None:
        super().__init__(n_robots, n_tiles, max_tracked)
        self._st = _PyState(n_robots)
        self._tracked: dict[int, _Update] = {}
        self.open_by_tile: dict[int, dict[int, _Chain]] = {}
        self._words = self.views.view(np.uint64)  # (robots, tiles, 8): the change test
        self.differing = np.zeros(self.n_tiles, dtype=bool)
        self._same0 = np.full(self.n_tiles, self.n_robots - 1, dtype=np.int64)
        self._all_tiles = np.arange(self.n_tiles, dtype=np.intp)

    def _tracked_table(self) -> tuple[list[int], np.ndarray, np.ndarray, np.ndarray,
                                      Callable[[int, int], np.ndarray]]:
        keys = sorted(self._tracked)
        ups = [self._tracked[k] for k in keys]
        return (keys, np.array([u.origin for u in ups], dtype=np.int64),
                np.array([u.tile for u in ups], dtype=np.int64),
                np.array([u.t0_us for u in ups], dtype=np.int64),
                lambda i, j: np.stack([u.reach_us for u in ups[i:j]]))

    def _read(self, robot: int, t_us: int, tiles: Sequence[int] | None, views: bytes,
              after: bool) -> None:
        changed, blocks = self._absorb(robot, t_us, tiles, views)
        if after:
            self._updates(robot, t_us, changed, blocks)

    def _absorb(self, robot: int, t_us: int, tiles: Sequence[int] | None,
                views: bytes) -> tuple[list[int], np.ndarray | None]:
        """Take in robot's views of `tiles` (None: every tile; `views` is then the whole view).

        `tiles` (ascending) must hold every tile whose view changed since the robot's last
        read; tiles whose view did not change are dropped here by one compare, so the result
        is the same as a compare of the whole view. Returns the changed tiles (ascending) and
        their new views as (changed, 64) uint8.
        """
        if tiles is None:
            self._check_size(views)
            cand: np.ndarray = self._all_tiles
        else:
            self._check_views(tiles, views)
            if not len(tiles):
                return [], None
            cand = np.asarray(tiles, dtype=np.intp)
        new_all = np.frombuffer(views, dtype=np.uint64).reshape(len(cand), 8)
        words = self._words
        old_all = words[robot] if tiles is None else words[robot, cand]
        sel = np.flatnonzero((new_all != old_all).any(axis=1))
        if not len(sel):
            return [], None
        ch = cand[sel]
        new = new_all[sel]
        # Agreement: `same0[t]` counts the robots j >= 1 whose view of t equals robot 0's, so
        # the views of t differ iff same0[t] < n - 1. A change at robot j >= 1 moves it by
        # whether j equalled robot 0 before and after; a change at robot 0 recounts the tile.
        if robot:
            old = old_all[sel]
            ref = words[0, ch]
            self._same0[ch] += ((new == ref).all(axis=1).astype(np.int64)
                                - (old == ref).all(axis=1))
            words[robot, ch] = new
        else:
            words[robot, ch] = new
            self._same0[ch] = (words[1:, ch] == words[0, ch]).all(axis=2).sum(axis=0)
        d = self._same0[ch] < self.n_robots - 1
        st = self._st
        st.n_differing += int(np.count_nonzero(d)) - int(np.count_nonzero(self.differing[ch]))
        self.differing[ch] = d
        changed: list[int] = ch.tolist()
        blocks = new.view(np.uint8).reshape(len(changed), 64)
        open_by_tile = self.open_by_tile
        for i, t in enumerate(changed):
            if t in open_by_tile:
                self._check(robot, t, t_us, blocks[i].tobytes())
        if st.n_differing == 0:
            if not st.agreed:
                st.agreed, st.agreed_since_us = 1, t_us
        else:
            st.agreed = 0
        return changed, blocks

    def _check(self, robot: int, tile: int, t_us: int, block: bytes) -> None:
        x = int.from_bytes(block, "little")
        free = (x & _LOW) | _GUARD
        occ = ((x >> 4) & _LOW) | _GUARD
        tracked = self._tracked
        done = []
        for chain in self.open_by_tile[tile].values():
            ptr = chain.ptr
            p = ptr[robot]
            cf = chain.free
            n = len(cf)
            # Most tests fail at the robot's first unpassed update: two big-int steps.
            if p >= n or (free - cf[p]) & _GUARD != _GUARD:
                continue
            co = chain.occ
            if (occ - co[p]) & _GUARD != _GUARD:
                continue
            ids = chain.ids
            while True:  # mine dominates update p's state (see nibble_lanes): walk on
                u = tracked[ids[p]]
                reach = u.reach
                if reach[robot] < 0:
                    reach[robot] = t_us
                    u.missing -= 1
                    if u.missing == 0:
                        done.append(ids[p])
                p += 1
                if p >= n or (free - cf[p]) & _GUARD != _GUARD \
                        or (occ - co[p]) & _GUARD != _GUARD:
                    break
            ptr[robot] = p
        for k in done:
            self._close(k)

    def _close(self, k: int) -> None:
        """Take update k out of its chain (every robot reached it, or it is thinned out)."""
        u = self._tracked[k]
        u.state = None
        chains = self.open_by_tile[u.tile]
        chain = chains[u.origin]
        pos = chain.ids.index(k)
        del chain.ids[pos]
        del chain.free[pos]
        del chain.occ[pos]
        self._st.n_open -= 1
        if not chain.ids:
            del chains[u.origin]
            if not chains:
                del self.open_by_tile[u.tile]
        else:
            ptr = chain.ptr_np
            ptr[ptr > pos] -= 1

    def _updates(self, robot: int, t_us: int, changed: list[int],
                 blocks: np.ndarray | None) -> None:
        if not changed or blocks is None:
            return
        # Whoever already holds a new state is reached at once: every robot's view of every
        # changed tile against it in one comparison ((tiles, robots); the views are final).
        col = self.views[:, changed]
        s = blocks
        held = np.logical_not((((col & 0xF0) < (s & 0xF0))
                               | ((col & 0x0F) < (s & 0x0F))).any(axis=2)).T.copy()
        for i, t in enumerate(changed):
            self._new_update(robot, t, t_us, blocks[i].tobytes(), held[i])

    def _new_update(self, origin: int, tile: int, t_us: int, state: bytes,
                    held: np.ndarray) -> None:
        st = self._st
        k = st.updates_seen
        st.updates_seen += 1
        st.last_update_us[origin] = t_us
        if k % st.stride:
            return
        x = int.from_bytes(state, "little")
        b_free, b_occ = x & _LOW, (x >> 4) & _LOW
        held[origin] = True
        reach_np = np.where(held, t_us, -1).astype(np.int64)
        reach = array("q", reach_np.tobytes())
        missing = self.n_robots - int(np.count_nonzero(held))
        u = _Update(origin, tile, t_us, state, reach, missing)
        self._tracked[k] = u
        if missing == 0:
            u.state = None
        else:
            chains = self.open_by_tile.setdefault(tile, {})
            chain = chains.get(origin)
            if chain is None:
                chain = chains[origin] = _Chain(self.n_robots)
            # robots that hold it already are reached; they are past it only if they are past
            # everything before it too (a prefix), else they catch up at their next check
            ptr = chain.ptr_np
            ptr[held & (ptr == len(chain.ids))] += 1
            chain.ids.append(k)
            chain.free.append(b_free)
            chain.occ.append(b_occ)
            st.n_open += 1
        if len(self._tracked) > self.max_tracked:
            self._thin()

    def _thin(self) -> None:
        self._st.stride *= 2
        for k in [k for k in self._tracked if k % self._st.stride]:
            if self._tracked[k].state is not None:
                self._close(k)
            del self._tracked[k]

class CUpdateMeter(UpdateMeter):
    """The update meter with its per-read work in C (`netsim._meter`, decision 0966).

    One C call per read (`nm_meter_read`): the change test against the kept views, the
    agreement count, the reach test over the changed tiles' open chains and, after a tick,
    the held test and the new updates, with the same state and results as `PyUpdateMeter`.
    All memory is taken here at construction (the views, and one arena sized by n_robots,
    n_tiles and max_tracked; numpy's zeroed memory, so untouched pages cost nothing).
    """

    def __init__(self, n_robots: int, n_tiles: int, max_tracked: int = DEFAULT_MAX_TRACKED,
                 compiled: bool | None = None) -> None:
        super().__init__(n_robots, n_tiles, max_tracked)
        if not _meter_current():
            raise UsageError("UpdateMeter(compiled=True): the compiled meter netsim._meter is "
                             "not built, or built before decision 1006 (tile-major views): "
                             "run `pip install -e .` (scripts/setup.sh)")
        if max(n_robots, n_tiles) >= 2**31 or max_tracked >= 2**31 - 2:
            raise UsageError(f"UpdateMeter: n_robots = {n_robots}, n_tiles = {n_tiles}, "
                             f"max_tracked = {max_tracked}; the compiled meter allows < 2**31 "
                             f"each")
        ffi, lib = _meter_ffi, _meter_lib
        self._lib = lib
        # The C meter keeps the views tile-major (decision 1006); `views` stays the
        # (robots, tiles, 64) face of the same memory.
        self._views_tm = np.zeros((n_tiles, n_robots, 64), dtype=np.uint8)
        self.views = self._views_tm.transpose(1, 0, 2)
        size = lib.nm_meter_arena_bytes(n_robots, n_tiles, max_tracked)
        self._arena = np.zeros(-(-size // 8), dtype=np.uint64)
        self._m = ffi.new("nm_meter_t *")
        self._st = self._m  # the live figures (UpdateMeter's properties)
        rc = lib.nm_meter_init(self._m, n_robots, n_tiles, max_tracked,
                               ffi.from_buffer("uint8_t[]", self._views_tm),
                               ffi.from_buffer("uint64_t[]", self._arena), size)
        if rc != 0:
            raise UsageError(f"UpdateMeter: the compiled meter refused n_robots = {n_robots}, "
                             f"n_tiles = {n_tiles}, max_tracked = {max_tracked} ({rc})")
        self._tiles = ffi.new("uint32_t[]", n_tiles)
        self._null = ffi.NULL

    def _last_updates(self) -> list[int]:
        return [int(x) for x in _meter_ffi.unpack(self._m.last_update_us, self.n_robots)]

    @property
    def tracked(self) -> Mapping[int, Any]:
        """The tracked updates by number: (origin, tile, t0_us) each."""
        keys, origin, tile, t0, _rows = self._tracked_table()
        return dict(zip(keys, zip(origin.tolist(), tile.tolist(), t0.tolist(), strict=True),
                        strict=True))

    def _tracked_table(self) -> tuple[list[int], np.ndarray, np.ndarray, np.ndarray,
                                      Callable[[int, int], np.ndarray]]:
        ffi, lib, n = _meter_ffi, self._lib, int(self._m.n_tracked)
        keys = np.zeros(n, dtype=np.int64)
        slots = np.zeros(n, dtype=np.int32)
        origin = np.zeros(n, dtype=np.int64)
        tile = np.zeros(n, dtype=np.int64)
        t0 = np.zeros(n, dtype=np.int64)
        lib.nm_meter_tracked(self._m, *(ffi.from_buffer(t, a) for t, a in (
            ("int64_t[]", keys), ("int32_t[]", slots), ("int64_t[]", origin),
            ("int64_t[]", tile), ("int64_t[]", t0))))

        def rows(i: int, j: int) -> np.ndarray:
            out = np.zeros((j - i, self.n_robots), dtype=np.int64)
            part = np.ascontiguousarray(slots[i:j])
            lib.nm_meter_reach_rows(self._m, ffi.from_buffer("int32_t[]", part), j - i,
                                    ffi.from_buffer("int64_t[]", out))
            return out

        return keys.tolist(), origin, tile, t0, rows

    def _read(self, robot: int, t_us: int, tiles: Sequence[int] | None, views: bytes,
              after: bool) -> None:
        if type(views) is not bytes:  # the C call takes `const char *`: bytes only
            views = bytes(views)
        if tiles is None:
            self._check_size(views)
            rc = self._lib.nm_meter_read(self._m, robot, t_us, after, self._null, 0, views)
        else:
            k = len(tiles)
            if len(views) != k * 64:
                self._check_views(tiles, views)
            if not k:
                return
            buf = self._tiles
            buf[0:k] = tiles
            rc = self._lib.nm_meter_read(self._m, robot, t_us, after, buf, k, views)
        if rc:
            raise UsageError(f"UpdateMeter read of robot {robot} at {t_us} us: robot allowed "
                             f"0..{self.n_robots - 1}, tiles ascending in 0.."
                             f"{self.n_tiles - 1} (got {rc})")



def _nth_frame_bound(deliveries: np.ndarray, ref_us: int, needs: Sequence[int],
                     reason: Callable[[int, int, int], str]) -> tuple[float | None, str | None]:
    """Latest arrival, over robots j, of j's needs[j]-th frame heard from ref_us on (s after it).

    (None, reason(j, frames heard, frames needed)) for the first robot that heard too few.
    """
    worst_us = 0
    for j, need in enumerate(needs):
        if need == 0:
            continue
        heard = np.sort(deliveries[(deliveries[:, 1] == j) & (deliveries[:, 3] >= ref_us), 3])
        if len(heard) < need:
            return None, reason(j, len(heard), need)
        worst_us = max(worst_us, int(heard[need - 1]) - ref_us)
    return worst_us / 1e6, None


def _pct_s(values: list[int], q: float) -> float | None:
    if not values:
        return None
    if q == 100:
        return max(values) / 1e6
    return float(np.percentile(np.asarray(values, dtype=np.int64), q, method="lower")) / 1e6


def delivered_frames(packets: pd.DataFrame, receptions: pd.DataFrame) -> np.ndarray:
    """Return every delivery as rows (sender, receiver, departure_us, arrival_us).

    Departure is when the sender packed the frame (its tick: the frame's enqueue time), arrival
    when its last bit reached the receiver (start + airtime). Sorted by arrival, then ids.
    """
    if len(receptions) == 0 or len(packets) == 0:
        return np.zeros((0, 4), dtype=np.int64)
    ok = receptions[receptions["outcome"] == "delivered"]
    fid = ok["frame_id"].to_numpy(dtype=np.int64)
    p = packets.set_index("frame_id").loc[fid]
    out = np.column_stack([
        p["sender"].to_numpy(dtype=np.int64), ok["receiver"].to_numpy(dtype=np.int64),
        p["enqueue_us"].to_numpy(dtype=np.int64),
        (p["start_us"] + p["airtime_us"]).to_numpy(dtype=np.int64)])
    out = out[out[:, 0] != out[:, 1]]
    order = np.lexsort((out[:, 1], out[:, 0], out[:, 3]))
    return out[order]


def foremost_arrivals(n: int, deliveries: np.ndarray, queries: Sequence[tuple[int, int]],
                      compiled: bool | None = None) -> dict[tuple[int, int], np.ndarray]:
    """Earliest arrival at every robot of a state that robot i holds at time t (flooding).

    A journey is a chain of delivered frames, each departing (packed) no earlier than the
    previous one arrived; the source holds the state from t on, so any frame it packs at or
    after t carries it. One backward sweep answers every query: A[v] holds, for the time T
    swept down to, the earliest arrivals of journeys that start at v departing at >= T.

    Args:
        n: robots.
        deliveries: rows (sender, receiver, departure_us, arrival_us) (`delivered_frames`).
        queries: (origin, t_us) pairs.
        compiled: True: the sweep in C (`netsim._meter`, decision 0967; an error if it is not
            built); False: this function's Python loop, the reference; None: C when built.

    Returns:
        (origin, t_us) -> int64 array of n arrival times (NEVER: no journey; origin: t_us).
    """
    # Events at one time: departures first (a frame packed at T counts for a state held from
    # T), then queries, then arrivals (a later departure from the receiver may use them).
    # Sorted by (-time, -kind, index) in one lexsort (the order a sort of event tuples gives).
    m = len(deliveries)
    q_t = np.array([t for _i, t in queries], dtype=np.int64)
    times = np.concatenate([deliveries[:, 3], deliveries[:, 2], q_t]).astype(np.int64)
    kinds = np.concatenate([np.zeros(m, np.int64), np.full(m, 2, np.int64),
                            np.ones(len(q_t), np.int64)])
    index = np.concatenate([np.arange(m), np.arange(m), np.arange(len(q_t))]).astype(np.int64)
    order = np.lexsort((index, -kinds, -times))
    if compiled is None:
        # a build older than 0967 (an editable install not rebuilt since) has no sweep
        compiled = _meter_lib is not None and hasattr(_meter_lib, "nm_foremost")
    if compiled:
        return _foremost_compiled(n, deliveries, queries, times[order], kinds[order],
                                  index[order])
    ev = zip(times[order].tolist(), kinds[order].tolist(), index[order].tolist(), strict=True)
    a = np.full((n, n), NEVER, dtype=np.int64)
    pending: dict[int, np.ndarray] = {}
    out: dict[tuple[int, int], np.ndarray] = {}
    rows = deliveries.tolist()
    for t, kind, k in ev:
        if kind == 0:  # an arrival at r at t: what r can reach departing at >= t, and r itself
            _s, r, _dep, _arr = rows[k]
            v = a[r].copy()
            v[r] = t
            pending[k] = v
        elif kind == 2:
            s, r, _dep, arr = rows[k]
            v = pending.pop(k, None)
            if v is None:  # departure == arrival (zero airtime)
                v = a[r].copy()
                v[r] = arr
            np.minimum(a[s], v, out=a[s])
        else:
            i, tq = queries[k]
            v = a[i].copy()
            v[i] = tq
            out[(i, tq)] = v
    return out


def _foremost_compiled(n: int, deliveries: np.ndarray, queries: Sequence[tuple[int, int]],
                       times: np.ndarray, kinds: np.ndarray,
                       index: np.ndarray) -> dict[tuple[int, int], np.ndarray]:
    """`foremost_arrivals`' sweep in one C call, over the events it sorted."""
    if _meter_lib is None or not hasattr(_meter_lib, "nm_foremost"):
        raise UsageError("foremost_arrivals(compiled=True): the compiled meter netsim._meter "
                         "is not built, or built before nm_foremost (pip install -e . builds "
                         "it)")
    ffi = _meter_ffi
    m = len(deliveries)
    rows = np.ascontiguousarray(deliveries, dtype=np.int64).reshape(m, 4)
    # The pool holds one row per frame in flight in the sweep: arrived (swept first, being
    # later) and not yet departed; a zero-airtime frame departs first and needs none.
    is_frame = kinds != 1
    needs_slot = np.zeros(len(kinds), dtype=bool)
    needs_slot[is_frame] = (rows[:, 2] < rows[:, 3])[index[is_frame]]
    step = np.where(kinds == 0, 1, -1) * needs_slot
    slots = max(1, int(np.cumsum(step).max(initial=0)))
    q = np.array(queries, dtype=np.int64).reshape(len(queries), 2)
    a = np.full((n, n), NEVER, dtype=np.int64)
    pool = np.empty((slots, n), dtype=np.int64)
    stack = np.empty(slots, dtype=np.int64)
    slot_of = np.full(max(m, 1), -1, dtype=np.int64)
    out = np.empty((len(queries), n), dtype=np.int64)
    ev = [np.ascontiguousarray(x, dtype=np.int64) for x in (kinds, index, times)]

    def buf(x: np.ndarray) -> Any:
        return ffi.from_buffer("int64_t[]", x)

    rc = _meter_lib.nm_foremost(n, buf(rows), m, *(buf(x) for x in ev), len(ev[0]), buf(q),
                                len(queries), buf(a), buf(pool), buf(stack), slots,
                                buf(slot_of), buf(out))
    if rc != 0:
        raise UsageError(f"foremost_arrivals: a delivery or query names a robot outside "
                         f"0..{n - 1}")
    return {(int(i), int(t)): out[k] for k, (i, t) in enumerate(queries)}


class _LifetimeHops:
    """Hop counts in the contact graph of the deliveries within an update's lifetime.

    Deliveries are binned by arrival second; the graph of [t0, t1] is the union of the
    whole seconds it touches (so it may hold a few frames just outside the lifetime).

    Decision 1006: each window's graph is taken from the deliveries of its seconds (they are
    sorted by arrival, so one searchsorted finds them; no (seconds, n, n) count array) and
    its hop counts by a breadth-first search from every robot at once over the sparse
    adjacency: per level, each robot's set of sources that reached it (bits packed in
    bytes) is or-ed over its neighbours. The same counts as the matrix form kept as the
    reference (`lifetime_hops_matrix`), cached per window.
    """

    def __init__(self, n: int, deliveries: np.ndarray, end_us: int) -> None:
        self.n = n
        self.bins = end_us // 1_000_000 + 1
        d = deliveries.reshape(-1, 4)
        sec = np.minimum(d[:, 3] // 1_000_000, self.bins - 1)
        order = np.argsort(sec, kind="stable")  # already sorted by arrival: the identity
        self._sec = sec[order]
        self._pairs = d[order][:, :2]
        self.cache: dict[tuple[int, int], np.ndarray] = {}

    def window(self, a: int, b: int) -> np.ndarray:
        """Return the hop counts (n x n int64, -1: no path) of the seconds a .. b-1."""
        key = (a, b)
        dist = self.cache.get(key)
        if dist is None:
            lo, hi = np.searchsorted(self._sec, [a, b], side="left")
            dist = hop_counts(self.n, self._pairs[lo:hi])
            self.cache[key] = dist
        return dist

    def from_origin(self, origin: int, t0_us: int, t1_us: int) -> np.ndarray:
        a, b = t0_us // 1_000_000, t1_us // 1_000_000 + 1
        b = min(b, self.bins)
        return self.window(a, b)[origin]


def hop_counts(n: int, pairs: np.ndarray) -> np.ndarray:
    """Hop counts between robots in the undirected graph of `pairs` (sender, receiver) rows.

    Returns (n, n) int64: dist[s, v] the fewest edges from s to v, 0 on the diagonal, -1
    where no path. A breadth-first search from all sources at once: `seen[v]` holds the
    sources that have reached v as packed bits; level h adds, for every v, the sources
    that reached one of v's neighbours at level h-1.
    """
    dist = np.full((n, n), -1, dtype=np.int64)
    np.fill_diagonal(dist, 0)
    e = pairs.reshape(-1, 2).astype(np.int64)
    e = e[e[:, 0] != e[:, 1]]
    if not len(e) or n < 2:
        return dist
    both = np.concatenate([e, e[:, ::-1]])  # g | g.T
    key = np.unique(both[:, 0] * n + both[:, 1])
    src, dst = key // n, key % n  # sorted by src: CSR rows
    nodes, starts = np.unique(src, return_index=True)
    seen = np.packbits(np.eye(n, dtype=bool), axis=1)  # row v: sources that reached v
    front = seen.copy()  # the sources that reached v at the last level
    for h in range(1, n):
        # per node u with neighbours: the or of its neighbours' last-level sets
        got = np.bitwise_or.reduceat(front[dst], starts, axis=0)
        new = np.zeros_like(seen)
        new[nodes] = got & ~seen[nodes]
        if not new.any():
            break
        hit = np.unpackbits(new, axis=1, count=n).astype(bool)  # [v, s]
        dist.T[hit] = h
        seen |= new
        front = new
    return dist


def lifetime_hops_matrix(n: int, deliveries: np.ndarray, end_us: int, origin: int,
                         t0_us: int, t1_us: int) -> np.ndarray:
    """Return `_LifetimeHops.from_origin`'s row by the reference form (before decision 1006).

    The (seconds, n, n) delivery-count array and one dense boolean matrix product per hop.
    """
    bins = end_us // 1_000_000 + 1
    adj = np.zeros((bins + 1, n, n), dtype=np.int32)
    if len(deliveries):
        b = np.minimum(deliveries[:, 3] // 1_000_000, bins - 1)
        np.add.at(adj, (b + 1, deliveries[:, 0], deliveries[:, 1]), 1)
    cum = np.cumsum(adj, axis=0)
    a, b = t0_us // 1_000_000, t1_us // 1_000_000 + 1
    b = min(b, len(cum) - 1)
    g = (cum[b] - cum[a]) > 0
    g = g | g.T
    dist = np.full((n, n), -1, dtype=np.int64)
    reach = np.eye(n, dtype=bool)
    dist[reach] = 0
    for h in range(1, n):
        nxt = reach | ((reach.astype(np.int32) @ g.astype(np.int32)) > 0)
        new = nxt & ~reach
        if not new.any():
            break
        dist[new] = h
        reach = nxt
    return dist[origin]


class MeteredAgent:
    """An engine agent seen by an `UpdateMeter`: reads the node's view around every tick.

    Everything else is the wrapped agent's (attribute reads pass through), so the engine
    and the run builder cannot tell it apart; nothing flows back into the robot.
    """

    __slots__ = ("_agent", "_meter", "_robot", "_feed", "_reader")

    def __init__(self, agent: Any, meter: UpdateMeter, robot: int, feed: Any = None,
                 reader: int = 0) -> None:
        self._agent = agent
        self._meter = meter
        self._robot = robot
        # A netsim.metrics.feed.ChangeFeed: the meter reads only the tiles that changed
        # (decision 0910); None: the whole view around every tick.
        self._feed = feed
        self._reader = reader

    @property
    def wrapped(self) -> Any:
        """The agent this wrapper meters."""
        return self._agent

    def on_tick(self, now_us: int) -> list[bytes]:
        """Read the node's view, tick the agent, read it again."""
        feed = self._feed
        if feed is None:
            node = self._agent.node
            self._meter.before_tick(self._robot, now_us, coarse_bytes(node))
            frames: list[bytes] = self._agent.on_tick(now_us)
            self._meter.after_tick(self._robot, now_us, coarse_bytes(node))
            return frames
        robot, reader, meter = self._robot, self._reader, self._meter
        tiles, views = feed.take(reader, robot)
        meter.before_tick_changes(robot, now_us, tiles, views)
        frames = self._agent.on_tick(now_us)
        tiles, views = feed.take(reader, robot)
        meter.after_tick_changes(robot, now_us, tiles, views)
        return frames

    def on_frame(self, frame: bytes, now_us: int, rssi_dbm: float) -> None:
        """Hand a received frame to the agent."""
        self._agent.on_frame(frame, now_us, rssi_dbm)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._agent, name)
