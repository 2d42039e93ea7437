"""TFC: the tri-force frontier-cohesion controller, and the neighbour table it reads.

Each tick the controller blends three forces in the world frame into one direction:

- frontier attraction: towards a waypoint ``lookahead_cells`` along the shortest 4-connected
  path, over passable cells of the robot's merged map, to the nearest frontier cell (free with
  an unknown 4-neighbour). Passable = known free and no occupied cell in the 8-neighbourhood
  (the 50 mm body is 2.5 coarse cells across), or a frontier cell. The breadth-first search
  is bounded to ``bfs_max_cells`` and rerun only every ``replan_every_ticks`` ticks or when
  the target is no longer a frontier, which keeps it cheap on an MCU;
- repulsion from obstacles: each IR return closer than ``repulse_range_m`` pushes away along
  its beam, linearly stronger as it gets closer; neighbours closer than ``separation_m`` push
  the same way (they may be outside the IR beams);
- cohesion: when fewer than ``k_neighbours`` neighbours lie within ``cohesion_frac`` of the
  radio range, a pull towards the centroid of the nearest ``k_neighbours`` known neighbours.

The direction becomes (v, omega): ``omega = heading_gain * error`` (clamped); ``v = v_max *
max(0, cos(error)) * safety`` where the safety envelope scales speed linearly from 1 at
``safety_slow_m`` to 0 at ``safety_stop_m`` of the nearest return within 60 degrees of ahead.
A search that finds nothing through clear cells is repeated through any free cell; when
``done_after_plans`` searches in a row exhaust at least ``min_known_cells`` cells without a
frontier, exploration is done and the robot stops.

Neighbour poses come from received packet headers (``NeighbourTable``), never from the
simulator. Floats are used (the ESP32-S3 has a single-precision FPU); nothing here draws a
random number or reads a clock. The trigonometry and norms are the project's own
(``netsim_protocol.detmath``), never libm's, and every float sum is an explicit loop in a
fixed order (CPython 3.12's ``sum()`` of floats is compensated): the commands are the same
bits on every machine and interpreter, and in the C twin (firmware/src/ns_tfc.c,
ns_tfc_plan.c, ns_nbr.c; docs/decisions/0801-determinism-rule.md).
"""

from __future__ import annotations

import math
import struct
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from netsim_protocol import detmath as dm
from netsim_protocol._generated import GEOMETRY_CELL_SIZE_M
from netsim_protocol.crc import crc16
from netsim_protocol.errors import LocalProtocolError

_HEADER = struct.Struct("<BHHhhBB")  # wire v2: u16 sender_id
# Entries a NeighbourTable holds by default: the C build's NS_CFG_TFC_MAX_NEIGHBOURS
# (firmware/include/ns_config.h), so the two tables replace entries identically.
NEIGHBOUR_CAPACITY = 256


