"""The naive mean baseline breaks the laws, and hypothesis finds the counterexamples.

This is the proof that the law tests can fail: the same properties that hold for SCC
(test_lattice_laws.py, test_delivery.py) are searched for a violation under `mean`, and
`hypothesis.find` must come back with one.
"""

from __future__ import annotations

import pytest
from hypothesis import find, settings
from hypothesis import strategies as st
from netsim_protocol.errors import LocalProtocolError
from netsim_protocol.grid import Grid
from netsim_protocol.lattice import MERGES, apply_record, block_join, block_mean, get_merge
from netsim_protocol.records import TileRecord
from test_lattice_laws import BIAS, FULL, N_TILES, grid_states, records

SEARCH = settings(max_examples=2000, database=None)
block = st.binary(min_size=64, max_size=64).map(lambda b: b.translate(BIAS))


def test_mean_is_what_it_says():
    a = bytes([0x40, 0x0F, 0x33, 0xFF] + [0] * 60)
    b = bytes([0x00, 0x01, 0x34, 0xFF] + [0] * 60)
    assert block_mean(a, b)[:4] == bytes([0x20, 0x08, 0x33, 0xFF])
    assert block_mean(a, b) == block_mean(b, a)  # commutative and idempotent on blocks ...
    assert block_mean(a, a) == a


def test_hypothesis_finds_mean_not_associative():
    a, b, c = find(st.tuples(block, block, block),
                   lambda t: block_mean(block_mean(t[0], t[1]), t[2])
                   != block_mean(t[0], block_mean(t[1], t[2])), settings=SEARCH)
    assert block_mean(block_mean(a, b), c) != block_mean(a, block_mean(b, c))
    # ... and the same search cannot fail for the join.
    assert block_join(block_join(a, b), c) == block_join(a, block_join(b, c))


def test_hypothesis_finds_mean_lowers_the_local_state():
    local, remote = find(st.tuples(block, block), lambda t: any(
        (m >> 4) < (x >> 4) or (m & 15) < (x & 15)
        for m, x in zip(block_mean(t[0], t[1]), t[0], strict=True)), settings=SEARCH)
    merged = block_mean(local, remote)
    assert merged != block_join(local, remote)


def _apply_all(grid: Grid, recs: list[TileRecord], rule) -> Grid:
    g = grid.copy()
    for r in recs:
        apply_record(g, r, rule)
    return g


def test_hypothesis_finds_a_duplicate_packet_changes_a_mean_replica():
    # Delivery law "k >= 1 times == once" fails: the mean keeps pulling towards the remote.
    g, r = find(st.tuples(grid_states(1), records()),
                lambda t: _apply_all(t[0], [t[1]], block_mean)
                != _apply_all(t[0], [t[1], t[1]], block_mean), settings=SEARCH)
    assert _apply_all(g, [r], block_mean) != _apply_all(g, [r, r], block_mean)
    assert _apply_all(g, [r], None) == _apply_all(g, [r, r], None)


def test_hypothesis_finds_order_dependence_under_mean():
    g, r1, r2 = find(st.tuples(grid_states(2), records(), records()),
                     lambda t: _apply_all(t[0], [t[1], t[2]], block_mean)
                     != _apply_all(t[0], [t[2], t[1]], block_mean), settings=SEARCH)
    assert _apply_all(g, [r1, r2], None) == _apply_all(g, [r2, r1], None)


def test_registry_and_user_rules():
    assert set(MERGES) == {"scc", "mean"}
    assert get_merge("scc") is block_join
    with pytest.raises(LocalProtocolError, match="merge must be one of"):
        get_merge("max")
    # A user rule sees remote = local outside the covered cells: "take remote" overwrites
    # only the covered cell.
    g = Grid.from_cells(N_TILES, 1, 1, [], {0: bytes([0x30]) * 64})
    apply_record(g, TileRecord(0, 1, False, 0, False, 1 << 5, bytes([0x01])),
                 lambda local, remote: remote)
    assert g.coarse[5] == 0x01 and g.coarse[4] == 0x30 and g.coarse[6] == 0x30
    with pytest.raises(LocalProtocolError, match="must return 64 bytes"):
        apply_record(g, TileRecord(0, 1, False, 0, False, FULL, bytes(64)),
                     lambda local, remote: b"")
