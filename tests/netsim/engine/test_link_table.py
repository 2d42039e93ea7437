"""The batched link table's sets equal the per-sender path in every field (decision 1009).

`GeometricLinks._compute_all` builds one `LinkTable` per geometry version and makes a sender's
`LinkSet` from its rows only when asked for (views and list slices, no per-set conversion).
Every field the medium reads (arrays, lists, their dtypes, `power_mw_list`, `p_ok`) must be
what `_compute(s)` (the per-sender reference, a fresh `LinkSet`) gives, for senders alone,
in clusters, behind walls and beyond the matrix's size (the sweep).
"""

from __future__ import annotations

import numpy as np
import pytest

from netsim.engine.geometry import ArrayGeometry, WallRaster
from netsim.engine.links import GeometricLinks, LinkSet, LinkTable
from netsim.engine.loss import UnitDisk


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def _check(got: LinkSet, want: LinkSet) -> None:
    assert _same(got.rx, want.rx) and _same(got.cs, want.cs)
    assert _same(got.rssi_dbm, want.rssi_dbm)
    assert got.rx_list == want.rx_list and got.cs_list == want.cs_list
    assert got.rssi_list == want.rssi_list
    assert [type(v) for v in got.rx_list] == [type(v) for v in want.rx_list]
    assert got.p_ok is None and got.p_ok_list is None and want.p_ok is None
    assert np.array(got.power_mw_list()).tobytes() == np.array(want.power_mw_list()).tobytes()
    assert got.rx.flags.c_contiguous and got.cs.flags.c_contiguous


@pytest.mark.parametrize("n,walled,cs_range_m", [(30, True, 0.7), (30, False, None),
                                                (450, True, 0.5), (5, True, 0.6)])
def test_table_sets_equal_the_per_sender_sets(n: int, walled: bool, cs_range_m: float | None
                                              ) -> None:
    rng = np.random.default_rng(n)
    side = 1.2 * np.sqrt(n / 30)
    pos = rng.uniform(0, side, (n, 2))
    pos[-1] = (side + 5.0, side + 5.0)  # a sender nobody hears
    if n > 10:
        pos[:3] = pos[3]  # coincident stations (d = 0)
    walls = None
    if walled:
        raster = rng.random((int(side * 100) + 20, int(side * 100) + 20)) < 0.02
        walls = WallRaster(raster, 0.01, (-0.1, -0.1))
    geo = ArrayGeometry(pos, walls)
    links = GeometricLinks(UnitDisk(0.5, cs_range_m=cs_range_m), geo, rng)
    for step in range(3):
        if step:
            pos = pos + rng.normal(0, 0.03, pos.shape)
            geo.set_positions(pos)
        order = rng.permutation(n)  # senders ask in any order, each set made once
        for s in order.tolist():
            got = links.links(s, 0)
            assert links.links(s, 0) is got
            _check(got, links._compute(s))
        assert isinstance(links._cache, LinkTable)
    assert links.links(n - 1, 0).rx_list == []


def test_table_refuses_a_sender_out_of_range() -> None:
    empty = np.zeros(0, dtype=np.int64)
    table = LinkTable(2, empty, empty, np.zeros(0), empty.astype(bool), empty.astype(bool))
    assert table.get(2) is None and table.get(-1) is None
    assert table[1].rx_list == [] and table[0].cs.dtype == np.int64
    with pytest.raises(KeyError):
        table[2]
