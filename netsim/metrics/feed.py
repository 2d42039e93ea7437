"""What changed in the robots' maps, fanned out to the run's observers (decision 0910).

Both stacks keep, per node, the set of tiles whose coarse view rose since it was last taken
(`Grid.take_changed` / `ns_node_take_changed`), filled by every writer of a coarse cell: the
node's own tick and every merged frame. A take empties it, so a run with two observers that
read at different times (the update meter at every robot tick, the map series at every
sample) shares one `ChangeFeed`: what one reader takes is kept, per robot, as pending for
the others, and each reader gets the tiles that may have changed since its own last read
and their views only, instead of every robot's whole view.

A reader's first read of a robot is the whole view (`tiles` None), so a node that started
away from bottom is still seen exactly; nodes the caller does not mark exact (the run marks
the plain `Node` and the `FirmwareNode`; a study's wrapped node may write its map behind the
node's back) are always read whole. The readers compare the tiles they are given with the
views they kept, so the results are those of a whole-view compare by construction.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from netsim.errors import UsageError
from netsim.metrics.consensus import coarse_bytes


class ChangeFeed:
    """The robots' changed sets shared by `n_readers` readers (reader ids 0 .. n_readers-1).

    Args:
        nodes: the robots' nodes, in id order.
        n_readers: how many readers take from the feed, >= 1.
        exact: per robot, whether its node's changed set covers every change of its whole
            coarse view (`take_changed`, `coarse_views`, and `take_views` when it has one);
            None: no node is, every read is the whole view.
    """

    __slots__ = ("_nodes", "_fast", "_firmware", "_pending", "_started", "_others", "n_readers")

    def __init__(self, nodes: Sequence[Any], n_readers: int,
                 exact: Sequence[bool] | None = None) -> None:
        if not isinstance(n_readers, int) or n_readers < 1:
            raise UsageError(f"ChangeFeed: n_readers = {n_readers!r}; allowed an int >= 1")
        self._nodes = list(nodes)
        if exact is not None and len(exact) != len(self._nodes):
            raise UsageError(f"ChangeFeed: {len(exact)} exact flags for "
                             f"{len(self._nodes)} nodes")
        self._fast = [bool(x) for x in exact] if exact is not None else [False] * len(nodes)
        self._firmware = [hasattr(node, "take_views") for node in self._nodes]
        self.n_readers = n_readers
        # reader -> robot -> tiles another reader took since this reader's last read
        self._pending: list[list[set[int]]] = [[set() for _ in self._nodes]
                                               for _ in range(n_readers)]
        self._started = [[False] * len(self._nodes) for _ in range(n_readers)]
        # per reader, the other readers' pending sets (robot-indexed lists)
        self._others = [[self._pending[o] for o in range(n_readers) if o != r]
                        for r in range(n_readers)]

    def take(self, reader: int, robot: int) -> tuple[list[int] | None, bytes]:
        """Return (tiles, their views) for `reader`'s read of `robot`'s map.

        `tiles` (ascending) holds every tile whose view changed since this reader's last
        read of this robot (perhaps more); `views` their coarse views, 64 bytes each. None
        for `tiles`: `views` is the whole coarse view (a first read, or a node without an
        exact changed set).
        """
        node = self._nodes[robot]
        if not self._fast[robot]:
            return None, coarse_bytes(node)
        if self._firmware[robot]:
            tiles, views = node.take_views()
        else:
            tiles = node.take_changed()
            views = node.coarse_views(tiles)
        if tiles:
            for pending in self._others[reader]:
                pending[robot].update(tiles)
        pend = self._pending[reader][robot]
        if not self._started[reader][robot]:
            self._started[reader][robot] = True
            pend.clear()
            return None, coarse_bytes(node)
        if not pend:
            return tiles, views
        pend.update(tiles)
        union = sorted(pend)
        pend.clear()
        return union, node.coarse_views(union)
