import numpy as np
import pytest

from netsim.errors import UsageError
from netsim.world.arena import (
    Arena,
    lab_hall_arena,
    open_arena,
    randomized_clutter_arena,
    tabletop_arena,
)
from netsim.world.arenas import ARENAS, build_arena


def _runs(occ: np.ndarray) -> int:
    """Thinnest horizontal run of occupied cells (for checking thin features exist)."""
    best = 10**9
    for row in occ:
        padded = np.concatenate([[False], row, [False]])
        d = np.diff(padded.astype(int))
        starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
        if starts.size:
            best = min(best, int((ends - starts).min()))
    return best


def test_clutter_is_seeded_and_has_thin_features():
    a = randomized_clutter_arena(7)
    b = randomized_clutter_arena(7)
    c = randomized_clutter_arena(8)
    assert np.array_equal(a.occupancy, b.occupancy)
    assert not np.array_equal(a.occupancy, c.occupancy)
    assert a.resolution_m == 0.01 and a.shape == (300, 300)
    assert _runs(a.occupancy) <= 2  # 1-2 cm poles / thin walls at 1 cm resolution
    # The deployment square in the centre is free.
    assert not a.occupancy[135:165, 135:165].any()


def test_paper_arenas_have_stated_sizes_and_free_space():
    t = tabletop_arena()
    assert (t.width_m, t.height_m) == pytest.approx((1.8, 1.2))
    h = lab_hall_arena()
    assert h.height_m == pytest.approx(4.0)
    assert h.width_m == pytest.approx(6.4)  # 6 m hall + 40 cm vestibule
    # Dais centre blocked, a seat leg present, the doorway open.
    assert h.occupancy[210, 300]
    assert h.occupancy[int(0.30 / 0.01), int(1.35 / 0.01)]
    assert not h.occupancy[45, 599]
    for arena in (t, h):
        assert (~arena.occupancy).mean() > 0.5


def test_arena_without_free_space_is_refused():
    with pytest.raises(UsageError, match="no free space"):
        Arena(np.ones((10, 10), dtype=bool), 0.01)
    with pytest.raises(UsageError, match="resolution_m"):
        Arena(np.zeros((10, 10), dtype=bool), 0.0)
    with pytest.raises(UsageError, match="width_m"):
        open_arena(width_m=0.0)
    with pytest.raises(UsageError, match="arena.kind"):
        build_arena("moon")


def test_the_arena_registry_is_the_one_list_of_kinds():
    from netsim.scenario import ARENA_KINDS

    assert ARENA_KINDS == tuple(ARENAS)
    with pytest.raises(UsageError) as err:
        build_arena("moon")
    assert str(err.value).endswith("allowed: " + ", ".join(ARENAS))
    for kind in ARENAS:
        if kind != "map":  # needs a map file; covered by test_rosmap.py
            assert isinstance(build_arena(kind, 3, width_m=1.0, height_m=1.0), Arena)
