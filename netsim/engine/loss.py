"""Loss and link models: who can hear a sender, at what RSSI, with what decode probability.

A link model turns the geometry (or a scripted schedule) into, for one sender, a `LinkSet`:

- `rx`: the stations the frame reaches with any energy (they are the ones whose receptions it
  can collide with), in ascending id order;
- `rssi_dbm`: the received power at each of them;
- `p_ok`: the probability each of them decodes the frame when nothing else interferes (None
  means 1 everywhere);
- `cs`: the stations that sense the channel busy while the frame is on air.

Models (parameters and their sources: docs/decisions/0203-loss-models.md):

- `UnitDisk`: everyone within `range_m` decodes, carrier sense within `cs_range_m`; a wall cell
  on the line of sight cuts the link. The RSSI is informational only (free-space-like slope).
- `LogDistance`: PL(d) = PL(d0) + 10 n log10(d / d0) + X_sigma + walls x wall_db_per_cell;
  X_sigma is log-normal shadowing drawn once per unordered pair (slow fading, symmetric,
  clipped at +-3 sigma); PER(rssi) = 1 / (1 + exp((rssi - per50_dbm) / per_width_db)) is a
  logistic curve around the sensitivity. Stations under `floor_dbm` get no energy at all.
- `GilbertElliott` (applied on top of either): a two-state chain per directed link, stepped
  once per frame sent on that link; the bad state loses the frame (`burst_loss`).
- `Scheduled` (in connectivity.py) overrides the geometry with a scripted contact schedule.

RSSI is reported the way a radio reports it, quantised (`RSSI_STEP_DB`, a quarter dB): the
decode probability and carrier sense use the model's exact value, the receivers, the capture
rule and the trace see the reported one. Every logarithm, exponential and distance here is the
project's own (`netsim.engine.detmath_np`): the same bits on every CPU
(docs/decisions/0802-deterministic-world-and-draws.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from netsim_protocol import detmath

from netsim.engine import detmath_np as dnp
from netsim.engine.draws import TWO_PI
from netsim.errors import UsageError

# The RSSI step a receiver reports, in dB (docs/decisions/0802): a power of two, so each
# reported value is exact and rounding to it is exact arithmetic.
RSSI_STEP_DB = 0.25
LN10 = 2.302585092994046  # ln 10 rounded to double


@dataclass(frozen=True, eq=False)
class WallRaster:
    """Wall cells for line-of-sight attenuation.

    Attributes:
        walls: bool array, shape (rows, cols); walls[iy, ix] covers x in
            [origin_x + ix * res, origin_x + (ix + 1) * res), likewise y.
        resolution_m: side of one raster cell.
        origin_m: world coordinates of the corner of cell (0, 0).
    """

    walls: np.ndarray
    resolution_m: float
    origin_m: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        if self.walls.ndim != 2 or self.walls.dtype != np.bool_:
            raise UsageError("walls must be a 2-D bool array")
        if not self.resolution_m > 0:
            raise UsageError(f"resolution_m must be > 0, got {self.resolution_m}")

    def cells_crossed(self, p0: np.ndarray, pts: np.ndarray) -> np.ndarray:
        """Count the distinct wall cells on each segment p0 -> pts[i].

        Sampled every half cell along each segment, so a segment that only clips a wall
        cell's corner by less than half a cell may miss it (documented approximation).
        """
        if len(pts) == 0:
            return np.zeros(0, dtype=np.int64)
        d = dnp.hypot(pts[:, 0] - p0[0], pts[:, 1] - p0[1])
        m = max(2, int(math.ceil(float(d.max()) / (0.5 * self.resolution_m))) + 1)
        t = np.linspace(0.0, 1.0, m)
        xs = p0[0] + t[None, :] * (pts[:, 0:1] - p0[0])
        ys = p0[1] + t[None, :] * (pts[:, 1:2] - p0[1])
        return self._walls_sampled(xs, ys)

    def _walls_sampled(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """Count, per row of sample points (xs, ys in metres), the distinct wall cells hit."""
        ix = np.floor((xs - self.origin_m[0]) / self.resolution_m).astype(np.int64)
        iy = np.floor((ys - self.origin_m[1]) / self.resolution_m).astype(np.int64)
        rows, cols = self.walls.shape
        inside = (ix >= 0) & (ix < cols) & (iy >= 0) & (iy < rows)
        wall = np.zeros_like(inside)
        wall[inside] = self.walls[iy[inside], ix[inside]]
        cell = iy * cols + ix
        new = np.ones_like(inside)
        new[:, 1:] = cell[:, 1:] != cell[:, :-1]
        return (wall & new).sum(axis=1)

    # Pieces of a segment whose bounding boxes clear it of walls (see cells_crossed_rows).
    BOX_PIECES = 8

    def _summed_area(self) -> np.ndarray:
        # (rows + 1, cols + 1) prefix sums of the wall cells, built on first use and kept
        # (the raster is frozen: its walls never change).
        sat = self.__dict__.get("_sat")
        if sat is None:
            sat = np.zeros((self.walls.shape[0] + 1, self.walls.shape[1] + 1), dtype=np.int64)
            sat[1:, 1:] = self.walls.astype(np.int64).cumsum(axis=0).cumsum(axis=1)
            object.__setattr__(self, "_sat", sat)
        return sat

    @staticmethod
    def samples_for(d_max_m: np.ndarray, resolution_m: float) -> np.ndarray:
        """Return the samples per segment `cells_crossed` takes when the farthest is d_max_m."""
        return np.maximum(2, np.ceil(d_max_m / (0.5 * resolution_m)).astype(np.int64) + 1)

    def cells_crossed_rows(self, p0: np.ndarray, pts: np.ndarray,
                           samples: np.ndarray) -> np.ndarray:
        """`cells_crossed` of many senders at once: row k is segment p0[k] -> pts[k].

        Row k is sampled at `samples[k]` points, the count `cells_crossed(p0[k], P)` would
        take for that row's sender with its whole target set P (`samples_for` of the
        farthest target), and goes through the same floating-point operations, so each row's
        count is the per-sender call's, bit for bit. Rows are grouped by sample count: one
        numpy pass per distinct count instead of one per sender.
        """
        out = np.zeros(len(pts), dtype=np.int64)
        if len(pts) == 0:
            return out
        ox, oy = self.origin_m
        res = self.resolution_m
        rows, cols = self.walls.shape
        # Only a segment with a wall cell near it can count one. The segment is cut into
        # BOX_PIECES pieces and each piece's bounding box (one cell wider on each side: a
        # sample within rounding of the line can fall in the next cell) is looked up in a
        # summed-area table, O(1) per piece; a segment whose boxes hold no wall counts 0.
        sat = self._summed_area()
        frac = np.arange(self.BOX_PIECES + 1) / self.BOX_PIECES
        bx = np.floor((p0[:, 0:1] + frac[None, :] * (pts[:, 0:1] - p0[:, 0:1]) - ox) / res)
        by = np.floor((p0[:, 1:2] + frac[None, :] * (pts[:, 1:2] - p0[:, 1:2]) - oy) / res)
        x0 = np.clip(np.minimum(bx[:, :-1], bx[:, 1:]) - 1, 0, cols).astype(np.int64)
        x1 = np.clip(np.maximum(bx[:, :-1], bx[:, 1:]) + 2, 0, cols).astype(np.int64)
        y0 = np.clip(np.minimum(by[:, :-1], by[:, 1:]) - 1, 0, rows).astype(np.int64)
        y1 = np.clip(np.maximum(by[:, :-1], by[:, 1:]) + 2, 0, rows).astype(np.int64)
        boxed = sat[y1, x1] - sat[y0, x1] - sat[y1, x0] + sat[y0, x0]
        maybe = (boxed > 0).any(axis=1)
        for m in np.unique(samples[maybe]).tolist():
            sel = np.flatnonzero(maybe & (samples == m))
            t = np.linspace(0.0, 1.0, m)
            x0, y0 = p0[sel, 0:1], p0[sel, 1:2]
            xs = x0 + t[None, :] * (pts[sel, 0:1] - x0)
            ys = y0 + t[None, :] * (pts[sel, 1:2] - y0)
            out[sel] = self._walls_sampled(xs, ys)
        return out


class GeometryProvider(Protocol):
    """What the medium asks the world for.

    `positions_m()` returns an (N, 2) float array in metres (row = station id); `version`
    changes whenever the positions change (the medium caches link sets per version);
    `walls` is an optional `WallRaster`.
    """

    @property
    def version(self) -> int:
        """A number that changes whenever the positions change."""
        ...

    @property
    def walls(self) -> WallRaster | None:
        """Wall raster for line-of-sight attenuation, or None."""
        ...

    def positions_m(self) -> np.ndarray:
        """Return the current positions, shape (N, 2), metres."""
        ...


class ArrayGeometry:
    """A geometry provider over one positions array; `set_positions` bumps the version.

    Args:
        positions_m: (N, 2) array in metres.
        walls: optional wall raster.
    """

    def __init__(self, positions_m: np.ndarray, walls: WallRaster | None = None) -> None:
        pos = np.asarray(positions_m, dtype=np.float64)
        if pos.ndim != 2 or pos.shape[1] != 2 or len(pos) < 1:
            raise UsageError(f"positions_m must have shape (N, 2) with N >= 1, got {pos.shape}")
        self._pos = pos.copy()
        self._walls = walls
        self._version = 0

    @property
    def version(self) -> int:
        """Bumped by every `set_positions`."""
        return self._version

    @property
    def walls(self) -> WallRaster | None:
        """The wall raster, if any."""
        return self._walls

    def positions_m(self) -> np.ndarray:
        """Return the current positions (do not modify the returned array)."""
        return self._pos

    def set_positions(self, positions_m: np.ndarray) -> None:
        """Replace every position (same N) and bump the version."""
        pos = np.asarray(positions_m, dtype=np.float64)
        if pos.shape != self._pos.shape:
            raise UsageError(f"positions_m must keep shape {self._pos.shape}, got {pos.shape}")
        self._pos = pos.copy()
        self._version += 1


StaticGeometry = ArrayGeometry


@dataclass(frozen=True, slots=True)
class UnitDisk:
    """Everyone within `range_m` hears the frame perfectly; walls cut links.

    Attributes:
        range_m: decode (and interference) range.
        cs_range_m: carrier-sense range; None means `range_m`.
    """

    range_m: float = 10.0
    cs_range_m: float | None = None

    def __post_init__(self) -> None:
        if not (self.range_m > 0 and math.isfinite(self.range_m)):
            raise UsageError(f"range_m must be a finite number > 0, got {self.range_m}")
        if self.cs_range_m is not None and not (
            self.cs_range_m > 0 and math.isfinite(self.cs_range_m)
        ):
            raise UsageError(f"cs_range_m must be a finite number > 0, got {self.cs_range_m}")


@dataclass(frozen=True, slots=True)
class LogDistance:
    """Log-distance path loss with log-normal shadowing and a logistic PER curve.

    Defaults are placeholders for a 2.4 GHz indoor link between small robots (see the
    decision note): 0 dBm TX, free-space 40.05 dB at 1 m, exponent 3, sigma 4 dB, 50 % PER at
    -94 dBm with a 1 dB logistic width, energy floor -104 dBm, carrier sense at -94 dBm and
    3 dB per wall cell.
    """

    tx_power_dbm: float = 0.0
    pl_d0_db: float = 40.05
    d0_m: float = 1.0
    exponent: float = 3.0
    sigma_db: float = 4.0
    per50_dbm: float = -94.0
    per_width_db: float = 1.0
    floor_dbm: float = -104.0
    cs_threshold_dbm: float = -94.0
    wall_db_per_cell: float = 3.0

    def __post_init__(self) -> None:
        checks = (
            ("d0_m", self.d0_m > 0),
            ("exponent", 1.0 <= self.exponent <= 8.0),
            ("sigma_db", 0.0 <= self.sigma_db <= 20.0),
            ("per_width_db", self.per_width_db > 0),
            ("wall_db_per_cell", self.wall_db_per_cell >= 0),
        )
        for name, ok in checks:
            if not ok:
                raise UsageError(
                    f"{name} out of range (d0_m > 0, exponent 1..8, sigma_db 0..20, "
                    f"per_width_db > 0, wall_db_per_cell >= 0): got {getattr(self, name)}"
                )

    def max_range_m(self) -> float:
        """Distance beyond which even +3 sigma shadowing stays under the energy floor."""
        budget_db = self.tx_power_dbm - self.floor_dbm - self.pl_d0_db + 3.0 * self.sigma_db
        # 10**x as exp(x ln 10) with the project's exp: a bound (3 sigma margin), not a value.
        return self.d0_m * detmath.exp(budget_db / (10.0 * self.exponent) * LN10)


@dataclass(frozen=True, slots=True)
class GilbertElliott:
    """Two-state burst loss per directed link, stepped once per frame on the link.

    Attributes:
        p: probability good -> bad per step.
        r: probability bad -> good per step.
    """

    p: float
    r: float

    def __post_init__(self) -> None:
        for name in ("p", "r"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise UsageError(f"Gilbert-Elliott {name} must be in [0, 1], got {v}")
        if self.p + self.r <= 0:
            raise UsageError("Gilbert-Elliott p + r must be > 0")


class LinkSet:
    """One sender's reach (see the module docstring), as arrays and as plain lists.

    The medium walks the lists (faster than numpy at a few receivers per frame); the arrays
    are for vectorised consumers.
    """

    __slots__ = ("rx", "rssi_dbm", "p_ok", "cs", "rx_list", "rssi_list", "p_ok_list", "cs_list")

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


class GridIndex:
    """Uniform-grid spatial hash of positions: neighbour candidates in O(local density).

    Args:
        pos: (N, 2) positions.
        cell_m: grid cell side (>= the largest range queried).
    """

    def __init__(self, pos: np.ndarray, cell_m: float) -> None:
        self.cell_m = cell_m
        cxy = np.floor(pos / cell_m).astype(np.int64)
        self._cxy = cxy
        keys = cxy[:, 0] * 1_000_003 + cxy[:, 1]
        order = np.argsort(keys, kind="stable")
        sk = keys[order]
        uniq, starts = np.unique(sk, return_index=True)
        ends = np.append(starts[1:], len(sk))
        self._order = order
        self._cells = {
            int(k): (int(s), int(e)) for k, s, e in zip(uniq.tolist(), starts, ends, strict=True)
        }

    def candidates(self, i: int) -> np.ndarray:
        """Ids in the 3 x 3 cells around station i (including i), ascending."""
        cx, cy = int(self._cxy[i, 0]), int(self._cxy[i, 1])
        parts = []
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                se = self._cells.get((cx + dx) * 1_000_003 + (cy + dy))
                if se is not None:
                    parts.append(self._order[se[0] : se[1]])
        out = np.concatenate(parts)
        out.sort()
        return out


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
        rssi = m.tx_power_dbm - pl
        heard = rssi >= m.floor_dbm
        cand, rssi = cand[heard], rssi[heard]
        p_ok = 1.0 / (1.0 + dnp.exp(-(rssi - m.per50_dbm) / m.per_width_db))
        return _linkset(cand, rssi, p_ok, cand[rssi >= m.cs_threshold_dbm])


def quantise_rssi(rssi_dbm: np.ndarray) -> np.ndarray:
    """Round to the reported step, RSSI_STEP_DB (ties to even; every step is an exact double)."""
    return np.rint(rssi_dbm * (1.0 / RSSI_STEP_DB)) * RSSI_STEP_DB


def _linkset(rx: np.ndarray, rssi: np.ndarray, p_ok: np.ndarray | None, cs: np.ndarray) -> LinkSet:
    # The model's exact RSSI chose p_ok and cs; the radio reports it quantised.
    return LinkSet(rx, quantise_rssi(rssi), p_ok, cs)


_M64 = np.uint64(0xFFFFFFFFFFFFFFFF)
_TWO_M53 = math.ldexp(1.0, -53)  # exact: 53 hash bits -> [0, 1)


def _splitmix64(x: np.ndarray) -> np.ndarray:
    # SplitMix64 finaliser (Steele, Lea, Flood 2014): a bijective 64-bit mixer.
    x = x + np.uint64(0x9E3779B97F4A7C15)
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


def pair_normals(key: int, i: int, others: np.ndarray) -> np.ndarray:
    """Return one standard normal per unordered pair (i, others[k]), fixed by `key`.

    Symmetric (pair (i, j) and (j, i) give the same value), deterministic, O(1) memory:
    two SplitMix64 outputs of the pair's id become two uniforms, then Box-Muller (with the
    project's log and cos).
    """
    j = np.asarray(others, dtype=np.uint64)
    a = np.minimum(j, np.uint64(i))
    b = np.maximum(j, np.uint64(i))
    with np.errstate(over="ignore"):
        base = _splitmix64(((a << np.uint64(32)) | b) ^ np.uint64(key))
        h1 = _splitmix64(base)
        h2 = _splitmix64(h1)
    u1 = ((h1 >> np.uint64(11)).astype(np.float64) + 0.5) * _TWO_M53
    u2 = (h2 >> np.uint64(11)).astype(np.float64) * _TWO_M53
    return np.sqrt(-2.0 * dnp.log(u1)) * dnp.cos(TWO_PI * u2)


class LinkProvider(Protocol):
    """Anything that gives a sender's `LinkSet` at a time."""

    def links(self, sender: int, now_us: int) -> LinkSet:
        """Return the sender's reach now."""
        ...
