"""Lightweight SimPy events: a callback at an absolute time, without a Timeout object.

The engine schedules several events per frame; SimPy's `Timeout` construction is a large
share of that cost. `call_at` pushes a minimal event (the three attributes
`Environment.step` reads: `callbacks`, `_ok`, `_value`) onto the environment's queue with
the same (time, priority, counter) key SimPy itself uses, so ordering and tie-breaking are
exactly SimPy's, and engine events interleave deterministically with ordinary SimPy events
(the world's processes). This relies on SimPy 4's queue layout; tests/netsim/engine pins the
behaviour (same-time events run in scheduling order).
"""

from __future__ import annotations

from collections.abc import Callable
from heapq import heappush
from typing import Any

import simpy
from simpy.events import NORMAL


class Wake:
    """A minimal triggered event carrying `_value` to its callbacks."""

    __slots__ = ("callbacks", "_ok", "_value")

    def __init__(self, fn: Callable[[Any], None], value: object) -> None:
        self.callbacks: list[Callable[[Any], None]] | None = [fn]
        self._ok = True
        self._value = value


def call_at(
    env: simpy.Environment, t_us: int, fn: Callable[[Any], None], value: object = None
) -> None:
    """Run `fn(event)` at absolute time `t_us` (>= now); `event._value` is `value`."""
    if t_us < env._now:
        raise ValueError(f"call_at: time {t_us} is in the past (now {env._now})")
    queue: list[Any] = env._queue
    heappush(queue, (t_us, NORMAL, next(env._eid), Wake(fn, value)))
