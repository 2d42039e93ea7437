"""MaskBatch (masks counted once per scan) against MaskMeter.add per tick (decision 0994)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from netsim.errors import UsageError
from netsim.metrics.meters import MaskBatch, MaskMeter


@st.composite
def histories(draw: st.DrawFn) -> tuple[int, int, int, list[tuple[str, int, int]]]:
    """Robots, beams, row capacity and a list of events: scan, tick (robot, mask bits), read."""
    n = draw(st.integers(1, 6))
    beams = draw(st.integers(1, 9))
    capacity = draw(st.integers(1, 5))
    events = draw(st.lists(st.one_of(
        st.tuples(st.just("scan"), st.integers(0, 2**31), st.just(0)),
        st.tuples(st.just("tick"), st.integers(0, n - 1), st.integers(0, 2**beams - 1)),
        st.tuples(st.just("read"), st.just(0), st.just(0))), max_size=40))
    return n, beams, capacity, events


@settings(max_examples=150, deadline=None)
@given(histories())
def test_batched_counts_equal_per_tick_adds(case: tuple[int, int, int, list]) -> None:
    n, beams, capacity, events = case
    state: dict[str, np.ndarray] = {}

    def new_scan(seed: int) -> None:
        rng = np.random.default_rng(seed)
        state["hits"] = rng.random((n, beams)) < 0.6
        state["who"] = rng.integers(-1, n, (n, beams))

    new_scan(0)
    ref = MaskMeter()
    meter = MaskMeter()
    batch = MaskBatch(meter, beams, lambda: state["hits"], lambda: state["who"], capacity)
    for kind, a, b in events:
        if kind == "scan":
            new_scan(a + 1)
        elif kind == "tick":
            masked = np.array([(b >> k) & 1 for k in range(beams)], dtype=bool)
            hits = state["hits"][a]
            ref.add(masked, hits, state["who"][a])
            batch(a, masked, hits)
        else:
            assert (meter.true_pos, meter.false_pos, meter.false_neg) == \
                (ref.true_pos, ref.false_pos, ref.false_neg)
    assert (meter.true_pos, meter.false_pos, meter.false_neg) == \
        (ref.true_pos, ref.false_pos, ref.false_neg)
    assert np.isnan(meter.precision()) == np.isnan(ref.precision())
    if not np.isnan(ref.precision()):
        assert meter.precision() == ref.precision()


def test_slot_rows_take_raw_bytes_and_nonzero_counts_as_masked() -> None:
    # The firmware agent copies the C robot's bytes into rows[slot]: any nonzero byte is a
    # masked beam, as `.astype(bool)` made it before.
    hits = np.array([[True, True, True]])
    who = np.array([[0, -1, 0]])
    meter = MaskMeter()
    batch = MaskBatch(meter, 3, lambda: hits, lambda: who)
    batch.rows[batch.slot(0)] = [7, 1, 0]
    assert (meter.true_pos, meter.false_pos, meter.false_neg) == (1, 1, 1)


def test_bad_sizes_are_refused() -> None:
    with pytest.raises(UsageError, match="capacity"):
        MaskBatch(MaskMeter(), 8, lambda: np.zeros((1, 8)), lambda: np.zeros((1, 8)), 0)
