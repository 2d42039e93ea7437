"""The compiled update meter gives the pure-Python reference meter's results (decision 0966).

`CUpdateMeter` (netsim._meter) and `PyUpdateMeter` are fed the same reads: hypothesis
streams of views that rise, fall, repeat and are copied between robots, read whole or as
changed tiles plus some unchanged ones, with a small `max_tracked` so the sample thins. After
every read their live figures must be equal (tiles differing, open updates, agreement time,
updates seen, stride, the tracked numbers, each origin's last update, the kept views), and
at the end their reach times, summaries and per-update tables.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from netsim.errors import UsageError
from netsim.metrics import consensus
from netsim.metrics.consensus import CUpdateMeter, PyUpdateMeter, UpdateMeter

from .test_update_meter_oracle import _frames, assert_same_results

pytestmark = pytest.mark.skipif(consensus._meter_lib is None,
                                reason="compiled meter netsim._meter not built")

CELL = st.sampled_from([0x00, 0x01, 0x10, 0x11, 0x21, 0x12, 0x22, 0x32, 0xF0, 0x0F, 0xFF])


def _live(c: CUpdateMeter, p: PyUpdateMeter) -> None:
    assert c.n_differing == p.n_differing
    assert c.open_updates == p.open_updates
    assert c.agreed_since_us == p.agreed_since_us
    assert c.updates_seen == p.updates_seen
    assert c.stride == p.stride
    assert sorted(c.tracked) == sorted(p.tracked)
    assert c._last_updates() == p._last_updates()
    assert np.array_equal(c.views, p.views)


def _reach(m: UpdateMeter) -> tuple[list[int], list[list[int]]]:
    keys, _o, _t, _t0, rows = m._tracked_table()
    return keys, rows(0, len(keys)).tolist() if keys else []


@st.composite
def reads(draw: st.DrawFn) -> tuple[int, int, int, list[tuple[int, int, int, bytes]]]:
    n = draw(st.integers(1, 6))
    tiles = draw(st.integers(1, 5))
    max_tracked = draw(st.sampled_from([2, 3, 5, 8, 13, 1000]))
    views = [bytearray(tiles * 64) for _ in range(n)]
    events = []
    t = 0
    for _ in range(draw(st.integers(0, 120))):
        t += draw(st.integers(0, 2)) * 1000
        r = draw(st.integers(0, n - 1))
        if draw(st.integers(0, 3)):  # change a few cells (or none)
            for _ in range(draw(st.integers(0, 4))):
                views[r][draw(st.integers(0, tiles * 64 - 1))] = draw(CELL)
        else:  # or copy another robot's view (they agree, or dominate)
            views[r][:] = views[draw(st.integers(0, n - 1))]
        events.append((draw(st.integers(0, 1)), r, t, bytes(views[r])))
    return n, tiles, max_tracked, events


@given(reads(), st.booleans(), st.sampled_from([1, 3, 2048]), st.randoms(use_true_random=False))
def test_compiled_meter_gives_the_reference_results(case, as_changes, block, rnd):
    n, tiles, max_tracked, events = case
    c = UpdateMeter(n, tiles, max_tracked)
    p = UpdateMeter(n, tiles, max_tracked, compiled=False)
    assert type(c) is CUpdateMeter and type(p) is PyUpdateMeter
    last = [bytes(tiles * 64)] * n
    for after, r, t, data in events:
        cand: list[int] | None = None
        views = data
        if as_changes and rnd.random() >= 0.2:  # the changed tiles and some others
            cand = [k for k in range(tiles)
                    if data[k * 64:k * 64 + 64] != last[r][k * 64:k * 64 + 64]
                    or rnd.random() < 0.3]
            views = b"".join(data[k * 64:k * 64 + 64] for k in cand)
        for m in (c, p):
            (m.after_tick_changes if after else m.before_tick_changes)(r, t, cand, views)
        _live(c, p)
        last[r] = data
    assert _reach(c) == _reach(p)
    deliveries = np.array([(i % n, (i * 7 + 1) % n, 500 * i, 500 * i + 300)
                           for i in range(2 * n) if i % n != (i * 7 + 1) % n],
                          dtype=np.int64).reshape(-1, 4)
    end_us = (events[-1][2] if events else 0) + 5000
    with pytest.MonkeyPatch.context() as mp:  # finish's tables in blocks of `block` updates
        mp.setattr(consensus, "FINISH_BLOCK_UPDATES", block)
        assert_same_results(c.finish(*_frames(deliveries), end_us, 110),
                            p.finish(*_frames(deliveries), end_us, 110))


def test_a_scripted_chain_is_walked_and_closed():
    """Robot 0 writes three rising states of tile 0; robot 2 jumps to the last one (passes
    all three at once), robot 1 gets the first; the closed ones leave the chain."""
    for compiled in (True, False):
        m: Any = UpdateMeter(3, 1, compiled=compiled)
        for k, v in enumerate((0x01, 0x02, 0x03)):
            m.after_tick_changes(0, 1000 * (k + 1), [0], bytes([v]) * 64)
        assert m.updates_seen == 3 and m.open_updates == 3
        m.before_tick_changes(2, 5000, [0], bytes([0x03]) * 64)
        m.before_tick_changes(1, 6000, [0], bytes([0x01]) * 64)
        assert m.open_updates == 2  # update 0 reached everyone
        keys, reach = _reach(m)
        assert keys == [0, 1, 2]
        assert reach == [[1000, 6000, 5000], [2000, -1, 5000], [3000, -1, 5000]]
        m.before_tick_changes(1, 7000, [0], bytes([0x13]) * 64)
        assert m.open_updates == 0 and m.n_differing == 1  # 0x13 != 0x03
        assert _reach(m)[1][2] == [3000, 7000, 5000]


def test_bad_reads_name_the_argument():
    m = UpdateMeter(2, 3)
    with pytest.raises(UsageError, match="tiles ascending"):
        m.before_tick_changes(0, 0, [2, 1], bytes(128))
    with pytest.raises(UsageError, match="tiles ascending"):
        m.before_tick_changes(0, 0, [3], bytes(64))
    with pytest.raises(UsageError, match="robot allowed 0..1"):
        m.before_tick(2, 0, bytes(192))
    with pytest.raises(UsageError, match="64 per tile"):
        m.before_tick_changes(0, 0, [0], bytes(63))
    with pytest.raises(UsageError, match="needs 192"):
        m.after_tick(0, 0, bytes(64))
    assert m.updates_seen == 0 and m.n_differing == 0 and not m.views.any()


def test_a_build_from_before_tile_major_views_is_not_used(monkeypatch):
    """A netsim._meter built before decision 1006 reads views robot-major: never handed the
    tile-major buffer (the reference meter runs; compiled=True says how to rebuild)."""

    class OldBuild:
        def __getattr__(self, name: str) -> Any:
            if name == "NM_VIEWS_TILE_MAJOR":
                raise AttributeError(name)
            return getattr(consensus._meter_lib, name)

    monkeypatch.setattr(consensus, "_meter_lib", OldBuild())
    assert type(UpdateMeter(2, 3)) is PyUpdateMeter
    with pytest.raises(UsageError, match="built before decision 1006"):
        UpdateMeter(2, 3, compiled=True)
