"""Link sets: who can hear a sender, at what RSSI, with what decode probability.

A link provider turns the geometry (or a scripted schedule: `netsim.engine.connectivity`)
into, for one sender, a `LinkSet`:

- `rx`: the stations the frame reaches with any energy (they are the ones whose receptions it
  can collide with), in ascending id order;
- `rssi_dbm`: the received power at each of them, as the radio reports it (quantised);
- `p_ok`: the probability each of them decodes the frame when nothing else interferes (None
  means 1 everywhere);
- `cs`: the stations that sense the channel busy while the frame is on air.

`GeometricLinks` computes them from positions with a loss model of `netsim.engine.loss`, and
caches them per geometry version.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from netsim.engine import detmath_np as dnp
from netsim.engine.geometry import GeometryProvider, GridIndex, WallRaster
from netsim.engine.loss import LogDistance, UnitDisk, dbm_to_mw, pair_normals, quantise_rssi


class LinkSet:
    """One sender's reach (see the module docstring), as arrays and as plain lists.

    The medium walks the lists (faster than numpy at a few receivers per frame); the arrays
    are for vectorised consumers.
    """

    __slots__ = ("rx", "rssi_dbm", "p_ok", "cs", "rx_list", "rssi_list", "p_ok_list", "cs_list",
                 "_power_mw", "_c")

    def __init__(
        self, rx: np.ndarray, rssi_dbm: np.ndarray, p_ok: np.ndarray | None, cs: np.ndarray,
        lists: tuple[list[int], list[float], list[int]] | None = None,
    ) -> None:
        # With `lists` (rx, rssi and cs as lists), the arrays are a `LinkTable`'s rows: int64 /
        # float64 views kept as they are, the lists slices of ones converted for all senders.
        own = lists is None
        self.rx = rx.astype(np.int64, copy=own)
        self.rssi_dbm = rssi_dbm.astype(np.float64, copy=own)
        self.p_ok = p_ok
        self.cs = cs.astype(np.int64, copy=own)
        if lists is None:
            lists = (self.rx.tolist(), self.rssi_dbm.tolist(), self.cs.tolist())
        self.rx_list: list[int] = lists[0]
        self.rssi_list: list[float] = lists[1]
        self.p_ok_list: list[float] | None = None if p_ok is None else p_ok.tolist()
        self.cs_list: list[int] = lists[2]
        self._power_mw: list[float] | None = None
        # The compiled medium's C views of rx, p_ok and cs (netsim.engine.medium.CMedium).
        self._c: tuple | None = None

    def power_mw_list(self) -> list[float]:
        """Return each receiver's reported RSSI in mW (on first use: only capture needs it)."""
        if self._power_mw is None:
            self._power_mw = dbm_to_mw(self.rssi_dbm).tolist()
        return self._power_mw


