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
                 "_power_mw")

    def __init__(
        self, rx: np.ndarray, rssi_dbm: np.ndarray, p_ok: np.ndarray | None, cs: np.ndarray
    ) -> None:
        self.rx = rx.astype(np.int64)
        self.rssi_dbm = rssi_dbm.astype(np.float64)
        self.p_ok = p_ok
        self.cs = cs.astype(np.int64)
        self.rx_list: list[int] = self.rx.tolist()
        self.rssi_list: list[float] = self.rssi_dbm.tolist()
        self.p_ok_list: list[float] | None = None if p_ok is None else p_ok.tolist()
        self.cs_list: list[int] = self.cs.tolist()
        self._power_mw: list[float] | None = None

    def power_mw_list(self) -> list[float]:
        """Return each receiver's reported RSSI in mW (on first use: only capture needs it)."""
        if self._power_mw is None:
            self._power_mw = dbm_to_mw(self.rssi_dbm).tolist()
        return self._power_mw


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
        self._cache: dict[int, LinkSet] = {}
        self._index: GridIndex | None = None
        self._index_pos: np.ndarray | None = None
        self.index_builds = 0

    def links(self, sender: int, now_us: int) -> LinkSet:
        """Return the sender's link set at the current geometry (cached per version)."""
        v = self.geometry.version
        if v != self._version:
            self._version = v
            self._cache.clear()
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
                self._cache = self._compute_all()
                return self._cache[sender]
            ls = self._compute(sender)
            self._cache[sender] = ls
        return ls

    # Up to this many stations the unit-disk sets of all senders come from one all-pairs
    # pass per geometry version (N^2 distances: 65 k at 254 robots); above, per sender from
    # the grid index.
    BATCH_MAX_STATIONS = 1024

    def _compute_all(self) -> dict[int, LinkSet]:
        """Every sender's `_compute` for a `UnitDisk` model, from all pairs at once.

        The grid index only narrows `_compute`'s candidates to a superset of everyone in
        reach (see `links`), so all pairs within reach, in ascending receiver id, are the
        same sets; distances, RSSI and wall counts take the same floating-point operations
        per pair (`WallRaster.cells_crossed_rows`).
        """
        m = self.model
        assert isinstance(m, UnitDisk)
        pos = self.geometry.positions_m()
        n = len(pos)
        cs_r = m.cs_range_m if m.cs_range_m is not None else m.range_m
        # d[s, j] as _compute has it: hypot(pos[j] - pos[s]).
        d = dnp.hypot(pos[None, :, 0] - pos[:, None, 0], pos[None, :, 1] - pos[:, None, 1])
        keep = d <= max(m.range_m, cs_r)
        np.fill_diagonal(keep, False)
        snd, rcv = np.nonzero(keep)  # sender-major, receivers ascending within a sender
        dd = d[snd, rcv]
        walls = self.geometry.walls
        if walls is not None and len(snd):
            far = np.zeros(n)
            np.maximum.at(far, snd, dd)
            samples = WallRaster.samples_for(far[snd], walls.resolution_m)
            clear = walls.cells_crossed_rows(pos[snd], pos[rcv], samples) == 0
            snd, rcv, dd = snd[clear], rcv[clear], dd[clear]
        rssi = -40.0 - 20.0 * dnp.log10(np.maximum(dd, 0.1))
        rx_m = dd <= m.range_m
        cs_m = dd <= cs_r
        bounds = np.searchsorted(snd, np.arange(n + 1))
        out: dict[int, LinkSet] = {}
        for s in range(n):
            a, b = int(bounds[s]), int(bounds[s + 1])
            c, r, x, y = rcv[a:b], rssi[a:b], rx_m[a:b], cs_m[a:b]
            out[s] = _linkset(c[x], r[x], None, c[y])
        return out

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


def _linkset(rx: np.ndarray, rssi: np.ndarray, p_ok: np.ndarray | None, cs: np.ndarray) -> LinkSet:
    # The model's exact RSSI chose p_ok and cs; the radio reports it quantised.
    return LinkSet(rx, quantise_rssi(rssi), p_ok, cs)


class LinkProvider(Protocol):
    """Anything that gives a sender's `LinkSet` at a time."""

    def links(self, sender: int, now_us: int) -> LinkSet:
        """Return the sender's reach now."""
        ...
