"""Random variates without libm: uniforms, normals and exponentials from `Generator.random()`.

`Generator.normal` and `.exponential` (ziggurat) call libm's exp and log inside, and
`.uniform` is `low + (high - low) * u` in C, which a compiler may fuse into one FMA on some
targets; any of these can differ in the last bit between machines. Here every variate is
built from `Generator.random()` (53 random bits scaled by 2**-53: exact) with IEEE basic
operations and the project's own functions (`netsim.engine.detmath_np`), so one seed gives
the same bits everywhere (docs/decisions/0802-deterministic-world-and-draws.md):

- uniform(low, high): ``low + (high - low) * u``, two roundings, in that order;
- standard normal: Box-Muller on pairs of uniforms (u1, u2): with ``v = 1.0 - u1`` in
  (0, 1], ``rho = sqrt(-2.0 * log(v))`` and ``(s, c) = sincos(TWO_PI * u2)``, the pair gives
  ``rho * c`` then ``rho * s``; k normals use 2 * ceil(k / 2) uniforms;
- exponential(scale): ``0.0 - scale * log(1.0 - u)``.
"""

from __future__ import annotations

import numpy as np

from netsim.engine import detmath_np as dnp

TWO_PI = 6.283185307179586  # 2 pi rounded to double


def _count(size: int | tuple[int, ...]) -> int:
    return int(np.prod(size, dtype=np.int64)) if isinstance(size, tuple) else int(size)


def uniform(gen: np.random.Generator, low: float, high: float,
            size: int | tuple[int, ...]) -> np.ndarray:
    """Return an array of uniforms in [low, high)."""
    return low + (high - low) * gen.random(size)


def uniform_one(gen: np.random.Generator, low: float, high: float) -> float:
    """Return one uniform in [low, high) (the same bits as `uniform` of size 1)."""
    return low + (high - low) * float(gen.random())


def normal_uniforms(k: int) -> int:
    """Return how many uniforms k standard normals consume (2 * ceil(k / 2))."""
    return 2 * ((k + 1) // 2)


def box_muller(u: np.ndarray) -> np.ndarray:
    """Turn uniforms into standard normals of the same shape (the last axis must be even).

    Consecutive pairs along the last axis make two normals each, so every row of a 2-D
    block gives what `standard_normal` gives for that row's generator.
    """
    u = np.asarray(u, dtype=np.float64)
    if u.shape[-1] % 2:
        raise ValueError(f"box_muller needs an even last axis, got shape {u.shape}")
    v = 1.0 - u[..., 0::2]  # in (0, 1]: log never sees 0
    rho = np.sqrt(-2.0 * dnp.log(v))
    s, c = dnp.sincos(TWO_PI * u[..., 1::2])
    out = np.empty(u.shape)
    out[..., 0::2] = rho * c
    out[..., 1::2] = rho * s
    return out


def standard_normal(gen: np.random.Generator, size: int | tuple[int, ...]) -> np.ndarray:
    """Return standard normal variates of the given shape (row-major from one stream)."""
    k = _count(size)
    z = box_muller(gen.random(normal_uniforms(k)))[:k]
    return z.reshape(size)


def normal(gen: np.random.Generator, loc: float, scale: float,
           size: int | tuple[int, ...]) -> np.ndarray:
    """Return normal variates: ``loc + scale * z``."""
    return loc + scale * standard_normal(gen, size)


def exponential(gen: np.random.Generator, scale: float,
                size: int | tuple[int, ...]) -> np.ndarray:
    """Return exponential variates of mean `scale`: ``0.0 - scale * log(1.0 - u)``."""
    # 0.0 - x rather than -x: u = 0 gives +0.0, not -0.0.
    return 0.0 - scale * dnp.log(1.0 - gen.random(size))
