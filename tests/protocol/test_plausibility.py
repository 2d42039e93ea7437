"""The receive-side clip keeps the SCC lattice laws, and does what docs/auth.md claims.

The merge with the limit is s <- s v clip(r). The laws are checked on whole maps with
refinement and stored-set eviction (the strategies of test_lattice_laws), for the default caps
and for arbitrary ones.
"""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st
from netsim_protocol.atop import Beam
from netsim_protocol.auth import SecureNode
from netsim_protocol.cells import down, up
from netsim_protocol.codec import encode_packet
from netsim_protocol.grid import Grid
from netsim_protocol.lattice import apply_record
from netsim_protocol.node import Node, NodeConfig
from netsim_protocol.plausibility import (
    DEFAULT_CAPS,
    clip_cells,
    clip_frame,
    clip_record,
    clip_table,
)
from netsim_protocol.records import Packet, Pose, TileRecord
from test_lattice_laws import drain, grid_states, records

LAWS = settings(max_examples=300, deadline=None)
CAPS = st.one_of(st.just(DEFAULT_CAPS), st.tuples(st.integers(0, 15), st.integers(0, 15)))


def _join_cell(a: int, b: int) -> int:
    return max(a >> 4, b >> 4) << 4 | max(a & 15, b & 15)


def test_cell_clip_is_an_idempotent_join_homomorphism_for_every_cap():
    for occ_cap in range(16):
        for free_cap in (0, 3, 14, 15):
            t = clip_table(occ_cap, free_cap)
            assert t[0] == 0  # bottom stays bottom: identity survives
            for a in range(256):
                assert t[t[a]] == t[a]  # idempotent
                assert t[a] >> 4 <= min(a >> 4, occ_cap) and t[a] & 15 <= free_cap
                for b in range(0, 256, 7):
                    assert t[_join_cell(a, b)] == _join_cell(t[a], t[b])


def test_clip_commutes_with_up_and_down():
    fine = bytes((i * 53 + 17) & 0xFF for i in range(256))
    assert clip_cells(bytes(down(fine))) == bytes(down(clip_cells(fine)))
    coarse = fine[:64]
    assert clip_cells(bytes(up(coarse))) == bytes(up(clip_cells(coarse)))


def _merge(grid: Grid, recs, caps) -> Grid:
    g = grid.copy()
    for r in recs:
        apply_record(g, clip_record(r, *caps))
    return g


@LAWS
@given(st.sampled_from([1, 2]).flatmap(grid_states), records(), CAPS)
def test_idempotent(s, r, caps):
    once = _merge(s, [r], caps)
    assert _merge(once, [r], caps) == once


@LAWS
@given(st.sampled_from([1, 2]).flatmap(grid_states), records(), records(), CAPS)
def test_commutative(s, r1, r2, caps):
    assert _merge(s, [r1, r2], caps) == _merge(s, [r2, r1], caps)


@LAWS
@given(st.sampled_from([1, 2]).flatmap(grid_states), records(), records(), records(), CAPS)
def test_delivery_order_independent(s, r1, r2, r3, caps):
    want = _merge(s, [r1, r2, r3], caps)
    for order in ([r3, r1, r2], [r2, r3, r1], [r3, r2, r1], [r1, r3, r2, r1]):
        assert _merge(s, order, caps) == want


@LAWS
@given(st.sampled_from([1, 2]).flatmap(grid_states), records(), records(), CAPS)
def test_associative_through_a_relay(s, r1, r2, caps):
    # A relay joins r1 and r2 (with or without its own clip) and re-sends its state: merging
    # what it sends equals merging r1 and r2 directly. This is clip(a v b) = clip(a) v clip(b)
    # on whole maps, refinement included.
    for relay_caps in (caps, (15, 15)):
        relay = _merge(Grid(s.tiles_x, s.tiles_y, s.refine_slots), [r1, r2], relay_caps)
        assert _merge(s, drain(relay, sender=3), caps) == _merge(s, [r1, r2], caps)


@LAWS
@given(st.sampled_from([1, 2]).flatmap(grid_states), st.integers(0, 3), CAPS)
def test_bottom_record_is_identity(s, tile, caps):
    bottom = TileRecord(tile, 0, False, 0, False, (1 << 64) - 1, bytes(64))
    assert _merge(s, [bottom], caps) == s


@LAWS
@given(st.lists(records(), max_size=6), CAPS)
def test_received_evidence_never_exceeds_the_caps(recs, caps):
    g = _merge(Grid(2, 2, 2), recs, caps)
    for t in range(g.n_tiles):
        cells = g.lifted(t)
        assert max(c >> 4 for c in cells) <= caps[0]
        assert max(c & 15 for c in cells) <= caps[1]


def _forged_wall_frame() -> bytes:
    # Tile 0 entirely "occ 15": what one faulty robot needs to black out a region forever.
    rec = TileRecord(0, 64 * 15, False, 0, False, (1 << 64) - 1, bytes([0xF0]) * 64)
    return encode_packet(Packet(9, 0, Pose(0, 0, 0), (rec,)))


def _own_free_passes(node, ticks: int) -> None:
    # Max-range (no hit) beams along rows 2..5 of tile 0: they carve free evidence.
    beams = [Beam(0, y, 15, y, False) for y in range(4, 12)]
    for k in range(ticks):
        node.on_tick(k * 50, Pose(0, 0, 0), beams)


def test_own_observations_out_vote_a_forged_wall_only_with_the_clip():
    frame = _forged_wall_frame()
    cells = [(x, y) for y in range(2, 6) for x in range(0, 7)]
    plain = Node(NodeConfig(2, 2, 2))
    clipped = SecureNode(Node(NodeConfig(2, 2, 2)), None, clip=DEFAULT_CAPS)
    for n in (plain, clipped):
        n.on_packet(frame, 0)
        assert all(n.classify()[y, x] == 1 for x, y in cells)  # the forgery lands
        _own_free_passes(n, 6)
    # Thin-obstacle protection keeps the forged occ 15 immune to free evidence...
    assert all(plain.classify()[y, x] == 1 for x, y in cells)
    # ...while the clipped claim (occ 3) loses to 4+ own free passes.
    assert all(clipped.classify()[y, x] == -1 for x, y in cells)


def test_clip_frame_passes_invalid_frames_through_for_the_node_to_count():
    assert clip_frame(b"\x00" * 5) == b"\x00" * 5
    node = SecureNode(Node(NodeConfig(2, 2, 2)), None, clip=DEFAULT_CAPS)
    node.on_packet(b"\x00" * 5, 0)
    assert node.rejected["short"] == 1
