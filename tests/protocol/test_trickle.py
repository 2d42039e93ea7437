"""The Trickle timer of decision 0810, counted in ticks."""

from __future__ import annotations

import zlib

import pytest
from hypothesis import given
from hypothesis import strategies as st
from netsim_protocol.errors import LocalProtocolError
from netsim_protocol.trickle import Trickle, jitter


@pytest.mark.parametrize(("args", "msg"), [
    ((0, 0, 1), "imin_ticks must be >= 1"),
    ((2, 3, 1), "imax_ticks must be imin_ticks \\* 2\\^d"),
    ((2, 1, 1), "imax_ticks must be imin_ticks \\* 2\\^d"),
    ((1, 1 << 17, 1), "imax_ticks must be imin_ticks \\* 2\\^d"),
    ((2, 8, 0), "k must be in 1..255"),
    ((2, 8, 256), "k must be in 1..255"),
])
def test_bad_parameters_name_the_field(args, msg):
    with pytest.raises(LocalProtocolError, match=msg):
        Trickle(0, *args)


def test_jitter_is_crc_of_id_and_interval_number():
    assert jitter(0x0102, 5) == zlib.crc32(bytes([2, 1, 5, 0, 0, 0]))


def fires(t: Trickle, ticks: range) -> list[int]:
    return [n for n in ticks if t.begin_tick(n)]


@given(st.integers(0, 65534), st.sampled_from([1, 2, 4]), st.integers(0, 5))
def test_intervals_double_to_imax_and_fire_once_each_in_the_second_half(rid, imin, d):
    imax = imin << d
    t = Trickle(rid, imin, imax, 1)
    starts, lengths, fired = [], [], []
    for n in range(0, 40 * imax):
        f = t.begin_tick(n)
        if t.start_tick == n:
            starts.append(n)
            lengths.append(t.interval_ticks)
        if f:
            fired.append(n)
    for s, i, nxt in zip(starts, lengths, starts[1:], strict=False):
        assert nxt == s + i
        inside = [f for f in fired if s <= f < nxt]
        assert len(inside) == 1 and s + i // 2 <= inside[0] < s + i
    assert lengths[0] == imin and lengths[-1] == imax
    assert lengths == sorted(lengths)


def test_k_consistent_roots_suppress_and_a_difference_resets():
    t = Trickle(3, 2, 64, 1)
    for n in range(200):  # reach imax
        t.begin_tick(n)
    assert t.interval_ticks == 64
    s = t.start_tick
    t.hear_consistent()
    assert fires(t, range(200, s + 64)) == []  # suppressed this interval
    t.hear_inconsistent()
    n = s + 64 + 5
    t.begin_tick(n)
    assert (t.interval_ticks, t.start_tick, t.counter) == (2, n, 0)
    # at imin a difference heard does nothing more
    t.hear_inconsistent()
    t.begin_tick(n + 1)
    assert (t.interval_ticks, t.start_tick, t.reset_pending) == (2, n, False)


def test_first_interval_starts_at_tick_0_with_m_0():
    t = Trickle(9, 4, 16, 1)
    assert t.start_tick == 0 and t.interval_ticks == 4 and t.interval_number == 1
    assert t.fire_offset == 2 + jitter(9, 0) % 2
