"""Engine timers: callbacks at absolute times, merged into SimPy's queue in SimPy's own order.

The engine schedules several callbacks per frame (MAC timers, the medium's end of frame, the
robots' ticks); at a thousand robots that is half a million a simulated second, and SimPy's
per-event machinery (an event object, a heap entry, `Environment.step`'s callback loop) was a
third of the engine's time (decision 0954). `call_at` therefore does not give SimPy an event
per callback. Each environment gets one `Timers` queue: a heap of `(t_us, eid, fn, value)`
whose `eid` is taken from SimPy's own counter (`env._eid`) at the moment of the call, exactly
as SimPy numbers an event it schedules. SimPy's queue holds one guard event with the key of
the timers' earliest entry; when SimPy runs it, the guard runs timers for as long as the
earliest one sorts before SimPy's next event under SimPy's key (time, priority, eid), setting
`env._now` to each timer's time. So the merged order is exactly the order SimPy would have
run the same callbacks in as events (same-time callbacks in scheduling order, interleaved with
ordinary SimPy events such as `env.run`'s stop or a process's timeout by the same key), and
a run gives the same bits as with one SimPy event per callback. This relies on SimPy 4's
queue layout and counter; tests/netsim/engine/test_timers.py pins the behaviour.

A callback gets one argument with the attribute `_value` (the `value` it was scheduled with),
as a SimPy event would; the object is reused between callbacks, so read `_value` at once.
"""

from __future__ import annotations

from collections.abc import Callable
from heapq import heappop, heappush
from typing import Any

import simpy
from simpy.events import NORMAL

#: "No timer": the key of an empty queue (the compiled DCF's INT64_MAX).
_NONE = 2**63 - 1


class Wake:
    """A minimal triggered event carrying `_value` to its callbacks (the timers' guard)."""

    __slots__ = ("callbacks", "_ok", "_value")

    def __init__(self, fn: Callable[[Any], None], value: object) -> None:
        self.callbacks: list[Callable[[Any], None]] | None = [fn]
        self._ok = True
        self._value = value


class Fired:
    """What a timer's callback receives: `_value` is the value it was scheduled with."""

    __slots__ = ("_value",)

    def __init__(self) -> None:
        self._value: Any = None


