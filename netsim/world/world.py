"""The ground-truth world: robot bodies, kinematics, collisions, odometry, gyro and IR.

``World`` owns the truth (arena raster, true poses and velocities) and the sensor models. Each
noisy component draws from its own stream of the run's ``netsim.engine.rng.Streams``
(categories ODOMETRY and GYRO, drawn vectorised over all robots in ``step``, and IR, one stream
per robot, so robot i's readings do not depend on how often other robots scan). The robots'
estimates never come from here except through ``odometry``, ``gyro`` and ``scan``.

Models (defaults in ``BodyConfig`` and ``SensorConfig``, each documented there):
- unicycle kinematics, speed, turn-rate and acceleration limits; a 50 mm disc body;
- a step that would overlap a wall or another robot is refused: the robot keeps its position
  (it may still turn), its speed drops to 0 and one collision is counted on the onset;
- wheel odometry: true wheel travel with multiplicative Gaussian noise, occasional slip
  (the wheels over-report) and, when a collision blocks the robot, the commanded travel
  (the wheels spin on the spot);
- gyro: true rate + a bias that random-walks + white noise, integrated over the step;
- IR: B radial beams from the robot centre, an exact grid traversal (Amanatides-Woo) against
  the wall raster plus ray-disc tests against the other bodies, Gaussian range noise,
  dropouts (a dropped beam reads max range, no hit) and, when ``specular_p`` > 0, specular
  outliers (a hit read too long: uniform between its range and max range).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from netsim.engine import detmath_np as dnp
from netsim.engine import draws
from netsim.engine.rng import GYRO, IR, ODOMETRY, PLACEMENT, SPECULAR, Streams, as_streams
from netsim.errors import Limit, UsageError, check_arg, check_limits
from netsim.world.arena import Arena

try:  # the world's compiled ray casts (decision 0995); absent: the numpy loops below
    from netsim._world import ffi as _cw_ffi
    from netsim._world import lib as _cw_lib
except ImportError:  # pragma: no cover - a tree without its build
    _cw_ffi = None
    _cw_lib = None

CONTACT_HYSTERESIS_M = 0.005
# Scans' worth of IR uniforms each robot draws at once (8 beams: 16 per scan, 8 KiB a robot).
IR_BLOCK_SCANS = 64


# The world's scalar arguments (its configurations keep their rows in LIMITS).
_N_ROBOTS = Limit(("n_robots",), 1, 10_000)
_DT_S = Limit(("dt_s",), 1e-6, 1.0)


@dataclass(frozen=True, slots=True)
class BodyConfig:
    """A differential-drive robot body.

    Attributes:
        radius_m: body radius (the paper's robots are 50 mm across).
        wheel_base_m: distance between the wheels (odometry model).
        max_speed_m_s: forward/backward speed limit.
        max_turn_rate_rad_s: turn-rate limit.
        max_accel_m_s2: linear acceleration limit.
        max_angular_accel_rad_s2: angular acceleration limit.
    """

    radius_m: float = 0.025
    wheel_base_m: float = 0.04
    max_speed_m_s: float = 0.10
    max_turn_rate_rad_s: float = 2.0
    max_accel_m_s2: float = 0.5
    max_angular_accel_rad_s2: float = 10.0

    LIMITS: ClassVar[tuple[Limit, ...]] = (
        Limit(("radius_m",), 0.001, 1.0),
        Limit(("wheel_base_m",), 0.001, 2.0),
        Limit(("max_speed_m_s",), 0.0, 5.0),
        Limit(("max_turn_rate_rad_s",), 0.0, 50.0),
        Limit(("max_accel_m_s2",), 0.0, 100.0),
        Limit(("max_angular_accel_rad_s2",), 0.0, 1000.0),
    )

    def __post_init__(self) -> None:
        check_limits(self, self.LIMITS, "body.")


@dataclass(frozen=True, slots=True)
class SensorConfig:
    """Noise and geometry of the odometry, gyro and IR array.

    Attributes:
        beams: IR beams, evenly spaced, beam 0 straight ahead, counter-clockwise.
        max_range_m: IR range; beyond it a beam reads max range with no hit.
        range_noise_sd_m: Gaussian range noise.
        dropout_p: probability a beam returns nothing (reads max range, no hit).
        specular_p: probability that a beam which hits returns a specular outlier instead of
            its range: the beam glances off a shiny surface and comes back by a longer,
            mirrored path, so it reads a range drawn uniformly between its own (noisy) range
            and max range, and still counts as a hit (decision 0920). Drawn from its own
            per-robot stream (SPECULAR, robot) after the noise and dropouts, and only when
            specular_p > 0, so runs without outliers keep their bits.
        odom_noise_frac: relative Gaussian error of each wheel's travel.
        slip_p: probability per step and wheel that it slips.
        slip_frac: a slipping wheel over-reports its travel by this fraction.
        gyro_noise_sd_rad_s: white rate noise of the mean rate over one 50 ms step. The
            default is a consumer MEMS gyro's rate noise density with a 2x margin for motor
            vibration: 0.01 deg/s/sqrt(Hz) (MPU-6050 typical 0.005) over a 50 ms mean,
            0.01 / sqrt(0.05) = 0.045 deg/s = 0.0008 rad/s (decision 0405).
        gyro_bias_sd_rad_s: spread of the turn-on bias (robots calibrate it at start-up).
        gyro_bias_walk_rad_s2: bias random walk, per sqrt(second) (1e-5: the bias moves by
            about 8e-5 rad/s, 16 deg/h, in a minute, a MEMS gyro's bias instability class).
    """

    beams: int = 8
    max_range_m: float = 0.30
    range_noise_sd_m: float = 0.005
    dropout_p: float = 0.02
    specular_p: float = 0.0
    odom_noise_frac: float = 0.02
    slip_p: float = 0.01
    slip_frac: float = 0.3
    gyro_noise_sd_rad_s: float = 0.0008
    gyro_bias_sd_rad_s: float = 0.005
    gyro_bias_walk_rad_s2: float = 0.00001

    # beams is not required to be an int here: the scenario's schema checks that (as before).
    LIMITS: ClassVar[tuple[Limit, ...]] = (
        Limit(("beams",), 1, 360),
        Limit(("max_range_m",), 0.01, 10.0),
        Limit(("range_noise_sd_m", "dropout_p", "specular_p", "odom_noise_frac", "slip_p"),
              0.0, 1.0),
        Limit(("slip_frac", "gyro_noise_sd_rad_s", "gyro_bias_sd_rad_s",
               "gyro_bias_walk_rad_s2"), 0.0, 10.0),
    )

    def __post_init__(self) -> None:
        check_limits(self, self.LIMITS, "sensor.")

    def beam_angles_rad(self) -> np.ndarray:
        """Beam directions relative to the heading."""
        return np.arange(self.beams) * (2 * math.pi / self.beams)


@functools.lru_cache(maxsize=16)
def _disc_offsets(radius_m: float, res: float) -> tuple[np.ndarray, np.ndarray, int]:
    # Cached: every physics step asks for the same two radii (read-only arrays).
    k = int(math.ceil(radius_m / res)) + 1
    rng = np.arange(-k, k + 1)
    grid_x, grid_y = np.meshgrid(rng, rng)
    dx, dy = grid_x.ravel(), grid_y.ravel()
    dx.flags.writeable = False
    dy.flags.writeable = False
    return dx, dy, k


def _directions(angle: np.ndarray, direction: tuple[np.ndarray, np.ndarray] | None
                ) -> tuple[np.ndarray, np.ndarray]:
    """Return each ray's unit direction (dx, dy), flat: as given, or from detmath_np."""
    if direction is not None:
        return np.asarray(direction[0]).ravel(), np.asarray(direction[1]).ravel()
    dy, dx = dnp.sincos(angle)
    return dx.ravel(), dy.ravel()


def grid_raycast(blocked: np.ndarray, res: float, origin: tuple[float, float],
                 ox: np.ndarray, oy: np.ndarray, angle: np.ndarray,
                 max_range_m: float | np.ndarray,
                 direction: tuple[np.ndarray, np.ndarray] | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Exact grid traversal of many rays against a boolean raster (vectorised).

    Args:
        blocked: bool raster (ny, nx); cells outside it count as blocked.
        res: cell side in metres.
        origin: world (x, y) of the raster's lower-left corner.
        ox: ray origins x (metres), any shape.
        oy: ray origins y, same shape.
        angle: ray directions (radians), same shape.
        max_range_m: rays stop here (a scalar, or one value per ray).
        direction: optional (cos, sin) of ``angle``, same shape, when the caller has them
            (the world builds them by angle addition); default ``detmath_np.sincos(angle)``.

    Returns:
        (range_m, hit): distance to the first blocked cell's boundary (max_range_m when none
        within range) and whether one was found.
    """
    shape = ox.shape
    px = ((ox - origin[0]) / res).ravel()
    py = ((oy - origin[1]) / res).ravel()
    dx, dy = _directions(angle, direction)
    ix = np.floor(px).astype(np.int64)
    iy = np.floor(py).astype(np.int64)
    with np.errstate(divide="ignore", invalid="ignore"):
        step_x = np.where(dx > 0, 1, -1)
        step_y = np.where(dy > 0, 1, -1)
        t_delta_x = np.where(dx != 0, np.abs(1.0 / dx), np.inf)
        t_delta_y = np.where(dy != 0, np.abs(1.0 / dy), np.inf)
        t_max_x = np.where(dx > 0, (ix + 1 - px) / dx,
                           np.where(dx < 0, (ix - px) / dx, np.inf))
        t_max_y = np.where(dy > 0, (iy + 1 - py) / dy,
                           np.where(dy < 0, (iy - py) / dy, np.inf))
    limit = np.broadcast_to(np.asarray(max_range_m, dtype=float) / res, shape).ravel()
    # Each iteration crosses one cell boundary; a ray crosses at most about 2 * limit + 2.
    n_iter = int(2 * float(np.max(limit, initial=0.0))) + 4
    out_t, hit = _traverse(blocked, ix, iy, t_max_x, t_max_y, t_delta_x, t_delta_y, step_x,
                           step_y, limit, n_iter)
    return (out_t * res).reshape(shape), hit.reshape(shape)


def _traverse_np(blocked: np.ndarray, ix: np.ndarray, iy: np.ndarray, t_max_x: np.ndarray,
                 t_max_y: np.ndarray, t_delta_x: np.ndarray, t_delta_y: np.ndarray,
                 step_x: np.ndarray, step_y: np.ndarray, limit: np.ndarray, n_iter: int
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Run the grid traversal's loop over all rays at once (the reference of `nw_traverse`).

    Flat per-ray arrays: the start cell, next crossings, steps and limit (cells); ix, iy and
    t_max_x/y are changed in place. Returns (t in cells, hit).
    """
    ny, nx = blocked.shape
    out_t = limit.copy()
    hit = np.zeros(limit.shape, dtype=bool)
    active = np.arange(limit.size)
    for _ in range(n_iter):
        if active.size == 0:
            break
        use_x = t_max_x[active] < t_max_y[active]
        t = np.where(use_x, t_max_x[active], t_max_y[active])
        ix[active] += np.where(use_x, step_x[active], 0)
        iy[active] += np.where(use_x, 0, step_y[active])
        t_max_x[active] += np.where(use_x, t_delta_x[active], 0)
        t_max_y[active] += np.where(use_x, 0, t_delta_y[active])
        cx, cy = ix[active], iy[active]
        inside = (cx >= 0) & (cx < nx) & (cy >= 0) & (cy < ny)
        occ = ~inside
        occ[inside] = blocked[cy[inside], cx[inside]]
        beyond = t > limit[active]
        stop_hit = occ & ~beyond
        out_t[active[stop_hit]] = t[stop_hit]
        hit[active[stop_hit]] = True
        active = active[~(stop_hit | beyond)]
    return out_t, hit


def _traverse_c(blocked: np.ndarray, ix: np.ndarray, iy: np.ndarray, t_max_x: np.ndarray,
                t_max_y: np.ndarray, t_delta_x: np.ndarray, t_delta_y: np.ndarray,
                step_x: np.ndarray, step_y: np.ndarray, limit: np.ndarray, n_iter: int
                ) -> tuple[np.ndarray, np.ndarray]:
    """`_traverse_np` in C (netsim._world's `nw_traverse`): the same bits, ray by ray."""
    assert _cw_ffi is not None and _cw_lib is not None  # only called when built
    ny, nx = blocked.shape
    n = limit.size
    grid = np.ascontiguousarray(blocked, dtype=bool).view(np.uint8)
    ints = [np.ascontiguousarray(a, dtype=np.int64) for a in (ix, iy, step_x, step_y)]
    reals = [np.ascontiguousarray(a, dtype=np.float64)
             for a in (t_max_x, t_max_y, t_delta_x, t_delta_y, limit)]
    out_t = np.empty(n)
    hit = np.empty(n, dtype=np.uint8)
    fb = _cw_ffi.from_buffer
    _cw_lib.nw_traverse(fb("uint8_t[]", grid), nx, ny, n,
                        fb("int64_t[]", ints[0]), fb("int64_t[]", ints[1]),
                        fb("double[]", reals[0]), fb("double[]", reals[1]),
                        fb("double[]", reals[2]), fb("double[]", reals[3]),
                        fb("int64_t[]", ints[2]), fb("int64_t[]", ints[3]),
                        fb("double[]", reals[4]), n_iter, fb("double[]", out_t),
                        fb("uint8_t[]", hit))
    return out_t, hit.view(bool)


def _skip_np(clearance: np.ndarray, px: np.ndarray, py: np.ndarray, dx: np.ndarray,
             dy: np.ndarray, limit: float) -> np.ndarray:
    """Make `skip_raycast`'s free-space jumps, all rays at once (the reference of `nw_skip`)."""
    ny, nx = clearance.shape
    t = np.zeros(px.size)
    active = np.arange(px.size)
    while active.size:
        ix = np.floor(px[active] + t[active] * dx[active]).astype(np.int64)
        iy = np.floor(py[active] + t[active] * dy[active]).astype(np.int64)
        inside = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
        k = np.zeros(active.size, dtype=np.int64)
        k[inside] = clearance[iy[inside], ix[inside]]
        go = k >= 3
        t[active[go]] += k[go] - 1.001
        active = active[go & (t[active] < limit)]
    return t


def _skip_c(clearance: np.ndarray, px: np.ndarray, py: np.ndarray, dx: np.ndarray,
            dy: np.ndarray, limit: float) -> np.ndarray:
    """`_skip_np` in C (netsim._world's `nw_skip`): the same bits, ray by ray."""
    assert _cw_ffi is not None and _cw_lib is not None  # only called when built
    ny, nx = clearance.shape
    grid = np.ascontiguousarray(clearance, dtype=np.int64)
    reals = [np.ascontiguousarray(a, dtype=np.float64) for a in (px, py, dx, dy)]
    t = np.empty(px.size)
    fb = _cw_ffi.from_buffer
    _cw_lib.nw_skip(fb("int64_t[]", grid), nx, ny, px.size, fb("double[]", reals[0]),
                    fb("double[]", reals[1]), fb("double[]", reals[2]),
                    fb("double[]", reals[3]), float(limit), fb("double[]", t))
    return t


# The compiled loops when netsim._world is built (pip install -e .), else the numpy ones:
# the same results bit for bit (tests/netsim/world/test_ray_compiled.py; decision 0995).
_traverse = _traverse_c if _cw_lib is not None else _traverse_np
_skip = _skip_c if _cw_lib is not None else _skip_np


def chebyshev_clearance(blocked: np.ndarray, cap: int) -> np.ndarray:
    """Return the Chebyshev distance (cells) from each cell to the nearest blocked one, capped.

    Cells outside the raster count as blocked. Built once per world by repeated 3 x 3
    dilation.
    """
    ny, nx = blocked.shape
    dist = np.full((ny, nx), cap, dtype=np.int64)
    cur = blocked.copy()
    dist[cur] = 0
    for k in range(1, cap):
        pad = np.pad(cur, 1, constant_values=True)
        grown = np.zeros_like(cur)
        for dy in (0, 1, 2):
            for dx in (0, 1, 2):
                grown |= pad[dy:dy + ny, dx:dx + nx]
        dist[grown & ~cur] = k
        cur = grown
        if cur.all():
            break
    return dist


def skip_raycast(blocked: np.ndarray, clearance: np.ndarray, res: float,
                 origin: tuple[float, float], ox: np.ndarray, oy: np.ndarray,
                 angle: np.ndarray, max_range_m: float,
                 direction: tuple[np.ndarray, np.ndarray] | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Cast rays like ``grid_raycast`` (same result), faster in open space.

    First the ray jumps through provably free space: from a cell whose Chebyshev clearance
    is k >= 3, every cell within a step shorter than k - 1 cells is free (a step of d moves
    each cell index by at most floor(d) + 1 < k). Then the exact traversal finishes the ray
    from where the jumps stopped, so hits and ranges are those of the plain traversal.
    """
    shape = ox.shape
    px = ((ox - origin[0]) / res).ravel()
    py = ((oy - origin[1]) / res).ravel()
    dx, dy = _directions(angle, direction)
    limit = max_range_m / res
    t = _skip(clearance, px, py, dx, dy, limit)
    t = np.minimum(t, limit)
    sx = ox.ravel() + t * res * dx
    sy = oy.ravel() + t * res * dy
    rest_m, hit = grid_raycast(blocked, res, origin, sx, sy, angle.ravel(),
                               np.maximum(max_range_m - t * res, 0.0), direction=(dx, dy))
    total = np.where(hit, t * res + rest_m, max_range_m)
    return total.reshape(shape), hit.reshape(shape)


def place_robots(arena: Arena, n_robots: int, seed: int | Streams,
                 body: BodyConfig | None = None, spacing_m: float = 0.08,
                 centre_m: tuple[float, float] | None = None) -> np.ndarray:
    """Deploy robots as a compact cluster: lattice spots nearest a centre, random headings.

    Args:
        arena: where to place them.
        n_robots: how many (1-10000).
        seed: the run's seed or its ``Streams`` (the headings come from category PLACEMENT).
        body: body size (clearance from walls and each other).
        spacing_m: lattice pitch (at least the body diameter).
        centre_m: deployment centre; default the arena centre.

    Returns:
        (n, 3) array of x_m, y_m, heading_rad.

    Raises:
        UsageError: when the arena has fewer free spots than robots.
    """
    body = body or BodyConfig()
    check_arg("n_robots", n_robots, _N_ROBOTS)
    if spacing_m < 2 * body.radius_m:
        raise UsageError(f"spacing_m = {spacing_m}; allowed: >= body diameter "
                         f"{2 * body.radius_m}")
    if centre_m is None:
        centre_m = (arena.origin_m[0] + arena.width_m / 2, arena.origin_m[1] + arena.height_m / 2)
    xs = np.arange(arena.origin_m[0] + spacing_m / 2, arena.origin_m[0] + arena.width_m,
                   spacing_m)
    ys = np.arange(arena.origin_m[1] + spacing_m / 2, arena.origin_m[1] + arena.height_m,
                   spacing_m)
    gx, gy = np.meshgrid(xs, ys)
    spots = np.stack([gx.ravel(), gy.ravel()], axis=1)
    ok = ~_wall_overlap(arena, spots, body.radius_m + 0.01)
    spots = spots[ok]
    ex, ey = spots[:, 0] - centre_m[0], spots[:, 1] - centre_m[1]
    d2 = ex * ex + ey * ey
    # Stable sort on distance, then y, then x: deterministic even with ties.
    order = np.lexsort((spots[:, 0], spots[:, 1], np.round(d2, 9)))
    if order.size < n_robots:
        raise UsageError(f"n_robots = {n_robots}; arena {arena.name} has only {order.size} "
                         f"free spots at spacing {spacing_m} m")
    chosen = spots[order[:n_robots]]
    rng = as_streams(seed).generator(PLACEMENT)
    heading = draws.uniform(rng, -math.pi, math.pi, n_robots)
    return np.column_stack([chosen, heading])


def _wall_overlap(arena: Arena, xy: np.ndarray, radius_m: float,
                  clearance: np.ndarray | None = None) -> np.ndarray:
    """Which discs of radius_m at points xy (n, 2) overlap a blocked cell (or leave the map).

    `clearance` (the world's `chebyshev_clearance` of the arena's blocked cells) only lets
    discs far from every wall skip the test. In C when netsim._world is built
    (`nw_wall_overlap`), else numpy: the same answers (decision 1008).
    """
    if _cw_lib is not None:
        return _wall_overlap_c(arena, xy, radius_m, clearance)
    return _wall_overlap_np(arena, xy, radius_m, clearance)


def _wall_overlap_c(arena: Arena, xy: np.ndarray, radius_m: float,
                    clearance: np.ndarray | None = None) -> np.ndarray:
    """`_wall_overlap` with the disc loop in C: the same cells, clips and squares."""
    assert _cw_ffi is not None and _cw_lib is not None  # only called when built
    res = arena.resolution_m
    blocked = np.ascontiguousarray(arena.blocked()).view(np.uint8)
    ny, nx = blocked.shape
    x = np.ascontiguousarray(xy[:, 0], dtype=np.float64)
    y = np.ascontiguousarray(xy[:, 1], dtype=np.float64)
    n = x.shape[0]
    out = np.zeros(n, dtype=np.uint8)
    if n:
        fb = _cw_ffi.from_buffer
        if clearance is None:
            clear = _cw_ffi.NULL
        else:
            clear = fb("int64_t[]", np.ascontiguousarray(clearance, dtype=np.int64))
        k_off = _disc_offsets(radius_m, res)[2]
        _cw_lib.nw_wall_overlap(fb("uint8_t[]", blocked), clear, nx, ny,
                                float(arena.origin_m[0]), float(arena.origin_m[1]), res, n,
                                fb("double[]", x), fb("double[]", y), float(radius_m),
                                int(math.ceil(radius_m / res)), k_off, fb("uint8_t[]", out))
    return out.astype(bool)


def _wall_overlap_np(arena: Arena, xy: np.ndarray, radius_m: float,
                     clearance: np.ndarray | None = None) -> np.ndarray:
    """`_wall_overlap` in numpy (the reference of `nw_wall_overlap`)."""
    res = arena.resolution_m
    blocked = arena.blocked()
    ny, nx = blocked.shape
    if clearance is not None:
        # A disc reaches at most ceil(r / res) cells from its centre's cell: where the
        # clearance is larger, nothing can touch it. Only the rest need the exact test.
        ix, iy = arena.cell_of(xy)
        inside = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
        k = np.zeros(len(xy), dtype=np.int64)
        k[inside] = clearance[iy[inside], ix[inside]]
        maybe = k <= int(math.ceil(radius_m / res))
        out = np.zeros(len(xy), dtype=bool)
        if maybe.any():
            out[maybe] = _wall_overlap_np(arena, xy[maybe], radius_m)
        return out
    ox, oy, _ = _disc_offsets(radius_m, res)
    ix, iy = arena.cell_of(xy)
    cx = ix[:, None] + ox[None, :]
    cy = iy[:, None] + oy[None, :]
    # Nearest point of each cell to the disc centre, in metres.
    lo_x = arena.origin_m[0] + cx * res
    lo_y = arena.origin_m[1] + cy * res
    near_x = np.clip(xy[:, 0:1], lo_x, lo_x + res)
    near_y = np.clip(xy[:, 1:2], lo_y, lo_y + res)
    ex, ey = near_x - xy[:, 0:1], near_y - xy[:, 1:2]
    touches = ex * ex + ey * ey < radius_m * radius_m
    inside = (cx >= 0) & (cx < nx) & (cy >= 0) & (cy < ny)
    occ = np.ones(cx.shape, dtype=bool)
    occ[inside] = blocked[cy[inside], cx[inside]]
    return np.any(touches & occ, axis=1)


def pairs_within(xy: np.ndarray, distance_m: float) -> tuple[np.ndarray, np.ndarray]:
    """All pairs (i < j) of points closer than distance_m, sorted by (i, j).

    A sweep over x-sorted points: only neighbours within distance_m in x are compared, so
    the cost grows with the number of close pairs, not with N squared. In C when
    netsim._world is built (`nw_pairs`), else numpy: the same pairs (decision 0995).
    """
    if _cw_lib is not None:
        return _pairs_within_c(xy, distance_m)
    return _pairs_within_np(xy, distance_m)


def _pairs_within_np(xy: np.ndarray, distance_m: float) -> tuple[np.ndarray, np.ndarray]:
    """`pairs_within` in numpy (the reference of `nw_pairs`)."""
    n = xy.shape[0]
    if n < 2:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty
    order = np.argsort(xy[:, 0], kind="stable")
    xs = xy[order, 0]
    hi = np.searchsorted(xs, xs + distance_m, side="left")
    counts = np.maximum(hi - np.arange(n) - 1, 0)
    total = int(counts.sum())
    if total == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty
    first = np.repeat(np.arange(n), counts)
    starts = np.cumsum(counts) - counts
    second = first + 1 + (np.arange(total) - np.repeat(starts, counts))
    a, b = order[first], order[second]
    ex, ey = xy[a, 0] - xy[b, 0], xy[a, 1] - xy[b, 1]
    d2 = ex * ex + ey * ey
    keep = d2 < distance_m * distance_m
    lo = np.minimum(a[keep], b[keep])
    hi_idx = np.maximum(a[keep], b[keep])
    sort = np.lexsort((hi_idx, lo))
    return lo[sort], hi_idx[sort]


def _pairs_within_c(xy: np.ndarray, distance_m: float) -> tuple[np.ndarray, np.ndarray]:
    """`pairs_within` with the sweep in C: the same candidates, distances and order."""
    assert _cw_ffi is not None and _cw_lib is not None  # only called when built
    n = xy.shape[0]
    if n < 2:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty
    x = np.ascontiguousarray(xy[:, 0], dtype=np.float64)
    y = np.ascontiguousarray(xy[:, 1], dtype=np.float64)
    order = np.ascontiguousarray(np.argsort(x, kind="stable"), dtype=np.int64)
    d = float(distance_m)
    fb = _cw_ffi.from_buffer
    cap = 4 * n
    while True:
        lo = np.empty(cap, dtype=np.int64)
        hi = np.empty(cap, dtype=np.int64)
        found = int(_cw_lib.nw_pairs(fb("double[]", x), fb("double[]", y),
                                     fb("int64_t[]", order), n, d, d * d,
                                     fb("int64_t[]", lo), fb("int64_t[]", hi), cap))
        if found <= cap:
            break
        cap = found
    lo, hi = lo[:found], hi[:found]
    # Each pair once, lo < hi < n: sorting lo * n + hi is the numpy path's lexsort by (lo, hi).
    sort = np.argsort(lo * n + hi, kind="stable")
    return lo[sort], hi[sort]


def _bodies_np(rows: np.ndarray, others: np.ndarray, ex: np.ndarray, ey: np.ndarray,
               heading: np.ndarray, dir_x: np.ndarray, dir_y: np.ndarray, rng_m: np.ndarray,
               r: float, who: np.ndarray) -> np.ndarray:
    """Test the scan's beams against the other bodies in numpy (the reference of `nw_bodies`).

    Pair p: robot rows[p] (heading[p]) sees the body of others[p] at (ex[p], ey[p]) from its
    centre; its beams point along (dir_x, dir_y)[rows[p]]. Returns each beam's nearest body
    entry, or its wall range rng_m when that is nearer, and writes the body's id into who
    where a body is nearer than the wall.
    """
    b = dir_x.shape[1]
    # Only the beams pointing at the other body can hit it: it subtends at most
    # asin(r / 2r) = 30 degrees (bodies never overlap), so test the beams within that
    # of the bearing, not all B.
    spacing = 2 * math.pi / b
    span = int(math.ceil((math.pi / 6) / spacing))
    bearing = dnp.atan2(ey, ex) - heading
    centre = np.rint(bearing / spacing).astype(np.int64)
    offs = np.arange(-span, span + 1)
    beam = (centre[:, None] + offs[None, :]) % b  # (P, 2 span + 1)
    if 2 * span + 1 >= b:
        beam = np.broadcast_to(np.arange(b)[None, :], (rows.size, b))
    # The beam's direction as the wall raycast has it (same rows, same beams).
    ex2, ey2 = ex[:, None], ey[:, None]
    proj = ex2 * dir_x[rows[:, None], beam] + ey2 * dir_y[rows[:, None], beam]
    perp2 = ex2 * ex2 + ey2 * ey2 - proj * proj
    t = proj - np.sqrt(np.maximum(r * r - perp2, 0.0))
    t = np.where((perp2 <= r * r) & (proj > 0) & (t >= 0), t, np.inf)
    key = rows[:, None] * b + beam
    flat = rng_m.reshape(-1).copy()
    np.minimum.at(flat, key.ravel(), t.ravel())
    best = flat.reshape(rng_m.shape)
    wins = (t == best.reshape(-1)[key]) & (t < rng_m.reshape(-1)[key])
    pr, pc = np.nonzero(wins)
    who[rows[pr], beam[pr, pc]] = others[pr]
    return best


def _bodies_c(rows: np.ndarray, others: np.ndarray, ex: np.ndarray, ey: np.ndarray,
              heading: np.ndarray, dir_x: np.ndarray, dir_y: np.ndarray, rng_m: np.ndarray,
              r: float, who: np.ndarray) -> np.ndarray:
    """`_bodies_np` in C (`nw_bodies`): every beam of each pair instead of the window.

    A beam more than 30 degrees off the bearing cannot meet a body at least 2 r away
    (sin > 1 / 2), and every beam the window leaves out is at least half a beam spacing
    further off than that, far beyond rounding: so no left-out beam can hit, the bearing (an
    atan2) is not needed, and the nearest entries and ids are the window's (decision 1008).
    """
    assert _cw_ffi is not None and _cw_lib is not None  # only called when built
    fb = _cw_ffi.from_buffer
    n_rows, b = rng_m.shape
    wall = np.ascontiguousarray(rng_m, dtype=np.float64)
    best = wall.copy()
    who_c = np.ascontiguousarray(who, dtype=np.int64)
    _cw_lib.nw_bodies(rows.size, fb("int64_t[]", np.ascontiguousarray(rows, dtype=np.int64)),
                      fb("int64_t[]", np.ascontiguousarray(others, dtype=np.int64)),
                      fb("double[]", np.ascontiguousarray(ex, dtype=np.float64)),
                      fb("double[]", np.ascontiguousarray(ey, dtype=np.float64)),
                      fb("double[]", np.ascontiguousarray(dir_x, dtype=np.float64)),
                      fb("double[]", np.ascontiguousarray(dir_y, dtype=np.float64)),
                      b, float(r), fb("double[]", wall), fb("double[]", best),
                      fb("int64_t[]", who_c))
    if who_c is not who:
        who[...] = who_c
    return best


# The scan's body test: compiled when built, else numpy (the same ranges and ids).
_bodies = _bodies_c if _cw_lib is not None else _bodies_np


class World:
    """Ground truth and sensor models for N robots in one arena.

    Args:
        arena: the ground-truth raster.
        poses: (N, 3) initial x_m, y_m, heading_rad.
        seed: the run's seed or its ``Streams``: odometry, gyro and each robot's IR draw from
            categories ODOMETRY, GYRO and (IR, robot).
        body: body and kinematic limits.
        sensor: sensor geometry and noise.

    Raises:
        UsageError: robots inside walls or overlapping (naming their indices).
    """

    def __init__(self, arena: Arena, poses: np.ndarray, seed: int | Streams,
                 body: BodyConfig | None = None, sensor: SensorConfig | None = None) -> None:
        self.arena = arena
        self.body = body or BodyConfig()
        self.sensor = sensor or SensorConfig()
        poses = np.array(poses, dtype=float)
        if poses.ndim != 2 or poses.shape[1] != 3 or poses.shape[0] < 1:
            raise UsageError(f"poses: shape {poses.shape}; allowed: (N, 3) with N >= 1")
        if not np.all(np.isfinite(poses)):
            raise UsageError("poses: contains NaN or infinity")
        n = poses.shape[0]
        bad = np.flatnonzero(_wall_overlap(arena, poses[:, :2], self.body.radius_m))
        if bad.size:
            raise UsageError(f"poses: robots {bad.tolist()} are inside or touching a wall of "
                             f"arena {arena.name}")
        pairs = self._overlapping_pairs(poses[:, :2])
        if pairs:
            raise UsageError(f"poses: robots overlap: {pairs[:10]}")
        self.n = n
        self._pose = poses
        self._vel = np.zeros((n, 2))
        streams = as_streams(seed)
        self._odo_rng = streams.generator(ODOMETRY)
        self._gyro_rng = streams.generator(GYRO)
        self._ir_rng = [streams.generator(IR, i) for i in range(n)]
        # Outliers from a stream of their own: the IR streams (noise, dropouts) draw exactly
        # what they drew before specular_p existed, so a run with it at 0 keeps its bits.
        self._specular_rng = ([streams.generator(SPECULAR, i) for i in range(n)]
                              if self.sensor.specular_p > 0 else [])
        # Each robot's IR uniforms come from a block drawn ahead from its own stream
        # (`_ir_uniforms`): a scan takes the next `_ir_per_scan` of them, the very values
        # the scan's sequential draws would give (decision 0915).
        self._ir_per_scan = draws.normal_uniforms(self.sensor.beams) + self.sensor.beams
        self._ir_block = np.empty((n, IR_BLOCK_SCANS * self._ir_per_scan))
        self._ir_pos = np.full(n, self._ir_block.shape[1], dtype=np.int64)  # empty: drawn on use
        self._gyro_bias = draws.normal(self._gyro_rng, 0.0, self.sensor.gyro_bias_sd_rad_s, n)
        # Never rebound (only added to and zeroed in place): `motion_accumulators` hands them
        # to a compiled reader for the world's whole life.
        self._odo_acc = np.zeros((n, 2))
        self._gyro_acc = np.zeros(n)
        self._colliding = np.zeros(n, dtype=bool)
        self.collision_counts = np.zeros(n, dtype=np.int64)
        self.time_s = 0.0
        self.last_scan_truth: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        # Every robot's last true hit robot per beam (-1: a wall or nothing), (N, B): the
        # rows of last_scan_truth's second arrays; a new array with every scan (MaskBatch
        # tells scans apart by it).
        self.last_scan_who = np.full((n, self.sensor.beams), -1, dtype=np.int64)
        self._blocked = arena.blocked()
        reach_m = max(self.sensor.max_range_m, self.body.radius_m + CONTACT_HYSTERESIS_M)
        self._clearance = chebyshev_clearance(
            self._blocked, int(math.ceil(reach_m / arena.resolution_m)) + 3)
        self._angles = self.sensor.beam_angles_rad()
        # Beam offsets' sin and cos once; each scan adds the heading by angle addition
        # (two products and a sum per component: within a few ulp of sincos(h + b), and
        # the same bits everywhere).
        self._beam_sin, self._beam_cos = dnp.sincos(self._angles)
        self._version = 0
        self._walls: Any = None

    # ---- truth accessors -------------------------------------------------------------------
    def positions_m(self) -> np.ndarray:
        """Return the true positions, (N, 2) metres (for the radio medium and observers)."""
        return self._pose[:, :2].copy()

    def poses_m(self) -> np.ndarray:
        """Return the true poses, (N, 3): x_m, y_m, heading_rad (observers only)."""
        return self._pose.copy()

    def velocities(self) -> np.ndarray:
        """Return the true (v_m_s, omega_rad_s) per robot, (N, 2)."""
        return self._vel.copy()

    def wall_raster(self) -> Arena:
        """Return the ground-truth arena (bool raster, resolution_m, origin_m)."""
        return self.arena

    # ---- the engine's GeometryProvider (netsim.engine.geometry) ----------------------------
    @property
    def version(self) -> int:
        """Return a number that changes whenever the positions change (steps taken)."""
        return self._version

    @property
    def walls(self) -> Any:
        """Return the walls as the radio medium's ``WallRaster`` (built once, lazily)."""
        if self._walls is None:
            # Imported here: the engine may import the world, never the other way at load.
            from netsim.engine.geometry import WallRaster

            self._walls = WallRaster(np.array(self.arena.occupancy, dtype=bool),
                                     self.arena.resolution_m, self.arena.origin_m)
        return self._walls

    # ---- dynamics --------------------------------------------------------------------------
    def _overlapping_pairs(self, xy: np.ndarray) -> list[tuple[int, int]]:
        ii, jj = pairs_within(xy, 2 * self.body.radius_m)
        return list(zip(ii.tolist(), jj.tolist(), strict=True))

    def step(self, dt_s: float, commands: np.ndarray) -> None:
        """Advance the world by dt_s with commanded (v_m_s, omega_rad_s) per robot.

        Args:
            dt_s: time step (0 < dt_s <= 1).
            commands: (N, 2) array; limits are applied here, not by the caller.
        """
        check_arg("dt_s", dt_s, _DT_S)
        cmd = np.asarray(commands, dtype=float)
        if cmd.shape != (self.n, 2) or not np.all(np.isfinite(cmd)):
            raise UsageError(f"commands: shape {cmd.shape}; allowed: finite ({self.n}, 2)")
        b = self.body
        v_cmd = np.clip(cmd[:, 0], -b.max_speed_m_s, b.max_speed_m_s)
        w_cmd = np.clip(cmd[:, 1], -b.max_turn_rate_rad_s, b.max_turn_rate_rad_s)
        v = self._vel[:, 0] + np.clip(v_cmd - self._vel[:, 0], -b.max_accel_m_s2 * dt_s,
                                      b.max_accel_m_s2 * dt_s)
        w = self._vel[:, 1] + np.clip(w_cmd - self._vel[:, 1],
                                      -b.max_angular_accel_rad_s2 * dt_s,
                                      b.max_angular_accel_rad_s2 * dt_s)
        old = self._pose.copy()
        mid = old[:, 2] + w * dt_s / 2
        new = old.copy()
        sin_mid, cos_mid = dnp.sincos(mid)
        new[:, 0] += v * dt_s * cos_mid
        new[:, 1] += v * dt_s * sin_mid
        new[:, 2] = (old[:, 2] + w * dt_s + math.pi) % (2 * math.pi) - math.pi
        blocked = _wall_overlap(self.arena, new[:, :2], b.radius_m, self._clearance) & (v != 0)
        # Robot-robot: revert movers that overlap anyone until no overlap is left; reverting
        # only restores positions that were valid, so this ends within N rounds.
        for _ in range(self.n + 1):
            xy = np.where(blocked[:, None], old[:, :2], new[:, :2])
            ii, jj = pairs_within(xy, 2 * b.radius_m)
            movers = ~blocked & (v != 0)
            newly = np.zeros(self.n, dtype=bool)
            newly[ii[movers[ii]]] = True
            newly[jj[movers[jj]]] = True
            if not newly.any():
                break
            blocked |= newly
        new[blocked, 0:2] = old[blocked, 0:2]
        onset = blocked & ~self._colliding
        self.collision_counts += onset
        # A contact lasts until the robot has backed off by CONTACT_HYSTERESIS_M: creeping
        # along or pushing into the same obstacle is one collision, not one per step.
        near = _wall_overlap(self.arena, new[:, :2], b.radius_m + CONTACT_HYSTERESIS_M,
                             self._clearance)
        ii, jj = pairs_within(new[:, :2], 2 * b.radius_m + CONTACT_HYSTERESIS_M)
        near[ii] = True
        near[jj] = True
        self._colliding = blocked | (self._colliding & near)
        # Wheel travel: true travel, or the commanded travel when blocked (wheels spin).
        half = b.wheel_base_m / 2
        d_left = (v - w * half) * dt_s
        d_right = (v + w * half) * dt_s
        s = self.sensor
        # Odometry draws its normals' uniforms, then the slips; the gyro its normals'
        # (bias walk, rate noise). Both sets become normals in one Box-Muller pass.
        n = self.n
        k_odo = draws.normal_uniforms(2 * n)
        u_odo = self._odo_rng.random(k_odo)
        slip = self._odo_rng.random(size=(n, 2)) < s.slip_p
        u_gyro = self._gyro_rng.random(draws.normal_uniforms(2 * n))
        z = draws.box_muller(np.concatenate([u_odo, u_gyro]))
        noise = s.odom_noise_frac * z[:2 * n].reshape(n, 2)
        g = z[k_odo:k_odo + 2 * n].reshape(2, n)  # row 0 bias walk, row 1 rate noise
        wheels = np.column_stack([d_left, d_right])
        measured = wheels * (1.0 + noise + slip * s.slip_frac)
        self._odo_acc += measured
        v_true = np.where(blocked, 0.0, v)
        self._gyro_bias += s.gyro_bias_walk_rad_s2 * math.sqrt(dt_s) * g[0]
        rate = w + self._gyro_bias + s.gyro_noise_sd_rad_s * g[1]
        self._gyro_acc += rate * dt_s
        self._pose = new
        self._version += 1
        self._vel = np.column_stack([v_true, w])
        self.time_s += dt_s

    # ---- sensors ---------------------------------------------------------------------------
    def odometry(self, i: int) -> tuple[float, float]:
        """Wheel travel (d_left_m, d_right_m) of robot i since its last read."""
        acc = self._odo_acc
        d_left, d_right = acc.item(i, 0), acc.item(i, 1)  # Python floats, the same values
        acc[i] = 0.0
        return d_left, d_right

    def motion_accumulators(self) -> tuple[np.ndarray, np.ndarray]:
        """Return the arrays `odometry`/`gyro` read and zero: travel (n, 2) m, heading (n,) rad.

        float64, C-contiguous, the same objects for the world's life, so a reader may bind
        pointers to them once (netsim/agents/firmware.py, decision 1010); it must zero what it
        reads, as `odometry` and `gyro` do.
        """
        return self._odo_acc, self._gyro_acc

    def gyro(self, i: int) -> float:
        """Integrated gyro heading change (rad) of robot i since its last read."""
        acc = self._gyro_acc
        d = acc.item(i)
        acc[i] = 0.0
        return d

    def _true_ranges(self, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Noise-free ranges (len(idx), B), hit flags and hit robot id (-1: wall or none)."""
        s = self.sensor
        pose = self._pose[idx]
        ang = pose[:, 2:3] + self._angles[None, :]
        h_sin, h_cos = dnp.sincos(pose[:, 2])
        bs, bc = self._beam_sin, self._beam_cos
        dir_x = h_cos[:, None] * bc[None, :] - h_sin[:, None] * bs[None, :]
        dir_y = h_sin[:, None] * bc[None, :] + h_cos[:, None] * bs[None, :]
        ox = np.repeat(pose[:, 0:1], s.beams, axis=1)
        oy = np.repeat(pose[:, 1:2], s.beams, axis=1)
        rng_m, hit = skip_raycast(self._blocked, self._clearance, self.arena.resolution_m,
                                  self.arena.origin_m, ox, oy, ang, s.max_range_m,
                                  direction=(dir_x, dir_y))
        who = np.full(rng_m.shape, -1, dtype=np.int64)
        # Bodies: only pairs closer than range + radius can be hit.
        r = self.body.radius_m
        reach = s.max_range_m + r
        if idx.size == self.n:
            ii, jj = pairs_within(self._pose[:, :2], reach)
            rows = np.concatenate([ii, jj])
            others = np.concatenate([jj, ii])
        else:
            ex = self._pose[None, :, 0] - pose[:, None, 0]
            ey = self._pose[None, :, 1] - pose[:, None, 1]
            d2 = ex * ex + ey * ey
            near = d2 < reach * reach
            near[np.arange(idx.size), idx] = False
            rows, others = np.nonzero(near)
        if rows.size:
            ex = self._pose[others, 0] - pose[rows, 0]
            ey = self._pose[others, 1] - pose[rows, 1]
            best = _bodies(rows, others, ex, ey, pose[rows, 2], dir_x, dir_y, rng_m, r, who)
            body_hit = best < rng_m
            rng_m = np.where(body_hit, best, rng_m)
            hit = hit | body_hit
        return rng_m, hit, who

    def _ir_uniforms(self, idx: np.ndarray) -> np.ndarray:
        """Return the next `_ir_per_scan` uniforms of each robot idx[row]'s IR stream.

        `idx`: ascending robot ids, no repeats (so all n of them are 0..n-1). Row k holds
        robot idx[k]'s draws, in its stream's order. They come from a block of
        IR_BLOCK_SCANS scans' worth drawn by one `Generator.random` call per robot: PCG64's
        doubles are one 64-bit output each, so `random(a + b)` is `random(a)` followed by
        `random(b)` (tests/netsim/world/test_ir_block_draws.py), and the values do not depend
        on how the draws are grouped. Only the refills loop over robots, once per block
        (decision 0915).
        """
        per = self._ir_per_scan
        block = self._ir_block
        width = block.shape[1]
        pos = self._ir_pos
        # Every scan takes exactly `per` and the block holds whole scans, so a robot's block
        # is either empty (pos == width) or has a scan left.
        empty = idx[pos[idx] >= width]
        for i in empty.tolist():
            block[i] = self._ir_rng[i].random(width)
            pos[i] = 0
        p = pos[idx]
        if idx.size == self.n and p.size and bool((p == p[0]).all()):
            # scan_all with every robot at the same place in its block: one slice.
            u = block[:, int(p[0]):int(p[0]) + per]
        else:
            u = block[idx[:, None], p[:, None] + np.arange(per)[None, :]]
        pos[idx] = p + per
        return u

    def _noisy(self, idx: np.ndarray, true_r: np.ndarray, true_hit: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
        s = self.sensor
        # Each robot's own stream, in its order: the normals' uniforms, then the dropouts';
        # the normals of every robot are then made in one vectorised pass.
        k = draws.normal_uniforms(s.beams)
        draw = self._ir_uniforms(idx)
        raw = draw[:, :k]
        u = draw[:, k:k + s.beams]
        noise = s.range_noise_sd_m * draws.box_muller(raw)[:, :s.beams]
        r = np.clip(true_r + noise, 0.0, s.max_range_m)
        hit = true_hit & (u >= s.dropout_p) & (r < s.max_range_m)
        r = np.where(hit, r, s.max_range_m)
        return r, hit

    def _specular(self, idx: np.ndarray, r: np.ndarray, hit: np.ndarray) -> np.ndarray:
        """Replace the ranges of hitting beams that are specular outliers (decision 0920).

        Per robot, in id order, from its own SPECULAR stream: B uniforms decide which beams
        are outliers (u < specular_p, counted only where the beam hits), B more place the
        outlier's range uniformly in [r, max_range). Both blocks are drawn for every beam,
        hit or not, so robot i's outliers do not depend on what its beams hit before.
        """
        s = self.sensor
        if s.specular_p <= 0:
            return r
        u = np.empty(r.shape)
        v = np.empty(r.shape)
        for row, i in enumerate(idx.tolist()):
            rng = self._specular_rng[i]
            u[row] = rng.random(s.beams)
            v[row] = rng.random(s.beams)
        outlier = hit & (u < s.specular_p)
        longer = r + v * (s.max_range_m - r)
        # a mirrored path still returns inside the range: stay strictly below max range
        longer = np.minimum(longer, np.nextafter(s.max_range_m, 0.0))
        return np.where(outlier, longer, r)

    def scan(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """IR scan of robot i: (ranges_m (B,), hit (B,)), beam 0 straight ahead, CCW."""
        if not (0 <= i < self.n):
            raise UsageError(f"robot index {i}; allowed: 0 to {self.n - 1}")
        idx = np.array([i])
        true_r, true_hit, who = self._true_ranges(idx)
        self.last_scan_truth[i] = (true_r[0], who[0])
        last_who = self.last_scan_who.copy()
        last_who[i] = who[0]
        self.last_scan_who = last_who
        r, h = self._noisy(idx, true_r, true_hit)
        r = self._specular(idx, r, h)
        return r[0], h[0]

    def scan_all(self) -> tuple[np.ndarray, np.ndarray]:
        """IR scans of every robot, (N, B) ranges_m and hit; same streams as ``scan``."""
        idx = np.arange(self.n)
        true_r, true_hit, who = self._true_ranges(idx)
        for i in range(self.n):
            self.last_scan_truth[i] = (true_r[i], who[i])
        self.last_scan_who = who
        r, h = self._noisy(idx, true_r, true_hit)
        return self._specular(idx, r, h), h
