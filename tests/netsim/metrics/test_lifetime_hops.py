"""The sparse breadth-first hop counts give the matrix form's counts (decision 1006).

`_LifetimeHops.from_origin` (the deliveries of the window's seconds found by searchsorted,
a breadth-first search from every robot at once over packed bits) against
`lifetime_hops_matrix`, the dense matrix-product form the meter used before: random
deliveries (self-deliveries, repeated pairs and empty windows included) and random
lifetimes, every origin.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from netsim.metrics.consensus import _LifetimeHops, hop_counts, lifetime_hops_matrix


@st.composite
def cases(draw: st.DrawFn) -> tuple[int, np.ndarray, int, list[tuple[int, int, int]]]:
    n = draw(st.integers(1, 12))
    end_us = draw(st.integers(0, 6_000_000))
    rows = draw(st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1),
                                   st.integers(0, end_us + 1_500_000)), max_size=60))
    arr = sorted(t for _s, _r, t in rows)  # the meter's deliveries are sorted by arrival
    d = np.array([(s, r, max(0, t - 300), t) for (s, r, _t), t in zip(rows, arr, strict=True)],
                 dtype=np.int64).reshape(-1, 4)
    queries = draw(st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, end_us),
                                      st.integers(0, end_us + 2_000_000)), min_size=1,
                            max_size=8))
    return n, d, end_us, queries


@given(cases())
def test_sparse_hops_are_the_matrix_hops(case):
    n, d, end_us, queries = case
    hops = _LifetimeHops(n, d, end_us)
    for origin, t0, t1 in queries:
        got = hops.from_origin(origin, t0, t1)
        want = lifetime_hops_matrix(n, d, end_us, origin, t0, t1)
        assert got.dtype == want.dtype and got.tolist() == want.tolist()
        assert hops.from_origin(origin, t0, t1).tolist() == want.tolist()  # cached


def test_a_line_and_an_island():
    """0-1-2-3 in a line, 4 alone: hops along the line, -1 to and from the island."""
    dist = hop_counts(5, np.array([(0, 1), (2, 1), (2, 3), (3, 3)], dtype=np.int64))
    assert dist.tolist() == [[0, 1, 2, 3, -1], [1, 0, 1, 2, -1], [2, 1, 0, 1, -1],
                             [3, 2, 1, 0, -1], [-1, -1, -1, -1, 0]]
