"""Receive-side plausibility limits that keep the SCC lattice laws (docs/auth.md).

Authentication keeps outsiders out; it cannot stop a keyed teammate that is faulty. In SCC a
single record that claims saturated counters wins every join, and with ATOP's thin-obstacle
protection (no free evidence once occ >= atop.protect_occ) a claimed obstacle is immune to
every other robot's free evidence: the damage is permanent.

The limit here is a clip of each received cell, nibble-wise: occ -> min(occ, occ_cap),
free -> min(free, free_cap). It is a function of the record alone and a join-homomorphism
(per nibble, min(max(a, b), c) = max(min(a, c), min(b, c))) with clip(bottom) = bottom and
clip(clip(x)) = clip(x). The merge becomes s <- s v clip(r), which is still an inflation, and
idempotence, commutativity, associativity, identity and delivery-order independence follow
from the join's (tests/protocol/test_plausibility.py checks them on whole maps with
refinement). A state-dependent rule such as "at most +J above my value" would not: applying
the same record twice would go further.

What it stops: with occ_cap = protect_occ - 1 (the default), no received record can make a
cell protected, so a robot that itself looks at a cell long enough out-votes any claim about
it: its own free passes beat a forged obstacle (free > occ_cap), its own hits beat a forged
free claim (occ reaches 15 >= any free, occupied wins ties). What it cannot stop: claims
about cells the receiver never observes itself (a clipped claim still classifies, and it
still spreads); a faulty teammate that sends plausible but wrong values; and it costs honest
information: a teammate's wall arrives at occ 3 and the receiver's own free passes erase it.
"""

from __future__ import annotations

from netsim_protocol._generated import (
    GEOMETRY_COUNTER_MAX,
    PLAUSIBILITY_RX_FREE_CAP,
    PLAUSIBILITY_RX_OCC_CAP,
)
from netsim_protocol.codec import decode_packet, encode_packet
from netsim_protocol.errors import LocalProtocolError, RemoteProtocolError
from netsim_protocol.records import Packet, TileRecord

DEFAULT_CAPS = (PLAUSIBILITY_RX_OCC_CAP, PLAUSIBILITY_RX_FREE_CAP)


def check_caps(occ_cap: int, free_cap: int) -> None:
    """Raise LocalProtocolError unless both caps are ints in 0..15."""
    for name, v in (("occ_cap", occ_cap), ("free_cap", free_cap)):
        if type(v) is not int or not 0 <= v <= GEOMETRY_COUNTER_MAX:
            raise LocalProtocolError(f"{name} must be an int in 0..{GEOMETRY_COUNTER_MAX}, "
                                     f"got {v!r}")


def clip_table(occ_cap: int, free_cap: int) -> bytes:
    """Return the 256-byte translation table of the cell clip (for `bytes.translate`)."""
    check_caps(occ_cap, free_cap)
    return bytes(min(c >> 4, occ_cap) << 4 | min(c & 0x0F, free_cap) for c in range(256))


_TABLES: dict[tuple[int, int], bytes] = {}


def _table(occ_cap: int, free_cap: int) -> bytes:
    key = (occ_cap, free_cap)
    t = _TABLES.get(key)
    if t is None:
        t = _TABLES[key] = clip_table(occ_cap, free_cap)
    return t


def clip_cells(cells: bytes, occ_cap: int = PLAUSIBILITY_RX_OCC_CAP,
               free_cap: int = PLAUSIBILITY_RX_FREE_CAP) -> bytes:
    """Return `cells` with every occ nibble clipped to occ_cap and free nibble to free_cap."""
    return bytes(cells).translate(_table(occ_cap, free_cap))


def clip_record(record: TileRecord, occ_cap: int = PLAUSIBILITY_RX_OCC_CAP,
                free_cap: int = PLAUSIBILITY_RX_FREE_CAP) -> TileRecord:
    """Return `record` with its cells clipped (same block, mask and version)."""
    cells = clip_cells(record.cells, occ_cap, free_cap)
    if cells == record.cells:
        return record
    # Clipping only lowers the cells' rank, so the version stays a valid upper bound.
    return TileRecord(record.tile_id, record.version, record.fine, record.quadrant,
                      record.refined, record.mask, cells)


def clip_packet(packet: Packet, occ_cap: int = PLAUSIBILITY_RX_OCC_CAP,
                free_cap: int = PLAUSIBILITY_RX_FREE_CAP) -> Packet:
    """Return `packet` with every record clipped (a digest section is kept as it is)."""
    return Packet(packet.sender_id, packet.seq, packet.pose,
                  tuple(clip_record(r, occ_cap, free_cap) for r in packet.records),
                  digest=packet.digest)


def clip_frame(frame: bytes, occ_cap: int = PLAUSIBILITY_RX_OCC_CAP,
               free_cap: int = PLAUSIBILITY_RX_FREE_CAP) -> bytes:
    """Return the plain frame with every record clipped, or `frame` unchanged if it is invalid.

    An invalid frame is passed through untouched so that the node rejects it and counts the
    reason itself.
    """
    try:
        packet = decode_packet(frame)
    except RemoteProtocolError:  # the node decodes it again and counts the reason
        return frame
    clipped = clip_packet(packet, occ_cap, free_cap)
    if clipped.records == packet.records:
        return bytes(frame)
    return encode_packet(clipped)
