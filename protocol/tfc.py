"""TFC: the tri-force frontier-cohesion controller, and the neighbour table it reads.

Each tick the controller blends three forces in the world frame into one direction:

- frontier attraction: towards a waypoint ``lookahead_cells`` along the shortest 4-connected
  path, over passable cells of the robot's merged map, to the nearest frontier cell (free with
  an unknown 4-neighbour). Passable = known free and no occupied cell in the 8-neighbourhood
  (the 50 mm body is 2.5 coarse cells across), or a frontier cell. The breadth-first search
  runs under a per-tick budget (``cell_budget`` cells taken from the queue or walked back
  along the path, per tick): a search spreads over as many ticks as it needs, on the map as
  it stands at each tick, and the robot follows the previous path until it ends. A search
  starts every ``replan_every_ticks`` ticks, or after 2 when the target is no longer a
  frontier, never while one is running; one pass visits at most ``bfs_max_cells`` cells and
  holds at most ``queue_cells`` in its queue (either bound ends the pass, not exhausted);
- repulsion from obstacles: each IR return closer than ``repulse_range_m`` pushes away along
  its beam, linearly stronger as it gets closer; neighbours closer than ``separation_m`` push
  the same way (they may be outside the IR beams);
- cohesion: when fewer than ``k_neighbours`` neighbours lie within ``cohesion_frac`` of the
  radio range, a pull towards the centroid of the nearest ``k_neighbours`` known neighbours.

The direction becomes (v, omega): ``omega = heading_gain * error`` (clamped); ``v = v_max *
max(0, cos(error)) * safety`` where the safety envelope scales speed linearly from 1 at
``safety_slow_m`` to 0 at ``safety_stop_m`` of the nearest return within 60 degrees of ahead.
A pass that finds nothing through clear cells is followed by one through any free cell; when
``done_after_plans`` searches in a row exhaust at least ``min_known_cells`` cells without a
frontier, exploration is done and the robot stops. The path kept is its first
``PATH_KEEP_CELLS`` cells (the robot replans long before it walks them).

Arithmetic (decision 0890): Q16.16 integers (``netsim_protocol.fixed``) throughout, the
controller's inputs and outputs included (metres, radians, m/s, rad/s as raw int32), with
the rounding written out below and the trigonometry of ``fixed`` plus ``atan2_q`` here: the
C twin (firmware/src/ns_tfc.c, ns_tfc_plan.c, ns_nbr.c) runs the same integer operations, so
the commands are the same bits in both stacks on every machine and CPython, and an MCU
without a double-precision FPU (the ESP32-S3) computes them with no float at all.
``TfcConfig`` stays in SI floats; ``TfcConfig.q`` converts once with ``fixed.from_float``.

Neighbour poses come from received packet headers (``NeighbourTable``), never from the
simulator. Nothing here draws a random number or reads a clock.
"""

from __future__ import annotations

import math
import struct
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import chain
from typing import Any

import numpy as np
from netsim_protocol import fixed as fx
from netsim_protocol._generated import GEOMETRY_CELL_SIZE_M
from netsim_protocol.crc import crc16
from netsim_protocol.errors import LocalProtocolError

_HEADER = struct.Struct("<BHHhhBB")  # wire v2: u16 sender_id
# Entries a NeighbourTable holds by default: the C build's NS_CFG_TFC_MAX_NEIGHBOURS
# (firmware/include/ns_config.h), so the two tables replace entries identically.
NEIGHBOUR_CAPACITY = 256
#: Cells of a found path kept (the first ones from the start): NS_TFC_PATH_KEEP in ns_tfc.h.
PATH_KEEP_CELLS = 64
#: The coarse cell in whole millimetres: cell indices are exact integer quotients of it.
CELL_MM = round(GEOMETRY_CELL_SIZE_M * 1000)
assert CELL_MM / 1000 == GEOMETRY_CELL_SIZE_M, "the coarse cell is a whole number of mm"
#: |coordinate| limit of poses and neighbours, raw Q16.16 metres (16384 m): differences and
#: their squares stay within int64 in C.
COORD_LIMIT_Q = 1 << 30

