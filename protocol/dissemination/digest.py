"""`digest`: decision 0810, hash-tree anti-entropy on a Trickle timer.

Per tick (0810 "Packing one tick's frame under digest", decisions 0838, 0865): first the
deltas, then up to answer_blocks_per_tick pending answers as full-state records into what the
deltas leave (the hot tiles' first: those a neighbour's tile entry showed it lacks, until that
neighbour is heard again: 0947), then
up to entries_per_tick pending digest entries (ascending (level, index), hashes read now) into
what is left. Received
entries (after the frame's records are merged) feed the Trickle counter and reset, and turn
differences into pending answers and entries (0810 "Receiving entries").

Both pending collections are sets bounded by the tree's size; the per-tick budgets bound
what they cost on air whatever a peer claims.
"""

from __future__ import annotations

import bisect
from collections.abc import Sequence
from itertools import compress, repeat
from typing import TYPE_CHECKING, TypeVar

from netsim_protocol._generated import (
    DIGEST_COUNT_BYTES,
    DIGEST_ENTRY_BYTES,
    DIGEST_HOT_TILES,
    LIMITS_MAX_RECORDS,
    PACKET_OVERHEAD_BYTES,
)
from netsim_protocol.cells import FULL_MASK, set_bits
from netsim_protocol.digest_tree import DigestTree
from netsim_protocol.dissemination.base import Dissemination, Entry
from netsim_protocol.grid import Grid
from netsim_protocol.lattice import block_record
from netsim_protocol.pde import pack_deltas
from netsim_protocol.records import TileRecord
from netsim_protocol.trickle import Trickle, jitter

if TYPE_CHECKING:
    from netsim_protocol.node import NodeConfig



_K = TypeVar("_K", int, tuple[int, int])


def _cyclic_after(keys: list[_K], last: _K, stutter: bool = False) -> list[_K]:
    """Sorted `keys` rotated to start after `last` (at `last` on a stutter tick: 0839)."""
    cut = bisect.bisect_left(keys, last) if stutter else bisect.bisect_right(keys, last)
    return keys[cut:] + keys[:cut]