class LinkTable:
    """Every sender's unit-disk set at one geometry version, as sender-major arrays.

    `GeometricLinks._compute_all` fills it in one vectorised pass; a sender's `LinkSet` is
    made from its rows only when asked for (`get`, `[s]`), as views of the arrays and slices
    of the lists converted once for all senders (decision 1009).

    Args:
        n: stations.
        snd: sender of each pair in reach (ascending), with rcv (ascending within a sender),
            its quantised RSSI q_rssi, and the masks rx_m (decodes) and cs_m (senses).
    """

    __slots__ = ("n", "_rx", "_rssi", "_cs", "_rx_list", "_rssi_list", "_cs_list", "_rx_at",
                 "_cs_at", "_sets")

    def __init__(self, n: int, snd: np.ndarray, rcv: np.ndarray, q_rssi: np.ndarray,
                 rx_m: np.ndarray, cs_m: np.ndarray) -> None:
        self.n = n
        rcv = rcv.astype(np.int64, copy=False)
        q_rssi = q_rssi.astype(np.float64, copy=False)
        self._rx = rcv[rx_m]
        self._rssi = q_rssi[rx_m]
        self._cs = rcv[cs_m]
        self._rx_list: list[int] = self._rx.tolist()
        self._rssi_list: list[float] = self._rssi.tolist()
        self._cs_list: list[int] = self._cs.tolist()
        senders = np.arange(n + 1)
        self._rx_at: list[int] = np.searchsorted(snd[rx_m], senders).tolist()
        self._cs_at: list[int] = np.searchsorted(snd[cs_m], senders).tolist()
        self._sets: list[LinkSet | None] = [None] * n

    def get(self, s: int) -> LinkSet | None:
        """Return sender s's set (made on first use), None for a sender out of range."""
        if not (0 <= s < self.n):
            return None
        ls = self._sets[s]
        if ls is None:
            a, b = self._rx_at[s], self._rx_at[s + 1]
            c, d = self._cs_at[s], self._cs_at[s + 1]
            ls = LinkSet(self._rx[a:b], self._rssi[a:b], None, self._cs[c:d],
                         (self._rx_list[a:b], self._rssi_list[a:b], self._cs_list[c:d]))
            self._sets[s] = ls
        return ls

    def __getitem__(self, s: int) -> LinkSet:
        ls = self.get(s)
        if ls is None:
            raise KeyError(s)
        return ls

    def __len__(self) -> int:
        return self.n


