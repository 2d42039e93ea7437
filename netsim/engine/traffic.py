"""Traffic sources of the channel-only experiment: Poisson arrivals of one fixed frame.

The robots' own traffic is their 20 Hz tasks (`netsim.engine.clock`); these stations only
offer load, at times drawn up front from one stream (`poisson_arrivals_us`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import simpy

from netsim.engine import draws
from netsim.engine.events import call_at


class PoissonSource:
    """A station that enqueues one fixed frame at given arrival times (channel experiment).

    Args:
        station: station id.
        arrivals_us: non-decreasing integer arrival times.
        frame: the payload.
        env: the SimPy environment.
        send: callback(station, frame, now_us).
    """

    def __init__(
        self,
        station: int,
        arrivals_us: np.ndarray,
        frame: bytes,
        env: simpy.Environment,
        send: Callable[[int, bytes, int], None],
    ) -> None:
        self.station = station
        self.arrivals = arrivals_us.tolist()
        self.frame = frame
        self.env = env
        self.send = send
        self.i = 0
        if self.arrivals:
            self._next()

    def _next(self) -> None:
        call_at(self.env, self.arrivals[self.i], self._fire)

    def _fire(self, ev: simpy.Event) -> None:
        now = int(self.env.now)
        # Several arrivals can share one microsecond: all of them arrive now.
        while self.i < len(self.arrivals) and self.arrivals[self.i] <= now:
            self.send(self.station, self.frame, now)
            self.i += 1
        if self.i < len(self.arrivals):
            self._next()


def poisson_arrivals_us(
    rng: np.random.Generator, rate_per_us: float, duration_us: int
) -> np.ndarray:
    """Draw Poisson arrival times in [0, duration_us), floored to integer microseconds.

    Gaps are `draws.exponential` (no libm inside), summed left to right by `np.cumsum`.
    """
    if rate_per_us <= 0:
        return np.zeros(0, dtype=np.int64)
    expect = rate_per_us * duration_us
    n = int(expect + 6.0 * np.sqrt(expect) + 16)
    gaps = draws.exponential(rng, 1.0 / rate_per_us, n)
    t = np.cumsum(gaps)
    while t[-1] < duration_us:  # rare: draw more from the same stream
        more = np.cumsum(draws.exponential(rng, 1.0 / rate_per_us, n)) + t[-1]
        t = np.concatenate([t, more])
    return np.floor(t[t < duration_us]).astype(np.int64)
