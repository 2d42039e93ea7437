"""Measure the Python codec: frames encoded and decoded per second, and record building.

Prints one line per workload. The workloads are fixed (no randomness): a pose beacon, a
typical 110-byte-budget frame (one MAJ refresh + small RLE deltas), a FULL-heavy frame, and
the largest frame (162 one-cell records in 1470 bytes). Run:
    PYTHONPATH=. python benchmarks/codec_speed.py
"""

import platform
import sys
import timeit

from netsim_protocol.codec import (
    decode_packet,
    decode_packet_cached,
    encode_packet,
    record_wire_size,
)
from netsim_protocol.records import FULL_MASK, Packet, Pose, TileRecord, cells_rank


def _record(tile_id, cells, mask=FULL_MASK, **kw):
    refined = kw.get("refined", False)
    return TileRecord(tile_id, cells_rank(cells) + refined, kw.get("fine", False),
                      kw.get("quadrant", 0), refined, mask, cells)


def workloads():
    sparse = bytearray(64)
    for i, v in ((3, 0x20), (4, 0x21), (11, 0x01), (12, 0x01), (40, 0x41), (63, 0x0F)):
        sparse[i] = v
    home = Pose(120, -45, 64)
    typical = Packet(3, 17, home, (
        _record(10, bytes(sparse)),
        _record(11, bytes([0x01, 0x02, 0x10, 0x21, 0x30]), 0b11100 | (0b11 << 30)),
        _record(12, bytes([0x12] * 6), 0b111111 << 20),
        _record(13, bytes([0x01, 0x40]), (1 << 9) | (1 << 50)),
    ))
    assert typical.wire_size <= 110, typical.wire_size
    full = Packet(3, 18, home, tuple(_record(20 + i, bytes(range(i, i + 64)))
                                     for i in range(3)))
    largest = Packet(3, 19, home, tuple(_record(i, bytes([0x11]), 1 << (i % 64))
                                        for i in range(162)))
    return [("beacon (0 records)", Packet(3, 16, home, ())),
            ("typical (4 records)", typical),
            ("three FULL records", full),
            ("largest (162 records)", largest)]


def rate(fn, seconds=0.4):
    number, elapsed = 1, 0.0
    while elapsed < seconds:
        number *= 2
        elapsed = timeit.timeit(fn, number=number)
    best = min(timeit.repeat(fn, number=number, repeat=3))
    return number / best


def main():
    print(f"python {platform.python_version()} on {platform.machine()}")
    for name, packet in workloads():
        frame = encode_packet(packet)
        assert decode_packet(frame) == packet
        enc = rate(lambda p=packet: encode_packet(p))
        dec = rate(lambda f=frame: decode_packet(f))
        print(f"{name:24s} {len(frame):5d} B  encode {enc:10,.0f}/s ({1e6 / enc:6.1f} us)"
              f"  decode {dec:10,.0f}/s ({1e6 / dec:6.1f} us)")
    typical = encode_packet(workloads()[1][1])
    cached = rate(lambda: decode_packet_cached(typical))
    print(f"typical, decode_packet_cached hit: {1e6 / cached:6.2f} us")
    sparse = bytes(60) + bytes([0x21, 0x10, 0x01, 0x30])
    delta_cells = bytes([0x01, 0x02, 0x10])
    build_full = rate(lambda: TileRecord(1, 200, False, 0, False, FULL_MASK, sparse))
    build_rle = rate(lambda: TileRecord(1, 200, False, 0, False, 0b10110, delta_cells))
    r = TileRecord(1, 200, False, 0, False, FULL_MASK, sparse)
    size = rate(lambda: record_wire_size(r))
    print(f"TileRecord() covering    {1e6 / build_full:6.2f} us   delta (RLE) "
          f"{1e6 / build_rle:6.2f} us   record_wire_size {1e9 / size:6.0f} ns")
    return 0


if __name__ == "__main__":
    sys.exit(main())