class DigestPolicy(Dissemination):
    """One robot's digest state: the hash tree, the Trickle timer, pending entries/answers."""

    name = "digest"
    uses_digest = True

    def __init__(self, config: NodeConfig, grid: Grid) -> None:
        super().__init__(config, grid)
        d = config.digest
        self.answer_blocks_per_tick = d.answer_blocks_per_tick
        self.entries_per_tick = d.entries_per_tick
        self.tree = DigestTree(grid)
        self.trickle = Trickle(config.robot_id, d.imin_ticks, d.imax_ticks, d.k)
        self.pending_entries: set[tuple[int, int]] = set()
        self.pending_answers: set[int] = set()
        # Served cyclically after the last one sent, so a key re-requested every tick cannot
        # starve the larger ones (decision 0810, "Pending ... served").
        self.last_entry: tuple[int, int] = (-1, -1)
        self.last_answer = -1
        # Items that entered the sets because of a differing entry are sticky (decision
        # 0830): sent again every tick they are due until the neighbour agrees, or until the
        # swarm has been quiet for imax_ticks; then each leaves when it is next sent
        # (draining, decision 0839), so no item is dropped unsent. Only the Trickle-fired
        # root is one-shot: root_once says the root is in pending_entries for that reason.
        self.root_once = False
        # The tick (the receiver's grid.tick) a differing entry was last heard at, u32.
        self.last_differ_tick = 0
        self.draining = False
        # 0839: on a stutter tick both sets' service starts at the last item sent instead of
        # after it, so a rotation's period is not fixed and cannot alias with a periodic
        # link; never two stutter ticks in a row, so a rotation takes at most twice as long.
        self.stutter = False
        # 0865: the tiles a neighbour's differing tile entry showed it lacks, oldest first,
        # at most DIGEST_HOT_TILES; their pending answers go before the rest of the sticky set
        # (which still holds their keys: nothing is lost when a tile leaves the list).
        self.hot: list[int] = []
        # 0947: per hot tile, the robot whose tile entry last asked for it. The tile's answers
        # go first every tick until a frame from that robot is heard (on_frame): with
        # contacts that come and go the sender cannot know who hears its next frame, so an
        # answer goes out until the asker's next frame shows whether it still differs.
        self.hot_from: dict[int, int] = {}
        self.last_hot = -1
        # 1002: the sender of the last differing entry heard (our own id before any: no
        # frame comes from it). Only its equal entries count as consistency (on_entries).
        self.differ_from = config.robot_id
        # 1018 (a prototype, off by default): per block key, the cells a neighbour's merged
        # record showed it lacks (ours above its value), their masks OR-ed; one entry per
        # block (at most 4 per tile), served oldest first, each answered once as a masked
        # record of our current cells. Bounded by the map; a frame's budget bounds its cost.
        self.difference_answers = d.difference_answers
        self.diff_masks: dict[int, int] = {}
        self.diff_answers_sent = 0
        self._whole_sent: set[int] = set()

    def _begin_tick(self, tick_index: int) -> None:
        """0839 (b), then Trickle: a quiet imax_ticks makes the sets drain; a fire adds the root."""
        quiet_ticks = (tick_index - self.last_differ_tick) & 0xFFFFFFFF
        self.draining = quiet_ticks >= self.trickle.imax_ticks
        self.stutter = not self.stutter and bool(jitter(self.trickle.robot_id, tick_index) & 1)
        if self.trickle.begin_tick(tick_index):
            root = (self.tree.root, 0)
            if root not in self.pending_entries:
                self.pending_entries.add(root)
                self.root_once = True

    def select(self, grid: Grid, tick_index: int) -> tuple[list[TileRecord], list[Entry]]:
        """Return this tick's deltas and answers, and its entries (0838 packing order)."""
        tree = self.tree
        tree.refresh()  # this tick's own beams
        self._begin_tick(tick_index)
        left = self.budget_bytes - PACKET_OVERHEAD_BYTES
        records: list[TileRecord] = []
        draining = self.draining
        # 1. Deltas (0838: they are what the neighbours in range lack right now).
        left = pack_deltas(grid, records, left)
        # 2. Answers, into what the deltas leave: 1018's difference answers first (the
        # smallest, and exactly what a neighbour lacks), then the hot tiles' (0865).
        if self.diff_masks:
            left = self._pack_differences(grid, records, left)
        elif self._whole_sent:
            self._whole_sent.clear()
        left = self._pack_answers(grid, records, left, draining)
        # 3. Entries, into what is left.
        entries: list[Entry] = []
        if self.pending_entries:
            m = min(len(self.pending_entries), self.entries_per_tick,
                    (left - DIGEST_COUNT_BYTES) // DIGEST_ENTRY_BYTES)
            if m >= 1:
                chosen = _cyclic_after(sorted(self.pending_entries), self.last_entry,
                                       self.stutter)[:m]
                self.last_entry = chosen[-1]
                # Sent in ascending (level, index) order within the frame.
                chosen.sort()
                hashes = tree.hashes
                entries = [(lv, i, hashes[lv][i]) for lv, i in chosen]
                if self.root_once and chosen[-1][0] == tree.root:
                    # The root sorts last; the Trickle-fired root is one-shot.
                    self.pending_entries.discard(chosen[-1])
                    self.root_once = False
                if draining:
                    self.pending_entries.difference_update(chosen)
                self.entries_sent += m
        return records, entries

    def _pack_answers(self, grid: Grid, records: list[TileRecord], left: int,
                      draining: bool) -> int:
        """Step 2 (0865): the hot tiles' pending answers first, then the rest of the sticky set.

        With a = answer_blocks_per_tick >= 2 the passes are: hot (at most a - 1), the rest (what
        is left of a), hot again (what the first hot pass left): the rest's rotation keeps at
        least one slot a tick, and no slot goes unused; with a = 1: hot, then the rest,
        except on a stutter tick, when the rest goes first.
        Each list is cyclic after its own last key sent (at it on a stutter tick) and visited
        at most once; the first answer that does not fit ends step 2. Return what is left.
        """
        pending = self.pending_answers
        a = self.answer_blocks_per_tick
        # 0865: a hot tile with no pending answer left (drained or dropped) leaves the list.
        for t in [t for t in self.hot if not any(4 * t + q in pending for q in range(4))]:
            self._unhot(t)
        hot_keys = sorted(4 * t + q for t in self.hot for q in range(4) if 4 * t + q in pending)
        hot_set = set(hot_keys)
        rest_keys = sorted(pending - hot_set)  # a C-level difference (0996: speed only)
        lists = {True: _cyclic_after(hot_keys, self.last_hot, self.stutter),
                 False: _cyclic_after(rest_keys, self.last_answer, self.stutter)}
        cursor = {True: 0, False: 0}
        if a == 1 and self.stutter:
            passes = [(False, 1), (True, 1)]
        else:
            passes = [(True, max(a - 1, 1)), (False, a), (True, a)]
        sent = 0
        for is_hot, limit in passes:
            keys, n_pass = lists[is_hot], 0
            while cursor[is_hot] < len(keys) and n_pass < limit and sent < a:
                key = keys[cursor[is_hot]]
                t, q = key >> 2, key & 3
                if not grid.ranks[t] or (q and not grid.stored[t]):
                    cursor[is_hot] += 1
                    pending.discard(key)  # bottom, or no longer a block
                    continue
                if key in self._whole_sent:
                    cursor[is_hot] += 1  # 1018: gone whole as a difference answer this tick
                    continue
                rec = block_record(grid, key, FULL_MASK)
                if rec._wire_size > left or len(records) >= LIMITS_MAX_RECORDS:
                    self.answers_sent += sent
                    return left  # it stays pending; step 2 ends
                cursor[is_hot] += 1
                records.append(rec)
                left -= rec._wire_size
                grid.clear_mask(key)  # the record carries every cell
                if is_hot:
                    self.last_hot = key  # 0947: it stays hot until its asker is heard
                else:
                    self.last_answer = key
                if draining:
                    pending.discard(key)  # sent once more since it joined
                sent += 1
                n_pass += 1
        self.answers_sent += sent
        return left

    def _pack_differences(self, grid: Grid, records: list[TileRecord], left: int) -> int:
        """1018: the difference answers, oldest first, until one does not fit. Return what is left.

        Each goes once (the neighbour's next record of the block shows again what it still
        lacks); a block that became bottom or changed representation since is dropped.
        """
        diff = self.diff_masks
        self._whole_sent.clear()
        # This tick's deltas already carry our current values of their cells.
        carried: dict[int, int] = {}
        for r in records:
            k = 4 * r.tile_id + r.quadrant
            carried[k] = carried.get(k, 0) | r.mask
        for key in list(diff):
            t, q = key >> 2, key & 3
            mask = diff[key] & ~carried.get(key, 0)
            if not mask or not grid.ranks[t] or (q and not grid.stored[t]):
                del diff[key]
                continue
            rec = block_record(grid, key, mask)
            if mask != FULL_MASK:
                # A scattered mask can cost more RLE runs than the whole block's bytes.
                whole = block_record(grid, key, FULL_MASK)
                if whole._wire_size <= rec._wire_size:
                    rec = whole
            if rec.mask == FULL_MASK:
                self._whole_sent.add(key)  # step 2's whole-block pass skips it this tick
            if rec._wire_size > left or len(records) >= LIMITS_MAX_RECORDS:
                break
            records.append(rec)
            left -= rec._wire_size
            del diff[key]
            self.diff_answers_sent += 1
        return left

    def on_merged(self, grid: Grid, records: Sequence[TileRecord]) -> None:
        """1018: after the SCC merge, note each record's carried cells where ours are higher.

        The join is above the record's value, so a carried cell that differs from ours after
        the merge is one the sender lacks. Only a record in our tile's representation (coarse
        for a coarse tile, fine for a stored one) is compared; a coarse record of a stored
        tile, whose sender lacks the refinement, is left to the whole-block answers.
        """
        if not self.difference_answers:
            return
        diff = self.diff_masks
        stored = grid.stored
        for r in records:
            t = r.tile_id
            if r.fine != bool(stored[t]):
                continue
            key = 4 * t + (r.quadrant if r.fine else 0)
            block = grid.block(key)
            cells = r.cells
            if r.mask == FULL_MASK:
                if block == cells:
                    continue
                lack = 0
                for i in range(64):
                    if block[i] != cells[i]:
                        lack |= 1 << i
            else:
                lack = 0
                for j, i in enumerate(set_bits(r.mask)):
                    if block[i] != cells[j]:
                        lack |= 1 << i
            if lack:
                diff[key] = diff.get(key, 0) | lack

    def _unhot(self, t: int) -> None:
        """Tile t leaves the hot list (the others keep their order); its answers stay pending."""
        self.hot.remove(t)
        del self.hot_from[t]

    def on_frame(self, sender_id: int) -> None:
        """0947: a frame from sender_id was accepted: the tiles it asked for stop going first.

        Called after the frame's records are merged and before its entries are heard: if the
        sender still differs on such a tile and names it again, the tile is hot again.
        """
        hot_from = self.hot_from
        if sender_id not in hot_from.values():  # C-level: usually no hot tile is its (0996)
            return
        for t in [t for t in self.hot if hot_from[t] == sender_id]:
            self._unhot(t)

    def on_records(self, tiles: Sequence[int]) -> None:
        """Rehash these tiles at the next refresh."""
        self.tree.invalidate(tiles)

    def on_entries(self, grid: Grid, entries: Sequence[Entry], sender_id: int = 0) -> None:
        """Count, compare and turn differences into pending entries and answers (0810)."""
        if not entries:
            return
        self.entries_received += len(entries)
        tree = self.tree
        tree.refresh()  # the frame's records are merged: compare against the map as it is now
        hashes = tree.hashes
        root = tree.root
        trickle = self.trickle
        pending = self.pending_entries
        for level, index, h in entries:
            mine = hashes[level][index]
            if mine == h:
                # 1002: an equal entry says this sender agrees on the node, nothing about the
                # neighbour that last differed (a line's far side cannot hear this sender), so
                # only an equal root from that neighbour counts for Trickle's suppression and
                # starts 0839's drain.
                if level == root and sender_id == self.differ_from:
                    trickle.hear_consistent()
                    self.root_once = False
                    # 0839: this neighbour holds our whole state, so start draining now
                    # (unless a difference was heard this tick): each item still goes once.
                    if self.last_differ_tick != grid.tick & 0xFFFFFFFF:
                        self.last_differ_tick = (grid.tick - trickle.imax_ticks) & 0xFFFFFFFF
                # 0830 (a): this neighbour agrees on this node (from any sender: the neighbour
                # that differed keeps asking while it differs, 1002). The tile's answers stay
                # (0839): another neighbour may have asked for them; they leave by draining.
                if (level, index) in pending:
                    pending.discard((level, index))
                    if level == root:
                        self.root_once = False
                if level == 0 and index in self.hot:
                    self._unhot(index)  # 0865: a neighbour agrees; the answers stay sticky
                continue
            self.differ_from = sender_id
            trickle.hear_inconsistent()
            self.last_differ_tick = grid.tick & 0xFFFFFFFF
            if level == 0:
                if mine:
                    self.pending_answers.update(grid.block_keys(index))
                    if index not in self.hot:
                        if len(self.hot) == DIGEST_HOT_TILES:
                            # the oldest: its answers stay in the sticky set
                            self._unhot(self.hot[0])
                        self.hot.append(index)
                    # 0947: the latest asker; its next frame ends the tile's turn first.
                    self.hot_from[index] = sender_id
                pending.add((0, index))
            elif not mine:
                pending.add((level, index))
                if level == root:
                    self.root_once = False  # a root wanted by a difference is sticky
            else:
                # The non-zero children, (level - 1, j), added at C level (0996: speed only).
                kids = tree.children(level, index)
                pending.update(zip(repeat(level - 1),
                                   compress(kids, hashes[level - 1][kids.start:kids.stop])))
