"""Seeding: one `numpy.random.SeedSequence` per run, one independent stream per component.

Streams are addressed by (category, ids...) and derived with an explicit spawn key, which is
what `SeedSequence.spawn` does internally but without its hidden counter: asking for robot 7's
stream never depends on how many other streams were asked for first, so adding a component or
changing the order of construction never changes anyone else's randomness.
"""

from __future__ import annotations

import numpy as np

# Fixed category numbers: part of the determinism contract (changing one changes every trace).
ROBOT = 0
TRAFFIC = 1
MAC = 2
LINK_GE = 3
SHADOWING = 4
PER = 5
SCHEDULE = 6


class Streams:
    """The seeded source of every random stream of one run.

    Args:
        seed: the run's seed (a non-negative integer).
    """

    def __init__(self, seed: int) -> None:
        if seed < 0:
            raise ValueError(f"seed must be >= 0, got {seed}")
        self.seed = int(seed)

    def sequence(self, category: int, *ids: int) -> np.random.SeedSequence:
        """Return the seed sequence of one component, e.g. `sequence(MAC, robot_id)`."""
        return np.random.SeedSequence(self.seed, spawn_key=(category, *ids))

    def generator(self, category: int, *ids: int) -> np.random.Generator:
        """Return a fresh generator for one component (PCG64)."""
        return np.random.Generator(np.random.PCG64(self.sequence(category, *ids)))


class BufferedUniform:
    """Uniform [0, 1) draws from one generator, fetched in blocks.

    A scalar `Generator.random()` call costs about as much as drawing a few hundred values at
    once; the hot paths (MAC backoff, PER) draw one value at a time, so they read from a block.
    The sequence of values is a pure function of the generator's seed.
    """

    __slots__ = ("_gen", "_buf", "_pos", "_block")

    def __init__(self, gen: np.random.Generator, block: int = 1024) -> None:
        self._gen = gen
        self._block = block
        self._buf: list[float] = []
        self._pos = 0

    def next(self) -> float:
        """One uniform draw in [0, 1)."""
        if self._pos >= len(self._buf):
            self._buf = self._gen.random(self._block).tolist()
            self._pos = 0
        v = self._buf[self._pos]
        self._pos += 1
        return v

    def integers(self, high_exclusive: int) -> int:
        """One integer uniform in [0, high_exclusive)."""
        return min(int(self.next() * high_exclusive), high_exclusive - 1)
