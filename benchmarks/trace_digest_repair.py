"""Trace one `digest` run tick by tick: where the time between the settle start and agreement goes.

    .venv/bin/python benchmarks/trace_digest_repair.py [--sched ring] [--n 6] [--b 2]
        [--loss 0] [--duration 30] [--settle 10] [--set KEY=VALUE ...]

Runs the scripted-contacts scenario on the Python stack (the same bytes as the firmware:
tests/firmware/test_dissemination_differential.py) with wrappers around `DigestPolicy.select`
and `Node.on_received` that only observe. Prints, from the settle start to state agreement:

- the frames: sent, delivered, lost (loss draws and collisions, from the receptions table);
- what the frames carried: delta records, answer records, digest entries, bytes used of the
  budget; the answers that raised their receiver (useful) against those that did not;
- per (robot j, tile t) that j lacked at the settle start (against the final join): the tick
  j first sent the tile entry (0, t) (its request), the tick the first answer for t reached j
  after that, and when t became final at j; the summary splits the wait into "before the
  request" (the Trickle fire and the descent of the hash tree) and "request to repair"
  (answers waiting in the sender's sets, lost, or capped);
- 0972: what whole-block answers (and row-granular ones, a proposal) must carry to each
  robot against 0937's lacking record bytes, and the frame heard that could complete it;
- the answers delivered to a robot that still lacked some tile: whether they raised it, came
  for a tile it already held final, or carried nothing it lacked; and the frames delivered to
  such a robot without any answer.

Figures for a decision note, never a test.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

import numpy as np
from netsim_protocol import node as node_mod
from netsim_protocol._generated import PACKET_OVERHEAD_BYTES
from netsim_protocol.dissemination import digest as digest_mod

from netsim import api
from netsim.runs.engine_run import run_simulation
from netsim.scenario import apply_dotted

TICKS: list[dict[str, Any]] = []
"""One row per (robot, tick) packed: robot, tick, deltas, answer keys, entries, bytes."""
RX: list[dict[str, Any]] = []
"""One row per accepted frame: receiver, sender, receiver tick, per record (tile, raised)."""
NODES: dict[int, Any] = {}
ENTRY_KINDS: list[tuple[int, int, bool]] = []
"""(receiver tick, level, equal to the receiver's) per digest entry heard (1014)."""
HEARD: list[tuple[int, int, int, int]] = []
"""(receiver, sender, receiver tick, tile) per differing tile entry (0, t) heard (0946)."""


def _install() -> None:
    orig_select = digest_mod.DigestPolicy.select
    orig_pack = digest_mod.pack_deltas

    def pack_deltas(grid: Any, records: list[Any], left: int) -> int:
        out = orig_pack(grid, records, left)
        pack_deltas.n_deltas = len(records)  # type: ignore[attr-defined]
        return out

    orig_on_entries = digest_mod.DigestPolicy.on_entries

    def on_entries(self: Any, grid: Any, entries: Any, sender_id: int = 0) -> None:
        self.tree.refresh()
        h0 = self.tree.hashes[0]
        hs = self.tree.hashes
        for lv, i, h in entries:
            if lv == 0 and h0[i] != h:
                HEARD.append((self.trickle.robot_id, sender_id, grid.tick, i))
            ENTRY_KINDS.append((grid.tick, lv, hs[lv][i] == h))
        orig_on_entries(self, grid, entries, sender_id)

    digest_mod.DigestPolicy.on_entries = on_entries  # type: ignore[method-assign]

    def select(self: Any, grid: Any, tick_index: int) -> Any:
        hot_before = {4 * t + q for t in self.hot for q in range(4)}
        records, entries = orig_select(self, grid, tick_index)
        nd = getattr(pack_deltas, "n_deltas", 0)
        used = PACKET_OVERHEAD_BYTES + sum(r._wire_size for r in records)
        if entries:
            used += 1 + 7 * len(entries)
        TICKS.append({
            "robot": self.trickle.robot_id, "tick": tick_index, "deltas": nd,
            "seq": NODES[self.trickle.robot_id].seq if self.trickle.robot_id in NODES else -1,
            "answers": [4 * r.tile_id + r.quadrant for r in records[nd:]],
            "hot_before": hot_before,
            "delta_tiles": [r.tile_id for r in records[:nd]],
            "entries": [(lv, i) for lv, i, _h in entries], "bytes": used,
            "budget": self.budget_bytes, "pending_answers": len(self.pending_answers),
            "pending_entries": len(self.pending_entries), "hot": len(self.hot),
            "interval": self.trickle.interval_ticks})
        return records, entries

    digest_mod.pack_deltas = pack_deltas
    digest_mod.DigestPolicy.select = select  # type: ignore[method-assign]

    orig_on_received = node_mod.Node.on_received
    orig_init = node_mod.Node.__init__

    def init(self: Any, config: Any) -> None:
        orig_init(self, config)
        NODES[config.robot_id] = self

    # Every reception (Node.on_packet and the agents' shared decode, decision 1012) passes
    # through Node.on_received: watch it there.
    def on_received(self: Any, received: Any) -> bool:
        packet = received.packet
        grid = self.grid
        if packet is None or received.max_tile_id >= grid.n_tiles:
            return bool(orig_on_received(self, received))  # refused: the node counts it
        before = {r.tile_id: grid.lifted(r.tile_id) for r in packet.records}
        merged = bool(orig_on_received(self, received))
        RX.append({"robot": self.config.robot_id, "sender": packet.sender_id, "seq": packet.seq,
                   "tick": self.tick_index,
                   "records": [(r.tile_id, grid.lifted(r.tile_id) != before[r.tile_id])
                               for r in packet.records],
                   "entries": [(e.level, e.index) for e in (packet.digest or ())]})
        return merged

    node_mod.Node.__init__ = init  # type: ignore[method-assign]
    node_mod.Node.on_received = on_received  # type: ignore[method-assign]


def main(argv: list[str] | None = None) -> int:
    """Run the traced scenario and print the breakdown."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sched", default="ring")
    ap.add_argument("--n", type=int, default=6)
    ap.add_argument("--b", type=int, default=2)
    ap.add_argument("--loss", type=float, default=0.0)
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--settle", type=float, default=10.0)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args(argv)
    extra: dict[str, Any] = {}
    for item in args.set:
        key, _sep, value = item.partition("=")
        extra[key] = float(value) if "." in value else int(value) if value.isdigit() else value
    _install()
    cfg = api.load("contacts_ring", stack="python")
    params = {"stack.dissemination": "digest", "contacts.schedule": args.sched,
              "swarm.robots": args.n, "contacts.window_steps": args.b, "swarm.speed_mps": 0.0,
              "radio.loss": "bernoulli", "radio.loss_p": args.loss,
              "run.duration_s": args.duration, "run.settle_s": args.settle, **extra}
    cfg = apply_dotted(cfg, params, "trace_digest_repair")
    snap: dict[int, list[bytes]] = {}
    settle_tick = int(round(args.settle * cfg.swarm.rate_hz))

    # The map at the settle start: taken when every node's first settled tick packs.
    orig = digest_mod.DigestPolicy.select

    def select(self: Any, grid: Any, tick_index: int) -> Any:
        rid = self.trickle.robot_id
        if tick_index == settle_tick and rid not in snap:
            snap[rid] = [grid.lifted(t) for t in range(grid.n_tiles)]
        return orig(self, grid, tick_index)

    digest_mod.DigestPolicy.select = select  # type: ignore[method-assign]
    r = run_simulation(cfg)
    s = r.summary
    n = args.n
    period_s = 1.0 / cfg.swarm.rate_hz
    print(f"{args.sched} n={n} B={args.b} loss={args.loss}: state consensus "
          f"{s['state_consensus_time_s']} s after the settle start, bound "
          f"{s['consensus_lower_bound_s']} s (flood {s['consensus_flood_bound_s']}, bandwidth "
          f"{s['consensus_bandwidth_bound_s']}), lacking tiles max "
          f"{s.get('lacking_tiles_at_settle_max')}")
    if s["state_consensus_time_s"] is None or len(snap) < n:
        print("no agreement (or no settle snapshot): breakdown needs both")
        return 1
    end_tick = settle_tick + int(round(s["state_consensus_time_s"] / period_s)) + 1
    g0 = NODES[0].grid
    final = [g0.lifted(t) for t in range(g0.n_tiles)]
    lack = {(j, t) for j in range(n) for t in range(g0.n_tiles) if snap[j][t] != final[t]}
    per_robot = [sum(1 for jj, _ in lack if jj == j) for j in range(n)]
    print(f"settle tick {settle_tick}, agreement by tick {end_tick} "
          f"({end_tick - settle_tick} ticks); (robot, tile) pairs lacking at the settle "
          f"start: {len(lack)} (per robot {per_robot})")

    whole_block_account(r, g0, snap, final, lack, n, settle_tick, period_s,
                        cfg.stack.budget_bytes, s)

    # Frames: sent, delivered, lost.
    rec = r.receptions
    pk = r.packets.set_index("frame_id")
    t0_us, t1_us = int(args.settle * 1e6), int(end_tick * period_s * 1e6)
    win = pk[(pk["enqueue_us"] >= t0_us) & (pk["enqueue_us"] < t1_us)]
    rw = rec[rec["frame_id"].isin(win.index)]
    outcomes = rw["outcome"].value_counts().to_dict()
    print(f"frames sent in the window: {len(win)}; receptions by outcome: {outcomes}")

    ticks = [x for x in TICKS if settle_tick <= x["tick"] < end_tick]
    nd = sum(x["deltas"] for x in ticks)
    na = sum(len(x["answers"]) for x in ticks)
    ne = sum(len(x["entries"]) for x in ticks)
    used = np.array([x["bytes"] for x in ticks])
    full = sum(x["bytes"] > x["budget"] - 12 for x in ticks)
    with_ans = sum(bool(x["answers"]) for x in ticks)
    print(f"robot-ticks {len(ticks)}: delta records {nd}, answer records {na} "
          f"(ticks with an answer {with_ans}), entries {ne}; frame bytes mean "
          f"{used.mean():.1f} of {ticks[0]['budget']}, frames within 12 B of the budget {full}")
    pa = np.array([x["pending_answers"] for x in ticks])
    pe = np.array([x["pending_entries"] for x in ticks])
    print(f"pending answers per robot-tick mean {pa.mean():.1f} max {pa.max()}; "
          f"pending entries mean {pe.mean():.1f} max {pe.max()}")

    rx = [x for x in RX if settle_tick <= x["tick"] <= end_tick]
    useful = sum(raised for x in rx for _t, raised in x["records"])
    total = sum(len(x["records"]) for x in rx)
    print(f"records delivered in the window {total}, raised their receiver {useful} "
          f"({100 * useful / max(total, 1):.0f} %)")

    # Per lacking pair: request tick, first answer heard after it, fixed tick.
    req: dict[tuple[int, int], int] = {}
    for x in ticks:
        for lv, i in x["entries"]:
            if lv == 0 and (x["robot"], i) in lack:
                req.setdefault((x["robot"], i), x["tick"])
    fixed: dict[tuple[int, int], int] = {}
    first_rx: dict[tuple[int, int], int] = {}
    for x in RX:
        if x["tick"] < settle_tick:
            continue
        for t, raised in x["records"]:
            key = (x["robot"], t)
            if key in lack and raised:
                first_rx.setdefault(key, x["tick"])
    for j, t in lack:
        # The tick the tile became final at j: its last raise in the window.
        ts = [x["tick"] for x in RX if x["robot"] == j and x["tick"] >= settle_tick
              and any(tt == t and raised for tt, raised in x["records"])]
        fixed[(j, t)] = max(ts) if ts else -1
    waits_req = [req[k] - settle_tick for k in lack if k in req and req[k] <= fixed[k]]
    waits_fix = [fixed[k] - req[k] for k in lack if k in req and fixed[k] >= req[k]]
    before_req = [k for k in lack if k not in req or req[k] > fixed[k]]
    tot = [fixed[k] - settle_tick for k in lack if fixed[k] >= 0]
    print(f"lacking pairs fixed before any request of theirs (deltas, rotation or another "
          f"robot's request): {len(before_req)} of {len(lack)}")
    if waits_req:
        print(f"settle start -> request (tile entry sent), ticks: median "
              f"{int(np.median(waits_req))}, p90 {int(np.percentile(waits_req, 90))}, max "
              f"{max(waits_req)} over {len(waits_req)} pairs")
    if waits_fix:
        print(f"request -> final at the robot, ticks: median {int(np.median(waits_fix))}, p90 "
              f"{int(np.percentile(waits_fix, 90))}, max {max(waits_fix)}")
    if tot:
        print(f"settle start -> final, ticks: median {int(np.median(tot))}, p90 "
              f"{int(np.percentile(tot, 90))}, max {max(tot)}")

    # The answers delivered while their receiver still lacked something, by what became of them.
    by_seq = {(x["robot"], x["seq"]): x for x in TICKS}
    kinds = {"raised the receiver": 0, "receiver already final on the tile": 0,
             "receiver not final, sender held nothing it lacked": 0}
    frames_no_answer = {"answers pending at the sender": 0, "nothing pending": 0}
    for x in rx:
        j = x["robot"]
        if not any(jj == j and fixed[(jj, t)] >= x["tick"] for jj, t in lack):
            continue
        sent = by_seq.get((x["sender"], x["seq"]))
        if sent is None:
            continue
        if not sent["answers"]:
            frames_no_answer["answers pending at the sender" if sent["pending_answers"]
                             else "nothing pending"] += 1
        ans_tiles = {a >> 2 for a in sent["answers"]}
        for t, raised in x["records"][sent["deltas"]:]:
            if t not in ans_tiles:
                continue
            if raised:
                kinds["raised the receiver"] += 1
            elif (j, t) not in lack or fixed[(j, t)] < x["tick"]:
                kinds["receiver already final on the tile"] += 1
            else:
                kinds["receiver not final, sender held nothing it lacked"] += 1
    print("answers delivered to a robot that still lacked some tile: " +
          ", ".join(f"{k} {v}" for k, v in kinds.items()))
    print("frames with no answer delivered to such a robot: " +
          ", ".join(f"{k} {v}" for k, v in frames_no_answer.items()))
    why_useless(rx, by_seq, settle_tick, end_tick)
    repair_segments(lack, ticks, fixed, settle_tick)
    kinds_e: dict[tuple[int, bool], int] = {}
    for tick, lv, eq in ENTRY_KINDS:
        if settle_tick <= tick < end_tick:
            kinds_e[(lv, eq)] = kinds_e.get((lv, eq), 0) + 1
    print("1014 digest entries heard in the window, by (level, equal to the receiver's): " +
          ", ".join(f"L{lv} {'equal' if eq else 'differs'} {v}"
                    for (lv, eq), v in sorted(kinds_e.items())))
    return 0


def repair_segments(lack: set[tuple[int, int]], ticks: list[dict[str, Any]],
                    fixed: dict[tuple[int, int], int], settle_tick: int) -> None:
    """1014: per lacking (robot j, tile t), where the ticks from the settle start go.

    Segments, each from the end of the one before: (a) descent: until j first sends its
    tile entry (0, t); (b) request delivery: until a neighbour first hears it differing
    (j's sends not heard: no contact that tick, or lost); (c) answer queue: until that
    neighbour (or any robot that heard the request) first packs a record for t; (d) answer
    delivery: until the first record that raises j on t arrives; (e) the rest: until t is
    final at j (a tile of several blocks, or a raise that was not yet the join). A pair
    fixed before its own request (deltas, rotation, another robot's request) counts as
    "unasked" and is left out of the segments.
    """
    sent_req: dict[tuple[int, int], list[int]] = {}
    for x in ticks:
        for lv, i in x["entries"]:
            if lv == 0 and (x["robot"], i) in lack:
                sent_req.setdefault((x["robot"], i), []).append(x["tick"])
    heard_by: dict[tuple[int, int], list[tuple[int, int]]] = {}
    for recv, sender, tick, t in HEARD:
        if tick >= settle_tick and (sender, t) in lack:
            heard_by.setdefault((sender, t), []).append((tick, recv))
    packed: dict[tuple[int, int], list[int]] = {}
    for x in TICKS:
        if x["tick"] >= settle_tick:
            for t in {a >> 2 for a in x["answers"]} | set(x["delta_tiles"]):
                packed.setdefault((x["robot"], t), []).append(x["tick"])
    raised: dict[tuple[int, int], list[int]] = {}
    for x in RX:
        if x["tick"] >= settle_tick:
            for t, r in x["records"]:
                if r:
                    raised.setdefault((x["robot"], t), []).append(x["tick"])
    seg: dict[str, list[int]] = {k: [] for k in "abcde"}
    unasked = 0
    tries: list[int] = []
    for j, t in sorted(lack):
        fx = fixed[(j, t)]
        reqs = [k for k in sent_req.get((j, t), []) if k <= fx]
        if not reqs or fx < 0:
            unasked += 1
            continue
        r0 = reqs[0]
        hs = [(k, i) for k, i in heard_by.get((j, t), []) if r0 <= k <= fx]
        if not hs:
            unasked += 1
            continue
        h0, holder = hs[0]
        tries.append(sum(1 for k in reqs if k <= h0))
        ps = [k for k in packed.get((holder, t), []) if k >= h0]
        p0 = min(ps[0] if ps else fx, fx)
        rs = [k for k in raised.get((j, t), []) if k >= h0]
        u0 = max(min(rs[0] if rs else fx, fx), p0)
        seg["a"].append(r0 - settle_tick)
        seg["b"].append(h0 - r0)
        seg["c"].append(p0 - h0)
        seg["d"].append(u0 - p0)
        seg["e"].append(fx - u0)
    names = {"a": "descent (settle -> j sends (0, t))", "b": "request delivery (-> heard)",
             "c": "answer queue (-> holder packs t)", "d": "answer delivery (-> raises j)",
             "e": "rest (-> final)"}
    total = sum(sum(v) for v in seg.values())
    print(f"1014 repair segments over {len(seg['a'])} requested pairs ({unasked} unasked); "
          f"requests sent until heard: median {int(np.median(tries)) if tries else 0}")
    for k, v in seg.items():
        if v:
            print(f"    {names[k]}: median {np.median(v):.0f}, mean {np.mean(v):.1f}, p90 "
                  f"{np.percentile(v, 90):.0f} ticks; {100 * sum(v) / max(total, 1):.0f} % of "
                  f"the pair-ticks")


def whole_block_account(r: Any, g0: Any, snap: dict[int, list[bytes]], final: list[bytes],
                        lack: set[tuple[int, int]], n: int, settle_tick: int, period_s: float,
                        budget_bytes: int, s: dict[str, Any]) -> None:
    """0972: what a repair by whole-block answers must carry, beside 0937's bytes bound.

    Per robot j, W_j = the wire sizes of the final join's block records for every block j's
    view differs in at the settle start (a whole-block answer from a robot holding the join;
    one from a robot holding less is smaller but leaves j needing another), and the time of
    j's ceil(W_j / (budget - 13))-th frame heard after the settle start. The same for
    row-granular answers (a proposal, not built: the answerer would know which of a block's
    8 rows differ and send only those rows, one canonical RLE record). Estimates, not bounds
    (a delta relayed after the settle start carries only the cells its sender just gained),
    printed beside consensus_bytes_bound_s to show what the answer's form costs.
    """
    from netsim_protocol.cells import FULL_MASK, down
    from netsim_protocol.lattice import block_record

    from netsim.metrics.consensus import delivered_frames
    per_frame = budget_bytes - PACKET_OVERHEAD_BYTES
    whole = [0] * n
    rows = [0] * n
    for j, t in sorted(lack):
        mine = snap[j][t] if g0.stored[t] else bytes(down(snap[j][t]))
        for key in g0.block_keys(t):
            q = key & 3
            have, want = mine[q * 64:q * 64 + 64], g0.block(key)
            if have == want:
                continue
            size = block_record(g0, key, FULL_MASK).wire_size
            whole[j] += size
            # Row-granular: the rows that differ, as the codec encodes them (canonical RLE;
            # never larger than the whole block, which it becomes when every row differs).
            row_mask = sum(0xFF << (8 * y) for y in range(8)
                           if have[y * 8:y * 8 + 8] != want[y * 8:y * 8 + 8])
            rows[j] += min(size, block_record(g0, key, row_mask).wire_size)
    dl = delivered_frames(r.packets, r.receptions)
    t0_us = int(round(settle_tick * period_s * 1e6))

    def nth_frame_s(need_bytes: list[int]) -> float:
        worst_us = 0
        for j in range(n):
            need = -(-need_bytes[j] // per_frame)
            if need == 0:
                continue
            heard = np.sort(dl[(dl[:, 1] == j) & (dl[:, 3] >= t0_us), 3])
            if len(heard) >= need:
                worst_us = max(worst_us, int(heard[need - 1]) - t0_us)
        return worst_us / 1e6

    by = s.get("lacking_bytes_at_settle_max")
    for label, need in (("whole-block", whole), ("row-granular", rows)):
        print(f"0972 {label} account: bytes per robot {need}, max {max(need)} against 0937's "
              f"lacking record bytes max {by} (x{max(need) / by if by else float('nan'):.1f}); "
              f"frames of {per_frame} B needed max {-(-max(need) // per_frame)}; estimate "
              f"{nth_frame_s(need):.2f} s against consensus_bytes_bound_s "
              f"{s.get('consensus_bytes_bound_s')} s")


def why_useless(rx: list[dict[str, Any]], by_seq: dict[tuple[int, int], Any],
                settle_tick: int, end_tick: int) -> None:
    """0946: every answer record delivered in the window, by why it did or did not raise.

    An answer's trigger is the last differing tile entry (0, t) its sender heard before the
    tick it packed the answer (from any neighbour): no such request means the blind rotation
    of the sticky set. Delivered to the robot that asked: "answered already" when another
    frame raised that robot on t between its request and this answer, else "requester held
    it" (its tile differed for another block, or because it held more than the sender);
    delivered to another robot: "another robot asked" (the listener was not the requester).
    """
    heard: dict[tuple[int, int], list[tuple[int, int]]] = {}
    for recv, sender, tick, t in HEARD:
        heard.setdefault((recv, t), []).append((tick, sender))
    raised_at: dict[tuple[int, int], list[int]] = {}
    for x in RX:
        for t, raised in x["records"]:
            if raised:
                raised_at.setdefault((x["robot"], t), []).append(x["tick"])
    kinds: dict[str, int] = {}
    gap: list[int] = []
    for x in rx:
        sent = by_seq.get((x["sender"], x["seq"]))
        if sent is None or not sent["answers"]:
            continue
        i, j, k = x["sender"], x["robot"], sent["tick"]
        recs = x["records"][sent["deltas"]:]
        for key, (t, raised) in zip(sent["answers"], recs, strict=True):
            hot = key in sent["hot_before"]
            reqs = [(tk, r) for tk, r in heard.get((i, t), []) if tk < k]
            if raised:
                kind = "raised (hot)" if hot else "raised (rotation)"
            elif not reqs:
                kind = "useless: no request heard (rotation)"
            elif not hot:
                kind = "useless: rotation (the sticky rest)"
            else:
                tk, r = reqs[-1]
                gap.append(k - tk)
                if r != j:
                    kind = "useless: another robot asked (listener not the requester)"
                elif any(tk <= ts < x["tick"] for ts in raised_at.get((j, t), [])):
                    kind = "useless: the requester was answered already"
                else:
                    kind = "useless: the requester held the block already"
            kinds[kind] = kinds.get(kind, 0) + 1
    total = sum(kinds.values())
    print(f"0946: answer records delivered in the window {total}:")
    for kind, v in sorted(kinds.items()):
        print(f"    {kind}: {v} ({100 * v / max(total, 1):.0f} %)")
    if gap:
        print(f"    ticks from the request heard to the hot answer packed (useless ones): median "
              f"{int(np.median(gap))}, p90 {int(np.percentile(gap, 90))}")


if __name__ == "__main__":
    sys.exit(main())
