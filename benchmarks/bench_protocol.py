"""Figures for the on-robot stack: raycast, encode/decode/merge cost, and PDE compactness.

Run: PYTHONPATH=. python benchmarks/bench_protocol.py [--seed N] [--ticks N]

Prints measured figures only; nothing here asserts on time. The exploration is scripted: a
robot random-walks in a random box world (the RNG lives here, not in protocol/) with 16 IR
beams of at most 40 coarse cells, at 20 Hz, and its node packs each tick's deltas.
"""

from __future__ import annotations

import argparse
import math
import time
import timeit
import zlib
from typing import Any

import numpy as np
from netsim_protocol.atop import Beam, raycast
from netsim_protocol.codec import decode_packet, encode_packet
from netsim_protocol.grid import Grid
from netsim_protocol.mappers import AtopMapper
from netsim_protocol.node import Node, NodeConfig
from netsim_protocol.pde import PacketBuilder
from netsim_protocol.records import Pose

CELL_M = 0.02
FINE_M = 0.01
BEAMS = 16
RANGE_M = 0.80  # 40 coarse cells
ROOM_M = 2.0
TILES = 13  # 13 * 8 * 2 cm = 2.08 m


class BoxWorld:
    """Axis-aligned boxes in a walled square room; rays are marched in 5 mm steps."""

    def __init__(self, rng: np.random.Generator, n_boxes: int = 10, n_poles: int = 6) -> None:
        boxes = [(0.0, 0.0, ROOM_M, 0.04), (0.0, ROOM_M - 0.04, ROOM_M, ROOM_M),
                 (0.0, 0.0, 0.04, ROOM_M), (ROOM_M - 0.04, 0.0, ROOM_M, ROOM_M)]
        for _ in range(n_boxes):
            w, h = rng.uniform(0.05, 0.30, size=2)
            x, y = rng.uniform(0.1, ROOM_M - 0.1 - w), rng.uniform(0.1, ROOM_M - 0.1 - h)
            boxes.append((x, y, x + w, y + h))
        for _ in range(n_poles):  # thin features: 1 cm poles
            x, y = rng.uniform(0.2, ROOM_M - 0.2, size=2)
            boxes.append((x, y, x + 0.01, y + 0.01))
        self.boxes = np.array(boxes)

    def inside(self, x: float, y: float, margin: float = 0.0) -> bool:
        b = self.boxes
        return bool(np.any((b[:, 0] - margin <= x) & (x <= b[:, 2] + margin)
                           & (b[:, 1] - margin <= y) & (y <= b[:, 3] + margin)))

    def cast(self, x: float, y: float, angle: float) -> tuple[float, bool]:
        steps = np.arange(1, int(RANGE_M / 0.005) + 1) * 0.005
        px, py = x + steps * math.cos(angle), y + steps * math.sin(angle)
        b = self.boxes
        hit = ((b[None, :, 0] <= px[:, None]) & (px[:, None] <= b[None, :, 2])
               & (b[None, :, 1] <= py[:, None]) & (py[:, None] <= b[None, :, 3])).any(axis=1)
        idx = np.flatnonzero(hit)
        if idx.size:
            return float(steps[idx[0]]), True
        return RANGE_M, False