class GeometricLinks:
    """Link sets computed from geometry with a unit-disk or log-distance model.

    Args:
        model: `UnitDisk` or `LogDistance`.
        geometry: the positions provider.
        shadow_rng: generator whose first draw keys the per-pair shadowing hash.
    """

    def __init__(
        self,
        model: UnitDisk | LogDistance,
        geometry: GeometryProvider,
        shadow_rng: np.random.Generator,
    ) -> None:
        self.model = model
        self.geometry = geometry
        n = len(geometry.positions_m())
        self.n = n
        # Shadowing is a pure function of (key, unordered pair): O(1) memory at any N, and
        # symmetric by construction.
        self._shadow_key = int(shadow_rng.integers(0, 2**63))
        self._sigma_db = model.sigma_db if isinstance(model, LogDistance) else 0.0
        if isinstance(model, UnitDisk):
            self._reach_m = max(model.range_m, model.cs_range_m or model.range_m)
        else:
            self._reach_m = model.max_range_m()
        # The grid's cells are wider than the reach by a slack, so the index stays a valid
        # superset of everyone's neighbours until some station has moved slack / 2 since it
        # was built: moving robots rebuild it every few seconds, not every world step.
        self._slack_m = max(0.25, 0.1 * self._reach_m)
        self._version: int | None = None
        # Per geometry version: the batched table, or the per-sender sets made so far.
        self._cache: dict[int, LinkSet] | LinkTable = {}
        self._index: GridIndex | None = None
        self._index_pos: np.ndarray | None = None
        self.index_builds = 0

    def links(self, sender: int, now_us: int) -> LinkSet:
        """Return the sender's link set at the current geometry (cached per version)."""
        v = self.geometry.version
        if v != self._version:
            self._version = v
            self._cache = {}
            pos = self.geometry.positions_m()
            if self._index is None or self._index_pos is None or len(pos) != len(self._index_pos):
                moved = np.inf
            else:
                moved = float(np.max(np.abs(pos - self._index_pos)))
            if moved > 0.5 * self._slack_m / np.sqrt(2.0):
                self._index = GridIndex(pos, self._reach_m + self._slack_m)
                self._index_pos = pos.copy()
                self.index_builds += 1
        ls = self._cache.get(sender)
        if ls is None:
            if isinstance(self.model, UnitDisk) and self.n <= self.BATCH_MAX_STATIONS:
                # In a swarm every station sends about once per geometry version: work out
                # every sender's set in one vectorised pass (identical to _compute's).
                table = self._compute_all()
                self._cache = table
                return table[sender]
            ls = self._compute(sender)
            assert isinstance(self._cache, dict)  # a table holds every sender
            self._cache[sender] = ls
        return ls

    # Up to this many stations the unit-disk sets of all senders come from one all-pairs
    # pass per geometry version (N^2 distances: 65 k at 254 robots); above, per sender from
    # the grid index.
    BATCH_MAX_STATIONS = 1024

    def _compute_all(self) -> LinkTable:
        """Every sender's `_compute` for a `UnitDisk` model, from all pairs at once.

        The grid index only narrows `_compute`'s candidates to a superset of everyone in
        reach (see `links`), so all pairs within reach, in ascending receiver id, are the
        same sets; distances, RSSI and wall counts take the same floating-point operations
        per pair (`WallRaster.cells_crossed_rows`). The sets come as one `LinkTable`.
        """
        m = self.model
        assert isinstance(m, UnitDisk)
        pos = self.geometry.positions_m()
        n = len(pos)
        cs_r = m.cs_range_m if m.cs_range_m is not None else m.range_m
        # Sender-major, receivers ascending within a sender; dd as _compute has it.
        snd, rcv, dd = directed_pairs_within(pos, max(m.range_m, cs_r))
        walls = self.geometry.walls
        if walls is not None and len(snd):
            # Each sender's farthest pair: a max over its run of rows (exact in any order).
            starts = np.flatnonzero(np.r_[True, snd[1:] != snd[:-1]])
            far = np.maximum.reduceat(dd, starts)
            far_of_pair = np.repeat(far, np.diff(np.r_[starts, len(snd)]))
            samples = WallRaster.samples_for(far_of_pair, walls.resolution_m)
            clear = walls.cells_crossed_rows(pos[snd], pos[rcv], samples) == 0
            snd, rcv, dd = snd[clear], rcv[clear], dd[clear]
        rssi = -40.0 - 20.0 * dnp.log10(np.maximum(dd, 0.1))
        # quantise_rssi is elementwise: once for every pair, the bits of once per sender.
        return LinkTable(n, snd, rcv, quantise_rssi(rssi), dd <= m.range_m, dd <= cs_r)

    def _compute(self, s: int) -> LinkSet:
        assert self._index is not None
        pos = self.geometry.positions_m()
        cand = self._index.candidates(s)
        cand = cand[cand != s]
        d = dnp.hypot(pos[cand, 0] - pos[s, 0], pos[cand, 1] - pos[s, 1])
        walls = self.geometry.walls
        m = self.model
        if isinstance(m, UnitDisk):
            cs_r = m.cs_range_m if m.cs_range_m is not None else m.range_m
            keep = d <= max(m.range_m, cs_r)
            cand, d = cand[keep], d[keep]
            if walls is not None and len(cand):
                clear = walls.cells_crossed(pos[s], pos[cand]) == 0
                cand, d = cand[clear], d[clear]
            rssi = -40.0 - 20.0 * dnp.log10(np.maximum(d, 0.1))
            rx_m = d <= m.range_m
            return _linkset(cand[rx_m], rssi[rx_m], None, cand[d <= cs_r])
        pl = m.pl_d0_db + 10.0 * m.exponent * dnp.log10(np.maximum(d, 0.01) / m.d0_m)
        if self._sigma_db > 0 and len(cand):
            z = pair_normals(self._shadow_key, s, cand)
            pl = pl + np.clip(z, -3.0, 3.0) * self._sigma_db
        if walls is not None and len(cand):
            pl = pl + m.wall_db_per_cell * walls.cells_crossed(pos[s], pos[cand])
            if m.wall_db_per_wall:
                pl = pl + m.wall_db_per_wall * walls.walls_crossed(pos[s], pos[cand])
        rssi = m.tx_power_dbm - pl
        heard = rssi >= m.floor_dbm
        cand, rssi = cand[heard], rssi[heard]
        p_ok = 1.0 / (1.0 + dnp.exp(-(rssi - m.per50_dbm) / m.per_width_db))
        return _linkset(cand, rssi, p_ok, cand[rssi >= m.cs_threshold_dbm])