class Timers:
    """One environment's engine timers (see the module's docstring); get it with `timers(env)`.

    Args:
        env: the SimPy environment whose counter numbers the timers and whose queue holds the
            guard.
    """

    __slots__ = ("env", "heap", "guards", "running", "fired", "ran", "aux")

    def __init__(self, env: simpy.Environment) -> None:
        self.env = env
        # (t_us, eid, fn, value): eids are unique, so the tuples never compare past the eid.
        self.heap: list[tuple[int, int, Callable[[Any], None], Any]] = []
        # (t_us, eid) of each guard on SimPy's queue not yet run; guards[0] is the earliest.
        self.guards: list[tuple[int, int]] = []
        self.running = False
        self.fired = Fired()
        self.ran = 0  # timers run so far (engine events)
        # A second queue of timers keyed the same way, run by its owner (the compiled DCF,
        # decision 1004): an object with `_d.top_t`, `_d.top_eid`, `_d.ran` and `run`.
        self.aux: Any = None

    def at(self, t_us: int, fn: Callable[[Any], None], value: object = None) -> None:
        """Run `fn(event)` at absolute time `t_us` (>= now); `event._value` is `value`."""
        env = self.env
        if t_us < env._now:
            raise ValueError(f"call_at: time {t_us} is in the past (now {env._now})")
        eid = next(env._eid)
        heappush(self.heap, (t_us, eid, fn, value))
        # Inside `_run` the loop looks at the heap after every timer; outside it a guard on
        # SimPy's queue must sort no later than this timer.
        if not self.running:
            guards = self.guards
            if not guards or guards[0] > (t_us, eid):
                self._guard(t_us, eid)

    def guard(self, t_us: int, eid: int) -> None:
        """Make sure a guard sorts no later than the key (t_us, eid).

        For a timer queued by the second queue's owner outside `_run` (t_us = 2**63 - 1: none).
        """
        if t_us != _NONE:
            guards = self.guards
            if not guards or guards[0] > (t_us, eid):
                self._guard(t_us, eid)

    def _guard(self, t_us: int, eid: int) -> None:
        # The guard takes the timer's own key: SimPy runs it exactly where it would have run
        # an event scheduled by this call (eids are unique, so no two keys are equal).
        heappush(self.guards, (t_us, eid))
        queue: list[Any] = self.env._queue
        heappush(queue, (t_us, NORMAL, eid, Wake(self._run, None)))

    def _run(self, ev: Any) -> None:
        """Run timers while the earliest sorts before SimPy's next event (the guard's callback)."""
        heappop(self.guards)  # this guard: SimPy runs guards in key order, as `guards` sorts
        if self.aux is not None:
            self._run_merged()
            return
        env = self.env
        heap = self.heap
        queue = env._queue
        fired = self.fired
        ran = 0
        self.running = True
        try:
            while heap:
                top = heap[0]
                t = top[0]
                if queue:
                    nxt = queue[0]
                    nt = nxt[0]
                    # SimPy's next event comes first iff its key (t, priority, eid) is smaller
                    # than the timer's (t, NORMAL, eid).
                    if nt < t or (nt == t and (nxt[1] < NORMAL or (nxt[1] == NORMAL
                                                                   and nxt[2] < top[1]))):
                        break
                heappop(heap)
                env._now = t
                fired._value = top[3]
                ran += 1
                top[2](fired)
        finally:
            self.running = False
            self.ran += ran
            if heap:
                self.guard(heap[0][0], heap[0][1])

    def _run_merged(self) -> None:
        """`_run` with the second queue: each step runs the earliest of the three queues."""
        env, heap, fired, aux = self.env, self.heap, self.fired, self.aux
        queue = env._queue
        d = aux._d
        ran, aux_ran = 0, d.ran
        self.running = True
        try:
            while True:
                # The limit a second-queue timer must sort before: this heap's top, then
                # SimPy's next event as a timer key (an URGENT event sorts before every timer
                # of its time, a NORMAL one by its eid).
                if heap:
                    top = heap[0]
                    lt = top[0]
                    le = top[1]
                else:
                    lt = le = _NONE
                simpy_first = False
                if queue:
                    nxt = queue[0]
                    nt = nxt[0]
                    if nt < lt or nt == lt:
                        ne = -1 if nxt[1] < NORMAL else (nxt[2] if nxt[1] == NORMAL else _NONE)
                        if nt < lt or ne < le:
                            lt, le = int(nt), ne  # the engine's times are integer us
                            simpy_first = True
                ct = d.top_t
                if ct < lt or (ct == lt and d.top_eid < le):
                    aux.run(lt, le)  # up to the limit, or one countdown end that sends
                    continue
                if simpy_first or not heap:
                    break
                heappop(heap)
                env._now = lt
                ran += 1
                fired._value = top[3]
                top[2](fired)
        finally:
            self.ran += ran + d.ran - aux_ran  # the timers run here and those run in C
            self.running = False
            if heap:
                self.guard(heap[0][0], heap[0][1])
            self.guard(d.top_t, d.top_eid)


def timers(env: simpy.Environment) -> Timers:
    """Return the engine timers of `env` (made on first use)."""
    tq: Timers | None = env.__dict__.get("_netsim_timers")
    if tq is None:
        tq = Timers(env)
        env.__dict__["_netsim_timers"] = tq
    return tq


def call_at(
    env: simpy.Environment, t_us: int, fn: Callable[[Any], None], value: object = None
) -> None:
    """Run `fn(event)` at absolute time `t_us` (>= now); `event._value` is `value`."""
    timers(env).at(t_us, fn, value)