_ONE = fx.ONE
_PI_3 = 68629  # round(pi / 3 * 2^16): "within 60 degrees of ahead"
# atan2 in Q2.30: atan(k / 8), k = 0..8, and the series (-1)^i / (2i + 1), i = 1..3
# (|u| <= 1/16 leaves u^9 / 9 < 2^-34), pi and pi/2; all round(value * 2^30).
_B30 = 30
_ONE30 = 1 << _B30
_ATAN_K30 = (0, 133525159, 263043837, 385227074, 497837829, 599791448, 690954054, 771837835,
             843314857)
_AT1, _AT2, _AT3 = -357913941, 214748365, -153391689
_PI30 = 3373259426
_HALF_PI30 = 1686629713


def _rdiv(n: int, d: int) -> int:
    """N / d for d > 0, rounded to nearest with ties away from zero (C: int64 magnitudes)."""
    m = (abs(n) + (d >> 1)) // d
    return m if n >= 0 else -m


def _mul30(a: int, b: int) -> int:
    """Q2.30 product, rounded as ``_rdiv`` (an exact shift of the magnitude)."""
    p = a * b
    m = (abs(p) + (1 << (_B30 - 1))) >> _B30
    return m if p >= 0 else -m


def _atan01_30(t: int) -> int:
    """Atan t for 0 <= t <= 2^30 (t in Q2.30): atan(k/8) + atan(u), u = (t - c)/(1 + t c)."""
    k = (t * 8 + (1 << (_B30 - 1))) >> _B30
    c = k << (_B30 - 3)
    u = _rdiv((t - c) << _B30, _ONE30 + _mul30(t, c))
    z = _mul30(u, u)
    poly = _AT1 + _mul30(z, _AT2 + _mul30(z, _AT3))
    return _ATAN_K30[k] + (u + _mul30(u, _mul30(z, poly)))


def atan2_q(y: int, x: int) -> int:
    """Return the angle of (x, y) (Q16.16, any int32 values) in [-PI, PI], Q16.16 radians.

    (0, 0) gives 0. Octant folding as C99's atan2 (atan2(0, x < 0) = PI), in Q2.30, then
    one rounding (ties away from zero) to Q16.16; within 2 LSB of the true angle.
    """
    ax, ay = abs(x), abs(y)
    if ay == 0:
        return fx.PI if x < 0 else 0
    if ax == 0:
        return fx.HALF_PI if y > 0 else -fx.HALF_PI
    if ay <= ax:
        a = _atan01_30(_rdiv(ay << _B30, ax))
    else:
        a = _HALF_PI30 - _atan01_30(_rdiv(ax << _B30, ay))
    if x < 0:
        a = _PI30 - a
    shift = _B30 - fx.FRAC_BITS
    m = (a + (1 << (shift - 1))) >> shift  # a >= 0 here
    return -m if y < 0 else m


def hypot_q(dx: int, dy: int) -> int:
    """floor(sqrt(dx^2 + dy^2)) of raw Q16.16 values: exact (an integer square root)."""
    return math.isqrt(dx * dx + dy * dy)


def _along(w: int, d_comp: int, d: int) -> int:
    """W * d_comp / d in Q16.16 (d > 0), one rounding: a weight along a unit vector."""
    return fx.sat(_rdiv(w * d_comp, d))


def cell_of(v_q: int) -> int:
    """Return the coarse cell index of a Q16.16 metre coordinate: floor(v / cell), exactly."""
    return (v_q * 1000) // (_ONE * CELL_MM)


def cell_centre_q(c: int) -> int:
    """Return the centre of coarse cell c as Q16.16 metres, (c + 0.5) * cell, rounded once."""
    return fx.sat(_rdiv((2 * c + 1) * CELL_MM * _ONE, 2000))