def scan(world: BoxWorld, rng: np.random.Generator, x: float, y: float,
         heading: float) -> list[Beam]:
    beams = []
    for k in range(BEAMS):
        a = heading + 2 * math.pi * k / BEAMS
        dist, hit = world.cast(x, y, a)
        dist = max(0.0, dist + (rng.normal(0, 0.005) if hit else 0.0))  # 5 mm range noise
        x1, y1 = x + dist * math.cos(a), y + dist * math.sin(a)
        beams.append(Beam(int(x // FINE_M), int(y // FINE_M), int(x1 // FINE_M),
                          int(y1 // FINE_M), hit))
    return beams


def walk(world: BoxWorld, rng: np.random.Generator, ticks: int):
    """Yield (pose, beams) of a random walk at 20 Hz and 0.15 m/s."""
    x, y, heading = ROOM_M / 2, ROOM_M / 2, 0.0
    while world.inside(x, y, 0.05):
        x, y = rng.uniform(0.2, ROOM_M - 0.2, size=2)
    for _ in range(ticks):
        heading += rng.normal(0, 0.3)
        nx, ny = x + 0.0075 * math.cos(heading), y + 0.0075 * math.sin(heading)
        if world.inside(nx, ny, 0.04):
            heading += math.pi / 2 + rng.uniform(0, math.pi)
        else:
            x, y = nx, ny
        pose = Pose(int(x * 100), int(y * 100), int(heading / (2 * math.pi) * 256) % 256)
        yield pose, scan(world, rng, x, y, heading)


def per_call_us(fn, number: int) -> float:
    # CPU time of this process, not wall time: the box is shared, and contention inflates
    # wall time by whole factors while CPU time stays put.
    return min(timeit.repeat(fn, number=number, repeat=5, timer=time.process_time)) / number * 1e6


def bench_costs(rng: np.random.Generator) -> list[tuple[str, float]]:
    rows = []
    g = Grid(TILES, TILES)
    beams = []
    for a in np.linspace(0, 2 * math.pi, BEAMS, endpoint=False):
        span = max(abs(math.cos(a)), abs(math.sin(a)))  # 40 cells on the line, both ends in
        dx, dy = round(39 * math.cos(a) / span), round(39 * math.sin(a) / span)
        beams.append(Beam(100, 100, 100 + 2 * dx, 100 + 2 * dy, True))
    assert all(max(abs((b.x1 >> 1) - (b.x0 >> 1)), abs((b.y1 >> 1) - (b.y0 >> 1))) == 39
               for b in beams)
    rows.append(("raycast, 16 hit beams x 40 cells (carve + endpoint)",
                 per_call_us(lambda: raycast(g, beams), 200)))
    m = AtopMapper()
    rows.append(("ATOP mapper.apply (raycast + refinement trigger)",
                 per_call_us(lambda: m.apply(g, beams), 200)))
    # A full 110-byte packet from a mapped grid (no refresh, so deltas only).
    src = Grid(TILES, TILES)
    world = BoxWorld(rng)
    mapper = AtopMapper()
    for _, bs in walk(world, rng, 60):
        mapper.apply(src, bs)
    pde = PacketBuilder(1, budget_bytes=110, refresh_every_ticks=1 << 16)
    packets = [pde.build(src, k, Pose(0, 0, 0)) for k in range(40)]
    packets = [p for p in packets if p.wire_size >= 100] or packets
    frames = [encode_packet(p) for p in packets]
    p0, f0 = packets[0], frames[0]
    rows.append((f"encode_packet, {len(f0)} B, {len(p0.records)} records",
                 per_call_us(lambda: encode_packet(p0), 2000)))
    rows.append((f"decode_packet, {len(f0)} B", per_call_us(lambda: decode_packet(f0), 2000)))
    node = Node(NodeConfig(2, TILES, TILES))

    def merge_all() -> None:
        for f in frames:
            node.on_packet(f, 0)

    merge_all()
    fresh: list[Node] = []

    def merge_fresh() -> None:
        n = fresh.pop()
        for f in frames:
            n.on_packet(f, 0)

    fresh.extend(Node(NodeConfig(2, TILES, TILES)) for _ in range(6))
    t_fresh = min(timeit.repeat(merge_fresh, number=1, repeat=6,
                                timer=time.process_time)) / len(frames) * 1e6
    rows.append((f"node.on_packet, new data (avg of {len(frames)} full frames)", t_fresh))
    rows.append(("node.on_packet, duplicate (idempotent, nothing changes)",
                 per_call_us(merge_all, 20) / len(frames)))
    return rows


def bench_pde(seed: int, ticks: int, budget: int) -> dict[str, Any]:
    rng = np.random.default_rng(seed)
    world = BoxWorld(rng)
    grid = Grid(TILES, TILES)
    mapper = AtopMapper()
    # No refresh: deltas only. With budget 1470 every tick's deltas go out that tick; with
    # the paper's 110 they queue and a block's changes accumulate until it is the oldest.
    pde = PacketBuilder(1, budget_bytes=budget, refresh_every_ticks=1 << 16)
    changed = pde_bytes = pde_frames = raw_bytes = zlib_bytes = bitmap_bytes = 0
    by_enc = {0: [0, 0, 0], 1: [0, 0, 0], 2: [0, 0, 0]}  # enc -> records, changed cells, bytes
    packets = 0
    on_tick_s = 0.0
    node = Node(NodeConfig(3, TILES, TILES))
    for k, (pose, bs) in enumerate(walk(world, rng, ticks)):
        t0 = time.process_time()
        node.on_tick(k * 50, pose, bs)
        on_tick_s += time.process_time() - t0
        mapper.apply(grid, bs)
        snapshot = dict(grid.masks)
        packet = pde.build(grid, k, pose)
        if not packet.records:
            continue
        packets += 1
        raw = bytearray()
        for r in packet.records:
            key = r.tile_id * 4 + r.quadrant
            mask = snapshot[key]
            block = grid.block(key)
            for i in range(64):
                if mask >> i & 1:
                    raw += ((key * 64 + i) & 0xFFFF).to_bytes(2, "little") + bytes([block[i]])
            changed += mask.bit_count()
            pde_bytes += r._wire_size
            # What-if, not in spec v1: a BITMAP body (8-byte cell bitmap + the cells) as a
            # fourth choice for partial records.
            bitmap_bytes += (min(r._wire_size, 5 + 8 + mask.bit_count()) if r._enc == 1
                             else r._wire_size)
            tally = by_enc[r._enc]
            tally[0] += 1
            tally[1] += mask.bit_count()
            tally[2] += r._wire_size
        pde_frames += packet.wire_size
        raw_bytes += len(raw)
        zlib_bytes += len(zlib.compress(bytes(raw), 9))
    return {"ticks": ticks, "packets": packets, "changed": changed, "pde": pde_bytes,
            "pde_frames": pde_frames, "raw": raw_bytes, "zlib": zlib_bytes,
            "refined": len(grid.refined), "on_tick_us": on_tick_s / ticks * 1e6,
            "backlog_cells": sum(m.bit_count() for m in grid.masks.values()),
            "by_enc": by_enc, "bitmap": bitmap_bytes}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--ticks", type=int, default=1200, help="20 Hz ticks of exploration")
    args = ap.parse_args()
    if args.ticks < 1:
        raise SystemExit("--ticks must be >= 1")
    print(f"protocol stack costs (CPython, CPU time per call, best of 5; seed {args.seed})")
    for name, us in bench_costs(np.random.default_rng(args.seed)):
        print(f"  {name:<60s} {us:9.1f} us")
    for budget in (1470, 110):
        r = bench_pde(args.seed, args.ticks, budget)
        c = r["changed"]
        print(f"\nPDE compactness, budget {budget} B, no refresh: {r['ticks']} ticks of "
              f"random-walk exploration, {r['packets']} packets with records, {c} changed "
              f"cells sent ({r['backlog_cells']} still queued), {r['refined']} tiles refined")
        print(f"  node.on_tick in that run (map + pack + encode, budget 110): "
              f"{r['on_tick_us']:.1f} us/tick CPU")
        print(f"  {'encoding of the same deltas':<44s} {'bytes':>9s} {'B/changed cell':>15s} "
              f"{'vs raw':>7s} {'vs zlib':>8s}")
        rows = [("raw (2 B index + 1 B value per cell)", r["raw"]),
                ("zlib -9 of raw, one stream per packet", r["zlib"]),
                ("PDE records (record headers + bodies)", r["pde"]),
                ("PDE frames (+ 12 B header/CRC per packet)", r["pde_frames"]),
                ("what-if: PDE records + BITMAP body (not v1)", r["bitmap"])]
        for name, b in rows:
            print(f"  {name:<44s} {b:9d} {b / c:15.3f} {b / r['raw']:7.3f} "
                  f"{b / r['zlib']:8.3f}")
        for enc, name in ((1, "RLE"), (0, "FULL"), (2, "MAJ")):
            n, cells, b = r["by_enc"][enc]
            if n:
                print(f"    {name:<4s} records: {n:6d}, {cells / n:5.1f} changed cells and "
                      f"{b / n:5.1f} B per record, {b / cells:5.2f} B/changed cell")
        print(f"  goals: PDE records <= 0.5x raw: "
              f"{'met' if r['pde'] <= 0.5 * r['raw'] else 'MISSED'}"
              f"; <= 1.25x zlib -9: {'met' if r['pde'] <= 1.25 * r['zlib'] else 'MISSED'}")

if __name__ == "__main__":
    main()