@dataclass(frozen=True, slots=True)
class TfcConfig:
    """Gains and limits of the controller (SI units).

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
        bfs_max_cells: bound of the search.
        lookahead_cells: waypoint distance along the path.
        min_known_cells: the search must reach this many cells before "no frontier" means done.
        done_after_plans: ... in this many consecutive searches.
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

    def __post_init__(self) -> None:
        positive = ("v_max_m_s", "omega_max_rad_s", "heading_gain", "repulse_range_m",
                    "separation_m", "safety_slow_m", "radio_range_m")
        for name in positive:
            v = getattr(self, name)
            if not isinstance(v, int | float) or not 0 < v <= 1e3:
                raise LocalProtocolError(f"TfcConfig.{name} must be in (0, 1000], got {v!r}")
        for name in ("w_frontier", "w_repulse", "w_separation", "w_cohesion"):
            v = getattr(self, name)
            if not isinstance(v, int | float) or not 0 <= v <= 1e3:
                raise LocalProtocolError(f"TfcConfig.{name} must be in [0, 1000], got {v!r}")
        if not 0 <= self.safety_stop_m < self.safety_slow_m:
            raise LocalProtocolError(
                f"TfcConfig.safety_stop_m must be in [0, safety_slow_m = {self.safety_slow_m}), "
                f"got {self.safety_stop_m!r}")
        if not 0 < self.cohesion_frac <= 1:
            raise LocalProtocolError(f"TfcConfig.cohesion_frac must be in (0, 1], "
                                     f"got {self.cohesion_frac!r}")
        for name, lo, hi in (("k_neighbours", 0, 254), ("replan_every_ticks", 1, 10**6),
                             ("bfs_max_cells", 1, 10**7), ("lookahead_cells", 1, 10**4),
                             ("min_known_cells", 1, 10**7), ("done_after_plans", 1, 10**6)):
            v = getattr(self, name)
            if not isinstance(v, int) or not lo <= v <= hi:
                raise LocalProtocolError(f"TfcConfig.{name} must be an int in {lo}..{hi}, "
                                         f"got {v!r}")


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


class Tfc:
    """One robot's controller: call ``command`` once per tick.

    Args:
        config: gains and limits.

    Attributes:
        done: True once exploration found no frontier left (the robot then stops).
        target: the current frontier cell (cx, cy), or None.
        searches: frontier searches run so far (to check the replanning cost).
    """

    def __init__(self, config: TfcConfig | None = None) -> None:
        self.config = config or TfcConfig()
        self.done = False
        self.target: tuple[int, int] | None = None
        self.searches = 0
        self._path: list[tuple[int, int]] = []
        self._last_plan = -(10**9)
        self._empty_plans = 0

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
        occ = np.pad(cls == 1, 1)
        near_occ = np.zeros_like(free)
        h, w = free.shape
        for dy in (0, 1, 2):
            for dx in (0, 1, 2):
                near_occ |= occ[dy:dy + h, dx:dx + w]
        unknown = np.pad(cls == 0, 1)
        near_unknown = (unknown[:-2, 1:-1] | unknown[2:, 1:-1] | unknown[1:-1, :-2]
                        | unknown[1:-1, 2:])
        return free & ~near_occ, free & near_unknown

    def plan(self, cls: np.ndarray, start: tuple[int, int]) -> None:
        """Search the nearest frontier from ``start`` (cx, cy) and keep the path to it.

        Args:
            cls: the merged classified map, int8 [cy, cx] (-1 free, 0 unknown, +1 occupied).
            start: the robot's coarse cell.
        """
        self.searches += 1
        h, w = cls.shape
        sx, sy = start
        self.target, self._path = None, []
        if not (0 <= sx < w and 0 <= sy < h):
            return
        passable_m, frontier_m = self.masks(cls)
        # The masks as flat bytes (cell cy * w + cx): a Python index per visited cell, and no
        # list of lists built for a search that mostly stops after a few hundred cells.
        frontier = frontier_m.tobytes()
        # First through cells clear of obstacles; if that finds nothing, through any free
        # cell (a gap narrower than the clearance may still lead to a frontier).
        for passable_mask in (passable_m | frontier_m, (cls == -1) | frontier_m):
            found, parent, exhausted = self._bfs(passable_mask.tobytes(), frontier,
                                                 sy * w + sx, w, h)
            if found is not None:
                break
        if found is None:
            if exhausted and len(parent) >= self.config.min_known_cells:
                self._empty_plans += 1
                self.done = self._empty_plans >= self.config.done_after_plans
            return
        self._empty_plans = 0
        start_k = sy * w + sx
        path = [found]
        node = parent[found]
        while node is not None and node != start_k:
            path.append(node)
            node = parent[node]
        path.reverse()
        self.target = (found % w, found // w)
        self._path = [(k % w, k // w) for k in path]

    def _bfs(self, passable: bytes, frontier: bytes, start: int, w: int, h: int
             ) -> tuple[int | None, dict[int, int | None], bool]:
        """Search breadth-first over flat cells k = cy * w + cx: (found, parent, exhausted)."""
        parent: dict[int, int | None] = {start: None}
        queue = deque([start])
        limit = self.config.bfs_max_cells
        last_row = (h - 1) * w
        while queue and len(parent) <= limit:
            k = queue.popleft()
            if frontier[k] and k != start:
                return k, parent, False
            cx = k % w
            # Fixed neighbour order (E, N, W, S): the same map always gives the same path.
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
        return None, parent, not queue

    def command(self, tick: int, pose_m: tuple[float, float, float],
                cls: np.ndarray, ranges_m: Sequence[float], hits: Sequence[bool],
                beam_angles_rad: Sequence[float],
                neighbours_m: Sequence[tuple[float, float]] = ()) -> tuple[float, float]:
        """Return (v_m_s, omega_rad_s) for this tick.

        Args:
            tick: tick counter (drives the replanning period).
            pose_m: the robot's pose estimate (x_m, y_m, heading_rad) in the map frame.
            cls: merged classified map, int8 [cy, cx].
            ranges_m: this tick's IR ranges (from the robot centre).
            hits: which beams returned.
            beam_angles_rad: beam directions relative to the heading.
            neighbours_m: neighbours' reported positions in the map frame, in id order.
        """
        c = self.config
        if self.done:
            return 0.0, 0.0
        x, y, th = pose_m
        start = (int(x // GEOMETRY_CELL_SIZE_M), int(y // GEOMETRY_CELL_SIZE_M))
        stale = self.target is None or not self._is_frontier(cls, *self.target)
        if tick - self._last_plan >= c.replan_every_ticks or (
                stale and tick - self._last_plan >= 2):
            self._last_plan = tick
            self.plan(cls, start)
            if self.done:
                return 0.0, 0.0
        fx_, fy_ = 0.0, 0.0
        if self._path:
            # Drop the cells already reached, then aim lookahead cells further on.
            while len(self._path) > 1 and abs(self._path[0][0] - start[0]) + abs(
                    self._path[0][1] - start[1]) <= 1:
                self._path.pop(0)
            wx, wy = self._path[min(c.lookahead_cells, len(self._path)) - 1]
            dx = (wx + 0.5) * GEOMETRY_CELL_SIZE_M - x
            dy = (wy + 0.5) * GEOMETRY_CELL_SIZE_M - y
            d = dm.hypot(dx, dy)
            if d > 1e-9:
                fx_ += c.w_frontier * dx / d
                fy_ += c.w_frontier * dy / d
        else:
            # No path yet (nothing known around): go ahead and let repulsion steer.
            sn, cn = dm.sincos(th)
            fx_ += c.w_frontier * 0.5 * cn
            fy_ += c.w_frontier * 0.5 * sn
        nearest_ahead = math.inf
        for r, hit, a in zip(ranges_m, hits, beam_angles_rad, strict=True):
            if not hit:
                continue
            if abs(_wrap(a)) <= math.pi / 3:
                nearest_ahead = min(nearest_ahead, r)
            if r < c.repulse_range_m:
                push = c.w_repulse * (c.repulse_range_m - r) / c.repulse_range_m
                sn, cn = dm.sincos(th + a)
                fx_ -= push * cn
                fy_ -= push * sn
        dists = sorted((dm.hypot(nx - x, ny - y), i) for i, (nx, ny) in
                       enumerate(neighbours_m))
        for d, i in dists:
            if d >= c.separation_m:
                break
            if d > 1e-9:
                nx, ny = neighbours_m[i]
                push = c.w_separation * (c.separation_m - d) / c.separation_m
                fx_ -= push * (nx - x) / d
                fy_ -= push * (ny - y) / d
        if c.k_neighbours and dists:
            keep = c.cohesion_frac * c.radio_range_m
            close = 0
            for d, _ in dists:
                if d <= keep:
                    close += 1
            if close < c.k_neighbours:
                nearest = dists[: c.k_neighbours]
                # The centroid by plain left-to-right additions in distance order (as the C
                # twin), never sum(): CPython 3.12+ compensates float sums.
                sx_ = 0.0
                for _, i in nearest:
                    sx_ += neighbours_m[i][0]
                sy_ = 0.0
                for _, i in nearest:
                    sy_ += neighbours_m[i][1]
                cx_ = sx_ / len(nearest)
                cy_ = sy_ / len(nearest)
                d = dm.hypot(cx_ - x, cy_ - y)
                if d > 1e-9:
                    fx_ += c.w_cohesion * (cx_ - x) / d
                    fy_ += c.w_cohesion * (cy_ - y) / d
        if dm.hypot(fx_, fy_) < 1e-9:
            return 0.0, 0.0
        err = _wrap(dm.atan2(fy_, fx_) - th)
        omega = max(-c.omega_max_rad_s, min(c.omega_max_rad_s, c.heading_gain * err))
        safety = (nearest_ahead - c.safety_stop_m) / (c.safety_slow_m - c.safety_stop_m)
        safety = max(0.0, min(1.0, safety))
        v = c.v_max_m_s * max(0.0, dm.cos(err)) * safety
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