@dataclass(frozen=True, slots=True)
class TfcConfig:
    """Gains and limits of the controller (SI units; the controller runs ``q``, Q16.16).

    Attributes:
        v_max_m_s: cruise speed.
        omega_max_rad_s: turn-rate limit.
        heading_gain: omega per radian of heading error.
        w_frontier: weight of the frontier attraction.
        w_repulse: weight of obstacle repulsion.
        w_separation: weight of neighbour separation.
        w_cohesion: weight of cohesion.
        repulse_range_m: IR returns closer than this repel (from the robot centre).
        separation_m: neighbours closer than this repel.
        safety_slow_m: speed starts to drop when the nearest return ahead is closer.
        safety_stop_m: speed is zero at this range.
        radio_range_m: nominal radio range.
        cohesion_frac: keep neighbours within this fraction of the radio range.
        k_neighbours: how many neighbours to keep close.
        replan_every_ticks: frontier search period.
        bfs_max_cells: cells one search pass may visit.
        lookahead_cells: waypoint distance along the path.
        min_known_cells: the search must reach this many cells before "no frontier" means done.
        done_after_plans: ... in this many consecutive searches.
        cell_budget: search work per tick: cells taken from the queue plus path steps walked
            (decision 0891 measures the default against the tick's instruction budget).
        queue_cells: most cells a pass holds in its queue (the C scratch's ring, at most
            NS_CFG_TFC_QUEUE_CELLS).
    """

    v_max_m_s: float = 0.08
    omega_max_rad_s: float = 2.0
    heading_gain: float = 2.5
    w_frontier: float = 1.0
    w_repulse: float = 1.5
    w_separation: float = 1.0
    w_cohesion: float = 0.5
    repulse_range_m: float = 0.10
    separation_m: float = 0.12
    safety_slow_m: float = 0.12
    safety_stop_m: float = 0.045
    radio_range_m: float = 1.0
    cohesion_frac: float = 0.6
    k_neighbours: int = 1
    replan_every_ticks: int = 10
    bfs_max_cells: int = 20000
    lookahead_cells: int = 5
    min_known_cells: int = 50
    done_after_plans: int = 3
    cell_budget: int = 4000
    queue_cells: int = 1024

    def __post_init__(self) -> None:
        positive = ("v_max_m_s", "omega_max_rad_s", "heading_gain", "repulse_range_m",
                    "separation_m", "safety_slow_m", "radio_range_m")
        for name in positive:
            v = getattr(self, name)
            if not isinstance(v, int | float) or not 0 < v <= 1e3 or fx.from_float(v) <= 0:
                raise LocalProtocolError(f"TfcConfig.{name} must be in (0, 1000] and at least "
                                         f"2^-17 (Q16.16), got {v!r}")
        for name in ("w_frontier", "w_repulse", "w_separation", "w_cohesion"):
            v = getattr(self, name)
            if not isinstance(v, int | float) or not 0 <= v <= 1e3:
                raise LocalProtocolError(f"TfcConfig.{name} must be in [0, 1000], got {v!r}")
        if not (0 <= self.safety_stop_m < self.safety_slow_m
                and fx.from_float(self.safety_stop_m) < fx.from_float(self.safety_slow_m)):
            raise LocalProtocolError(
                f"TfcConfig.safety_stop_m must be in [0, safety_slow_m = {self.safety_slow_m}) "
                f"(also in Q16.16), got {self.safety_stop_m!r}")
        if not (0 < self.cohesion_frac <= 1 and fx.from_float(self.cohesion_frac) > 0):
            raise LocalProtocolError(f"TfcConfig.cohesion_frac must be in (0, 1], "
                                     f"got {self.cohesion_frac!r}")
        for name, lo, hi in (("k_neighbours", 0, 254), ("replan_every_ticks", 1, 10**6),
                             ("bfs_max_cells", 1, 10**7), ("lookahead_cells", 1, 10**4),
                             ("min_known_cells", 1, 10**7), ("done_after_plans", 1, 10**6),
                             ("cell_budget", 1, 10**7), ("queue_cells", 5, 10**7)):
            v = getattr(self, name)
            if not isinstance(v, int) or not lo <= v <= hi:
                raise LocalProtocolError(f"TfcConfig.{name} must be an int in {lo}..{hi}, "
                                         f"got {v!r}")

    @property
    def q(self) -> _QConfig:
        """The real fields as Q16.16 (``fixed.from_float``), as the C config holds them."""
        return _QConfig(*(fx.from_float(getattr(self, n)) for n in REAL_FIELDS))


#: TfcConfig's real fields, in order (the C config's ns_tfc_real_t fields).
REAL_FIELDS = ("v_max_m_s", "omega_max_rad_s", "heading_gain", "w_frontier", "w_repulse",
               "w_separation", "w_cohesion", "repulse_range_m", "separation_m",
               "safety_slow_m", "safety_stop_m", "radio_range_m", "cohesion_frac")


@dataclass(frozen=True, slots=True)
class _QConfig:
    v_max: int
    omega_max: int
    heading_gain: int
    w_frontier: int
    w_repulse: int
    w_separation: int
    w_cohesion: int
    repulse_range: int
    separation: int
    safety_slow: int
    safety_stop: int
    radio_range: int
    cohesion_frac: int


