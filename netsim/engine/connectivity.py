"""Contact graphs over time, measured B, algebraic connectivity, partitions, scripted schedules.

Definitions (docs/decisions/0204-b-connectivity.md):

- A contact graph is the undirected graph of one step (a window of `step_us`): an edge {i, j}
  when i and j were in contact during the step (a frame delivered in either direction, or
  scripted).
- Measured B over a horizon of T steps is the smallest L such that, for every start
  t in 0..T-L, the union of the contact graphs of steps t..t+L-1 is connected; None when even
  the whole horizon's union is disconnected. Unit: steps (multiply by the step length for ms).
- Algebraic connectivity: the second-smallest eigenvalue of the graph Laplacian (> 0 iff the
  graph is connected).

Scripted schedules (`ScheduledLinks`) replace the geometry when chosen: at time t the links of
a station are its neighbours in step (t // step_us) of the schedule (repeating cyclically when
`repeat`, else the last step holds). Builders take the B they should exhibit:
`ring_schedule`, `line_schedule`, `matching_schedule` (every step a matching of a random
Hamiltonian path) and `partition_heal_schedule` (two halves until `heal_step`).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import networkx as nx
import numpy as np
import pandas as pd

from netsim.engine import detmath_np as dnp
from netsim.engine.links import LinkSet
from netsim.engine.rng import SCHEDULE, Streams
from netsim.errors import UsageError

Edge = tuple[int, int]


class _UnionFind:
    def __init__(self, n: int) -> None:
        self.parent = list(range(n))
        self.components = n

    def find(self, a: int) -> int:
        p = self.parent
        while p[a] != a:
            p[a] = p[p[a]]
            a = p[a]
        return a

    def union(self, a: int, b: int) -> None:
        ra, rb = self.find(a), self.find(b)
        if ra != rb:
            self.parent[max(ra, rb)] = min(ra, rb)
            self.components -= 1


def partition_count(n: int, edges: Iterable[Edge]) -> int:
    """Count the connected components of the graph on nodes 0..n-1."""
    uf = _UnionFind(n)
    # Each distinct edge once (a run's union of contacts repeats every edge in every step);
    # the count does not depend on the order.
    for a, b in {(a, b) for a, b in edges}:
        uf.union(a, b)
    return uf.components


def algebraic_connectivity(n: int, edges: Iterable[Edge]) -> float:
    """Second-smallest Laplacian eigenvalue (0.0 for a disconnected graph or n < 2).

    For analysis only: LAPACK's eigensolver is not bit-reproducible across CPUs and BLAS
    builds, so nothing a run records or decides uses it (docs/decisions/0802).
    """
    if n < 2:
        return 0.0
    lap = np.zeros((n, n))
    for a, b in set((min(a, b), max(a, b)) for a, b in edges if a != b):
        lap[a, b] -= 1.0
        lap[b, a] -= 1.0
        lap[a, a] += 1.0
        lap[b, b] += 1.0
    ev = np.linalg.eigvalsh(lap)
    return float(max(ev[1], 0.0))


def measured_b(n: int, steps: Sequence[Sequence[Edge]]) -> int | None:
    """Measured B (in steps) of a sequence of contact graphs; None if never connected."""
    t_max = len(steps)
    if t_max == 0:
        raise UsageError("measured_b needs at least one step")
    if n <= 1:
        return 1
    need = []  # need[t]: shortest window starting at t whose union is connected (or inf)
    for t in range(t_max):
        # _UnionFind's union, inlined: this loop runs over every delivered contact of a run.
        parent = list(range(n))
        components = n
        length = None
        for u in range(t, t_max):
            for a, b in steps[u]:
                while parent[a] != a:
                    parent[a] = parent[parent[a]]
                    a = parent[a]
                while parent[b] != b:
                    parent[b] = parent[parent[b]]
                    b = parent[b]
                if a != b:
                    parent[max(a, b)] = min(a, b)
                    components -= 1
            if components == 1:
                length = u - t + 1
                break
        need.append(length if length is not None else t_max + 1)
    for win in range(1, t_max + 1):
        if max(need[: t_max - win + 1]) <= win:
            return win
    return None


def to_networkx(n: int, edges: Iterable[Edge]) -> nx.Graph:
    """Build a networkx graph on 0..n-1 with these edges."""
    g = nx.Graph()
    g.add_nodes_from(range(n))
    g.add_edges_from(edges)
    return g


def contact_steps(
    frames: pd.DataFrame, receptions: pd.DataFrame, n: int, step_us: int, horizon_us: int
) -> list[list[Edge]]:
    """Contact graphs per step from a run's traces: an edge per delivered frame's pair.

    A frame counts in the step holding its start time.
    """
    if step_us <= 0:
        raise UsageError(f"step_us must be > 0, got {step_us}")
    t_steps = max(1, -(-horizon_us // step_us))
    ok = receptions[receptions["outcome"] == "delivered"]
    merged = ok.merge(frames[["frame_id", "sender", "start_us"]], on="frame_id")
    step = (merged["start_us"].to_numpy() // step_us).astype(np.int64)
    a = merged["sender"].to_numpy().astype(np.int64)
    b = merged["receiver"].to_numpy().astype(np.int64)
    keep = (step >= 0) & (step < t_steps) & (a < n) & (b < n) & (a != b)
    step, lo, hi = step[keep], np.minimum(a, b)[keep], np.maximum(a, b)[keep]
    # One key per (step, edge): unique sorts by step, then by the edge (lo, hi), which is
    # each step's sorted edge set.
    key = np.unique((step * n + lo) * n + hi)
    st, edge = np.divmod(key, n * n)
    lo_l, hi_l = np.divmod(edge, n)
    bounds = np.searchsorted(st, np.arange(t_steps + 1)).tolist()
    lo_l, hi_l = lo_l.tolist(), hi_l.tolist()
    return [list(zip(lo_l[bounds[k]:bounds[k + 1]], hi_l[bounds[k]:bounds[k + 1]],
                     strict=True)) for k in range(t_steps)]


def contact_graphs(
    frames: pd.DataFrame, receptions: pd.DataFrame, n: int, step_us: int, horizon_us: int
) -> list[nx.Graph]:
    """Build the contact graph of every step of a run as networkx graphs (see contact_steps)."""
    return [to_networkx(n, st) for st in contact_steps(frames, receptions, n, step_us, horizon_us)]


def geometric_contacts(positions_m: np.ndarray, range_m: float) -> list[Edge]:
    """List the pairs within `range_m` of each other (a geometric contact graph), sorted."""
    pos = np.asarray(positions_m, dtype=np.float64)
    d = dnp.hypot(pos[:, None, 0] - pos[None, :, 0], pos[:, None, 1] - pos[None, :, 1])
    a, b = np.nonzero(np.triu(d <= range_m, 1))
    return list(zip(a.tolist(), b.tolist(), strict=True))


@dataclass(frozen=True, eq=False)
class ScheduledLinks:
    """A scripted contact schedule used as the link model (overrides geometry).

    Attributes:
        n: number of stations.
        steps: per step, the undirected edges in contact.
        step_us: step length.
        repeat: cycle through the steps (else the last step holds forever).
        rssi_dbm: RSSI reported for scheduled links.
    """

    n: int
    steps: tuple[tuple[Edge, ...], ...]
    step_us: int = 50_000
    repeat: bool = True
    rssi_dbm: float = -60.0
    _cache: dict[tuple[int, int], LinkSet] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        if self.n < 1:
            raise UsageError(f"schedule n must be >= 1, got {self.n}")
        if not self.steps:
            raise UsageError("schedule needs at least one step")
        if self.step_us < 1:
            raise UsageError(f"schedule step_us must be >= 1, got {self.step_us}")
        for k, st in enumerate(self.steps):
            for a, b in st:
                if not (0 <= a < self.n and 0 <= b < self.n and a != b):
                    raise UsageError(f"schedule step {k}: edge ({a}, {b}) outside 0..{self.n - 1}")

    def step_at(self, now_us: int) -> int:
        """Index of the schedule step in force at `now_us`."""
        s = now_us // self.step_us
        if self.repeat:
            return int(s % len(self.steps))
        return int(min(s, len(self.steps) - 1))

    def links(self, sender: int, now_us: int) -> LinkSet:
        """Neighbours of `sender` in the current step (perfect links, carrier sense too)."""
        k = self.step_at(now_us)
        ls = self._cache.get((k, sender))
        if ls is None:
            nb = sorted(
                {b for a, b in self.steps[k] if a == sender}
                | {a for a, b in self.steps[k] if b == sender}
            )
            rx = np.asarray(nb, dtype=np.int64)
            ls = LinkSet(rx, np.full(len(rx), self.rssi_dbm), None, rx)
            self._cache[(k, sender)] = ls
        return ls


def _grouped(edges: list[Edge], b: int) -> tuple[tuple[Edge, ...], ...]:
    return tuple(tuple(e for i, e in enumerate(edges) if i % b == g) for g in range(b))


def ring_schedule(n: int, b: int, step_us: int = 50_000) -> ScheduledLinks:
    """Build a ring whose edges are active one group per step; its measured B is `b`.

    Each of the b groups holds >= 2 ring edges (so n >= 2b when b > 1): a ring minus one
    group is disconnected, a ring minus nothing is connected.
    """
    if b < 1 or n < 3 or (b > 1 and n < 2 * b):
        raise UsageError(f"ring_schedule needs n >= 3, b >= 1 and n >= 2b; got n={n}, b={b}")
    edges = [(i, (i + 1) % n) for i in range(n)]
    return ScheduledLinks(n, _grouped(edges, b), step_us)


def line_schedule(n: int, b: int, step_us: int = 50_000) -> ScheduledLinks:
    """Build a path whose edges are active one group per step (n - 1 >= b); measured B = b."""
    if b < 1 or n < 2 or n - 1 < b:
        raise UsageError(f"line_schedule needs n >= 2 and 1 <= b <= n - 1; got n={n}, b={b}")
    edges = [(i, i + 1) for i in range(n - 1)]
    return ScheduledLinks(n, _grouped(edges, b), step_us)


def matching_schedule(n: int, b: int, seed: int, step_us: int = 50_000) -> ScheduledLinks:
    """Build random matchings whose measured B is b (2 <= b <= n - 1).

    Every step is a matching: the edges of a random Hamiltonian path whose index is
    congruent to the step mod b.
    """
    if b < 2 or n - 1 < b:
        raise UsageError(f"matching_schedule needs 2 <= b <= n - 1; got n={n}, b={b}")
    perm = Streams(seed).generator(SCHEDULE, n, b).permutation(n).tolist()
    edges = [(perm[i], perm[i + 1]) for i in range(n - 1)]
    return ScheduledLinks(n, _grouped(edges, b), step_us)


def partition_heal_schedule(
    n: int, heal_step: int, horizon_steps: int, step_us: int = 50_000
) -> ScheduledLinks:
    """Build two halves (each a path) until `heal_step`, then one path.

    Its measured B is heal_step + 1 over any horizon longer than heal_step.
    """
    if n < 2 or heal_step < 1 or horizon_steps <= heal_step:
        raise UsageError(
            f"partition_heal_schedule needs n >= 2, heal_step >= 1, horizon_steps > heal_step;"
            f" got n={n}, heal_step={heal_step}, horizon_steps={horizon_steps}"
        )
    half = n // 2
    split = tuple((i, i + 1) for i in range(n - 1) if i != half - 1)
    whole = tuple((i, i + 1) for i in range(n - 1))
    steps = tuple(split if k < heal_step else whole for k in range(horizon_steps))
    return ScheduledLinks(n, steps, step_us, repeat=False)