# Up to this many stations the pairs come from the N x N matrix (a few ms at most); above,
# from the sweep (measured: 1000 robots in a cluster 18 ms against 31, spread out 1.1 ms
# against 28; 160 in a cluster 2.1 against 0.5).
PAIRS_MATRIX_MAX = 400


def directed_pairs_within(pos: np.ndarray, reach_m: float
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every ordered pair (s, j), s != j, with hypot(pos[j] - pos[s]) <= reach_m.

    Returns (senders, receivers, distances), sender-major and receivers ascending within a
    sender, each distance `dnp.hypot(pos[j] - pos[s])`: what `np.nonzero` of the all-pairs
    distance matrix gives. Above PAIRS_MATRIX_MAX stations the pairs come from a sweep along
    x instead, with the same pairs, order and bits (decision 0917).
    """
    if len(pos) <= PAIRS_MATRIX_MAX:
        return _pairs_matrix(pos, reach_m)
    return _pairs_sweep(pos, reach_m)


def _pairs_matrix(pos: np.ndarray, reach_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    # d[s, j] = hypot(pos[j] - pos[s]); np.nonzero walks it sender-major.
    d = dnp.hypot(pos[None, :, 0] - pos[:, None, 0], pos[None, :, 1] - pos[:, None, 1])
    keep = d <= reach_m
    np.fill_diagonal(keep, False)
    snd, rcv = np.nonzero(keep)
    return snd, rcv, d[snd, rcv]


def _pairs_sweep(pos: np.ndarray, reach_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    # Candidates: pairs whose x differ by at most the reach, widened by a margin far above the
    # rounding of a distance (no pair with a computed d <= reach is missed); O(N x candidates).
    n = len(pos)
    empty = np.zeros(0, dtype=np.int64)
    if n < 2:
        return empty, empty, np.zeros(0)
    order = np.argsort(pos[:, 0], kind="stable")
    xs = pos[order, 0]
    window = reach_m * (1.0 + 1e-9) + 1e-12
    hi = np.searchsorted(xs, xs + window, side="right")
    counts = np.maximum(hi - np.arange(n) - 1, 0)
    total = int(counts.sum())
    if total == 0:
        return empty, empty, np.zeros(0)
    first = np.repeat(np.arange(n), counts)
    starts = np.cumsum(counts) - counts
    second = first + 1 + (np.arange(total) - np.repeat(starts, counts))
    a, b = order[first], order[second]
    # One distance per unordered pair: IEEE subtraction is exactly antisymmetric and
    # (-x) * (-x) == x * x, so hypot(pos[b] - pos[a]) is hypot(pos[a] - pos[b]) bit for bit.
    d = dnp.hypot(pos[b, 0] - pos[a, 0], pos[b, 1] - pos[a, 1])
    keep = d <= reach_m
    a, b, d = a[keep], b[keep], d[keep]
    snd = np.concatenate([a, b])
    rcv = np.concatenate([b, a])
    dd = np.concatenate([d, d])
    o = np.argsort(snd * n + rcv)  # unique keys: any sort gives the one order
    return snd[o], rcv[o], dd[o]


def _linkset(rx: np.ndarray, rssi: np.ndarray, p_ok: np.ndarray | None, cs: np.ndarray) -> LinkSet:
    # The model's exact RSSI chose p_ok and cs; the radio reports it quantised.
    return LinkSet(rx, quantise_rssi(rssi), p_ok, cs)


class LinkProvider(Protocol):
    """Anything that gives a sender's `LinkSet` at a time."""

    def links(self, sender: int, now_us: int) -> LinkSet:
        """Return the sender's reach now."""
        ...