# Search phases: a pass through clear cells, a pass through any free cell, the walk back.
_CLEAR, _FREE, _TRACE = 0, 1, 2


class _Search:
    """One frontier search in progress (the C twin: ns_tfc_search_t inside ns_tfc_t)."""

    __slots__ = ("start", "phase", "queue", "parent", "found", "trace", "kept")

    def __init__(self, start: int) -> None:
        self.start = start
        self.phase = _CLEAR
        self.queue: deque[int] = deque([start])
        self.parent: dict[int, int | None] = {start: None}
        self.found = -1
        self.trace = -1
        self.kept: deque[int] = deque(maxlen=PATH_KEEP_CELLS)


class SiCommand:
    """``command_si``: a controller's ``command`` on SI floats (for tests and tools).

    The one conversion for `Tfc` and the C controller's view (`netsim.cstack.tfc.FirmwareTfc`),
    which both inherit it, so the two controllers are driven from SI inputs alike.
    """

    __slots__ = ()

    def command(self, tick: int, pose_q: tuple[int, int, int], cls: Any,
                ranges_q: Sequence[int], hits: Sequence[bool], beam_angles_q: Sequence[int],
                neighbours_q: Sequence[tuple[int, int]] = ()) -> tuple[int, int]:
        """Return (v, omega) for this tick as Q16.16 (each controller has its own)."""
        raise NotImplementedError

    def command_si(self, tick: int, pose_m: tuple[float, float, float], cls: Any,
                   ranges_m: Sequence[float], hits: Sequence[bool],
                   beam_angles_rad: Sequence[float],
                   neighbours_m: Sequence[tuple[float, float]] = ()) -> tuple[float, float]:
        """Run ``command`` on SI floats (the robot itself passes Q16.16).

        Each input goes through ``fixed.from_float``, the command back through
        ``fixed.to_float``.
        """
        f = fx.from_float
        v, omega = self.command(
            tick, (f(pose_m[0]), f(pose_m[1]), f(pose_m[2])), cls, [f(r) for r in ranges_m],
            hits, [f(a) for a in beam_angles_rad], [(f(a), f(b)) for a, b in neighbours_m])
        return fx.to_float(v), fx.to_float(omega)


class Tfc(SiCommand):
    """One robot's controller: call ``command`` once per tick.

    Args:
        config: gains and limits.

    Attributes:
        done: True once exploration found no frontier left (the robot then stops).
        target: the current frontier cell (cx, cy), or None.
        searches: frontier searches started so far (to check the replanning cost).
        search_cells: search work done so far (cells taken plus path steps walked).
        wander: True in the settle phase (the node no longer maps, so no frontier can
            resolve): no frontier goal and no stop; the robot drives ahead and repulsion,
            separation and cohesion steer it, so contacts keep changing (decision 0900).
    """

    def __init__(self, config: TfcConfig | None = None) -> None:
        self.config = config or TfcConfig()
        self._q = self.config.q
        self.wander = False
        self.done = False
        self.target: tuple[int, int] | None = None
        self.searches = 0
        self.search_cells = 0
        self._path: list[tuple[int, int]] = []
        self._last_plan = -(10**9)
        self._empty_plans = 0
        self._search: _Search | None = None
        self._w = 0

    @property
    def searching(self) -> bool:
        """True while a search is spread over ticks (the previous path is followed)."""
        return self._search is not None

    @staticmethod
    def _is_frontier(cls: np.ndarray, cx: int, cy: int) -> bool:
        h, w = cls.shape
        if cls[cy, cx] != -1:
            return False
        for nx, ny in ((cx + 1, cy), (cx - 1, cy), (cx, cy + 1), (cx, cy - 1)):
            if 0 <= nx < w and 0 <= ny < h and cls[ny, nx] == 0:
                return True
        return False

    @staticmethod
    def masks(cls: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return (passable, frontier) bool masks of a classified map [cy, cx]."""
        free = cls == -1
        h, w = free.shape
        # Zero-padded copies written into preallocated arrays: np.pad's generic path costs
        # more than the comparisons here (decision 0996: speed only, the same booleans).
        occ = np.zeros((h + 2, w + 2), dtype=bool)
        np.equal(cls, 1, out=occ[1:-1, 1:-1])
        near_occ = np.zeros_like(free)
        for dy in (0, 1, 2):
            for dx in (0, 1, 2):
                near_occ |= occ[dy:dy + h, dx:dx + w]
        unknown = np.zeros((h + 2, w + 2), dtype=bool)
        np.equal(cls, 0, out=unknown[1:-1, 1:-1])
        near_unknown = (unknown[:-2, 1:-1] | unknown[2:, 1:-1] | unknown[1:-1, :-2]
                        | unknown[1:-1, 2:])
        return free & ~near_occ, free & near_unknown

    def plan(self, cls: np.ndarray, start: tuple[int, int]) -> None:
        """Run one whole search from ``start`` (cx, cy) now, without a budget.

        Args:
            cls: the merged classified map, int8 [cy, cx] (-1 free, 0 unknown, +1 occupied).
            start: the robot's coarse cell.
        """
        self._begin(cls, start)
        while self._search is not None:
            self._step(cls, 1 << 62)

    def _begin(self, cls: np.ndarray, start: tuple[int, int]) -> None:
        """Start a search (counted); one starting off the map ends at once, finding nothing."""
        self.searches += 1
        h, w = cls.shape
        sx, sy = start
        if not (0 <= sx < w and 0 <= sy < h):
            self._search = None
            self.target, self._path = None, []
            return
        self._w = w
        self._search = _Search(sy * w + sx)

    def _step(self, cls: np.ndarray, budget: int) -> None:
        """Advance the search by at most ``budget`` units on this tick's map."""
        s = self._search
        assert s is not None
        h, w = cls.shape
        if w != self._w:  # not the map it started on: it ends, finding nothing (as in C)
            self._search = None
            self.target, self._path = None, []
            return
        c = self.config
        passable_m, frontier_m = self.masks(cls)
        frontier = frontier_m.tobytes()
        passable = ((passable_m | frontier_m) if s.phase == _CLEAR
                    else ((cls == -1) | frontier_m)).tobytes()
        spent = 0
        last_row = (h - 1) * w
        queue, parent = s.queue, s.parent
        limit, cap = c.bfs_max_cells, c.queue_cells
        while spent < budget:
            if s.phase == _TRACE:
                k = s.trace
                if k == s.start:
                    self._finish(s, True)
                    break
                s.kept.append(k)
                nxt = parent[k]
                assert nxt is not None
                s.trace = nxt
                spent += 1
                continue
            if not queue or len(parent) > limit or len(queue) > cap:
                exhausted = not queue
                if s.phase == _CLEAR:
                    s.phase = _FREE
                    s.queue = queue = deque([s.start])
                    s.parent = parent = {s.start: None}
                    passable = ((cls == -1) | frontier_m).tobytes()
                    spent += 1
                    continue
                self._finish(s, False, exhausted=exhausted, visited=len(parent))
                break
            k = queue.popleft()
            spent += 1
            if frontier[k] and k != s.start:
                s.found = s.trace = k
                s.phase = _TRACE
                continue
            cx = k % w
            # Fixed neighbour order (E, N, W, S): the same map always gives the same path.
            # A queue past queue_cells ends the pass at its next step (the C ring is full).
            if cx + 1 < w:
                n = k + 1
                if passable[n] and n not in parent:
                    parent[n] = k
                    queue.append(n)
            if k < last_row:
                n = k + w
                if passable[n] and n not in parent:
                    parent[n] = k
                    queue.append(n)
            if cx > 0:
                n = k - 1
                if passable[n] and n not in parent:
                    parent[n] = k
                    queue.append(n)
            if k >= w:
                n = k - w
                if passable[n] and n not in parent:
                    parent[n] = k
                    queue.append(n)
        self.search_cells += spent

    def _finish(self, s: _Search, found: bool, exhausted: bool = False,
                visited: int = 0) -> None:
        """End the search: take its path and target, or count an empty plan."""
        self._search = None
        w = self._w
        if not found:
            self.target, self._path = None, []
            if exhausted and visited >= self.config.min_known_cells:
                self._empty_plans += 1
                self.done = self._empty_plans >= self.config.done_after_plans
            return
        self._empty_plans = 0
        self.target = (s.found % w, s.found // w)
        self._path = [(k % w, k // w) for k in reversed(s.kept)]

    def command(self, tick: int, pose_q: tuple[int, int, int], cls: np.ndarray,
                ranges_q: Sequence[int], hits: Sequence[bool], beam_angles_q: Sequence[int],
                neighbours_q: Sequence[tuple[int, int]] = ()) -> tuple[int, int]:
        """Return (v, omega) for this tick as Q16.16 m/s and rad/s.

        Args:
            tick: tick counter (drives the replanning period).
            pose_q: the robot's pose estimate (x, y in Q16.16 metres, heading in Q16.16
                radians) in the map frame; |x|, |y| < COORD_LIMIT_Q.
            cls: merged classified map, int8 [cy, cx].
            ranges_q: this tick's IR ranges (from the robot centre), Q16.16 metres, >= 0.
            hits: which beams returned.
            beam_angles_q: beam directions relative to the heading, Q16.16 radians.
            neighbours_q: neighbours' reported positions in the map frame (Q16.16 metres),
                in id order.

        Raises:
            LocalProtocolError: a coordinate beyond COORD_LIMIT_Q or a negative range (what
                the C twin refuses with NS_ERR_ARG).
        """
        c = self.config
        q = self._q
        x, y, th = pose_q
        # One C-level pass (max of abs) decides that every coordinate is in range; only a
        # bad one takes the loop that names it (decision 0996: speed only).
        if max(abs(x), abs(y), *map(abs, chain.from_iterable(neighbours_q))) >= COORD_LIMIT_Q:
            for v in (x, y, *(p for nb in neighbours_q for p in nb)):
                if not -COORD_LIMIT_Q < v < COORD_LIMIT_Q:
                    raise LocalProtocolError(f"Tfc.command: coordinate {v} beyond +-2^30 "
                                             f"(Q16.16 metres)")
        if any(r < 0 for r in ranges_q):
            raise LocalProtocolError("Tfc.command: ranges_q must be >= 0")
        wander = self.wander
        if self.done and not wander:
            return 0, 0
        th = fx.wrap_angle(th)
        start = (cell_of(x), cell_of(y))
        if not wander:
            stale = self.target is None or not self._is_frontier(cls, *self.target)
            if self._search is None and (tick - self._last_plan >= c.replan_every_ticks or (
                    stale and tick - self._last_plan >= 2)):
                self._last_plan = tick
                self._begin(cls, start)
            if self._search is not None:
                self._step(cls, c.cell_budget)
            if self.done:
                return 0, 0
        fx_, fy_ = 0, 0
        if self._path and not wander:
            # Drop the cells already reached, then aim lookahead cells further on.
            while len(self._path) > 1 and abs(self._path[0][0] - start[0]) + abs(
                    self._path[0][1] - start[1]) <= 1:
                self._path.pop(0)
            wx, wy = self._path[min(c.lookahead_cells, len(self._path)) - 1]
            dx = cell_centre_q(wx) - x
            dy = cell_centre_q(wy) - y
            d = hypot_q(dx, dy)
            if d > 0:
                fx_ = fx.add(fx_, _along(q.w_frontier, dx, d))
                fy_ = fx.add(fy_, _along(q.w_frontier, dy, d))
        else:
            # No path yet (nothing known around), or wandering: go ahead and let repulsion
            # steer.
            half = fx.mul(q.w_frontier, fx.HALF)
            fx_ = fx.add(fx_, fx.mul(half, fx.cos(th)))
            fy_ = fx.add(fy_, fx.mul(half, fx.sin(th)))
        nearest_ahead: int | None = None
        for r, hit, a in zip(ranges_q, hits, beam_angles_q, strict=True):
            if not hit:
                continue
            if abs(fx.wrap_angle(a)) <= _PI_3 and (nearest_ahead is None or r < nearest_ahead):
                nearest_ahead = r
            if r < q.repulse_range:
                push = _rdiv(q.w_repulse * (q.repulse_range - r), q.repulse_range)
                ang = th + fx.wrap_angle(a)  # within +-2 PI: sin and cos wrap it
                fx_ = fx.sub(fx_, fx.mul(push, fx.cos(ang)))
                fy_ = fx.sub(fy_, fx.mul(push, fx.sin(ang)))
        dists = sorted((hypot_q(nx - x, ny - y), i) for i, (nx, ny) in enumerate(neighbours_q))
        for d, i in dists:
            if d >= q.separation:
                break
            if d > 0:
                nx, ny = neighbours_q[i]
                push = _rdiv(q.w_separation * (q.separation - d), q.separation)
                fx_ = fx.sub(fx_, _along(push, nx - x, d))
                fy_ = fx.sub(fy_, _along(push, ny - y, d))
        if c.k_neighbours and dists:
            keep = fx.mul(q.cohesion_frac, q.radio_range)
            close = 0
            for d, _ in dists:
                if d <= keep:
                    close += 1
            if close < c.k_neighbours:
                nearest = dists[: c.k_neighbours]
                n = len(nearest)
                sx_ = sum(neighbours_q[i][0] for _, i in nearest)  # int sum
                sy_ = sum(neighbours_q[i][1] for _, i in nearest)  # int sum
                dx = _rdiv(sx_, n) - x
                dy = _rdiv(sy_, n) - y
                d = hypot_q(dx, dy)
                if d > 0:
                    fx_ = fx.add(fx_, _along(q.w_cohesion, dx, d))
                    fy_ = fx.add(fy_, _along(q.w_cohesion, dy, d))
        if fx_ == 0 and fy_ == 0:
            return 0, 0
        err = fx.wrap_angle(atan2_q(fy_, fx_) - th)
        omega = max(-q.omega_max, min(q.omega_max, fx.mul(q.heading_gain, err)))
        if nearest_ahead is None:
            safety = _ONE
        else:
            safety = fx.div(nearest_ahead - q.safety_stop, q.safety_slow - q.safety_stop)
            safety = max(0, min(_ONE, safety))
        v = fx.mul(fx.mul(q.v_max, max(0, fx.cos(err))), safety)
        return v, omega

class NeighbourTable:
    """The latest pose heard from each sender (packet headers), for at most `capacity` senders.

    The C twin is a fixed array (decision 0812).

    When a sender not in a full table is heard, the entry heard longest ago (largest
    now_ms - heard_ms; ties: the largest id) is replaced. With at most `capacity` other
    robots nothing is ever replaced.

    Args:
        own_id: this robot's id (its own frames are ignored).
        max_age_ms: entries older than this are not reported.
        capacity: most senders held, 1..65535 (NS_CFG_TFC_MAX_NEIGHBOURS for the C twin).
    """

    def __init__(self, own_id: int, max_age_ms: int = 2000,
                 capacity: int = NEIGHBOUR_CAPACITY) -> None:
        if not isinstance(max_age_ms, int) or not 1 <= max_age_ms <= 10**9:
            raise LocalProtocolError(f"max_age_ms must be an int in 1..10^9, got {max_age_ms!r}")
        if type(capacity) is not int or not 1 <= capacity <= 0xFFFF:
            raise LocalProtocolError(f"capacity must be an int in 1..65535, got {capacity!r}")
        self.own_id = own_id
        self.max_age_ms = max_age_ms
        self.capacity = capacity
        self._latest: dict[int, tuple[int, int, int, int]] = {}

    def note(self, sender_id: int, x_cm: int, y_cm: int, heading: int, now_ms: int) -> None:
        """Record a pose heard from ``sender_id`` at ``now_ms`` (replacing as the class says)."""
        if sender_id == self.own_id:
            return
        latest = self._latest
        if sender_id not in latest and len(latest) >= self.capacity:
            victim = max(latest, key=lambda s: (now_ms - latest[s][3], s))
            del latest[victim]
        latest[sender_id] = (x_cm, y_cm, heading, now_ms)

    def note_frame(self, frame: bytes, now_ms: int) -> bool:
        """Record the sender's pose from a raw frame's header; False if the frame is bad.

        Only the length and the CRC trailer are checked here: the node validates the rest,
        and a corrupted header cannot pass the CRC.
        """
        if len(frame) < _HEADER.size + 2:
            return False
        if crc16(bytes(frame[:-2])) != int.from_bytes(frame[-2:], "little"):
            return False
        _, sender, _, x_cm, y_cm, heading, _ = _HEADER.unpack_from(frame, 0)
        if sender == 0xFFFF:  # the reserved sender id
            return False
        self.note(sender, x_cm, y_cm, heading, now_ms)
        return True

    def positions_cm(self, now_ms: int) -> list[tuple[int, int, int]]:
        """Return (sender_id, x_cm, y_cm) of fresh entries, in id order."""
        return [(sid, e[0], e[1]) for sid, e in sorted(self._latest.items())
                if now_ms - e[3] <= self.max_age_ms]
