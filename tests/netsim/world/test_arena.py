from pathlib import Path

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
from netsim.world.rosmap import load_ros_map, parse_map_yaml

REPO = Path(__file__).resolve().parents[3]
MAPS = REPO.parent / "shared" / "maps"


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


@pytest.mark.parametrize("name", ["turtlebot3_world", "depot"])
def test_ros_maps_load_in_place(name):
    yaml = MAPS / name / "map.yaml"
    if not yaml.is_file():
        pytest.skip(f"{yaml} is not present")
    arena = load_ros_map(yaml)
    assert arena.resolution_m == pytest.approx(0.05)
    assert arena.known.any() and (~arena.occupancy & arena.known).any()
    scaled = load_ros_map(yaml, resolution_m=0.01)
    assert scaled.resolution_m == pytest.approx(0.01)
    assert np.array_equal(scaled.occupancy, arena.occupancy)
    assert scaled.origin_m[0] == pytest.approx(arena.origin_m[0] / 5)
    if name == "turtlebot3_world":
        assert scaled.origin_m == (-2.0, -2.0)


def test_turtlebot_map_geometry():
    yaml = MAPS / "turtlebot3_world" / "map.yaml"
    if not yaml.is_file():
        pytest.skip(f"{yaml} is not present")
    arena = load_ros_map(yaml)
    assert arena.shape == (384, 384)
    assert arena.origin_m == (-10.0, -10.0)
    # The mapped area is small: most pixels are unknown (and blocked).
    assert arena.known.mean() < 0.2


def _write_map(tmp: Path, yaml_text: str, pgm: bytes | None) -> Path:
    if pgm is not None:
        (tmp / "m.pgm").write_bytes(pgm)
    path = tmp / "m.yaml"
    path.write_text(yaml_text)
    return path


GOOD = ("image: m.pgm\nresolution: 0.1\norigin: [1.0, 2.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n")


def _pgm(rows: list[list[int]], header: bytes = b"P5\n# c\n") -> bytes:
    h, w = len(rows), len(rows[0])
    return header + f"{w} {h}\n255\n".encode() + bytes(v for r in rows for v in r)


def test_small_map_semantics(tmp_path):
    # Row 0 of the image is the top: it becomes the last raster row.
    path = _write_map(tmp_path, GOOD, _pgm([[0, 254], [205, 254]]))
    arena = load_ros_map(path)
    assert arena.occupancy.tolist() == [[True, False], [True, False]]
    assert arena.known.tolist() == [[False, True], [True, True]]
    assert arena.origin_m == (1.0, 2.0)
    neg = _write_map(tmp_path, GOOD.replace("negate: 0", "negate: 1"), _pgm([[0, 254], [205, 254]]))
    assert load_ros_map(neg).occupancy.tolist() == [[True, True], [False, True]]


@pytest.mark.parametrize("yaml_text, pgm, match", [
    (GOOD.replace("resolution: 0.1\n", ""), b"", "missing field.*resolution"),
    (GOOD + "colour: red\n", b"", "unknown field.*colour"),
    (GOOD.replace("negate: 0", "negate: 2"), b"", "negate"),
    (GOOD.replace("free_thresh: 0.196", "free_thresh: 0.9"), b"", "free_thresh"),
    (GOOD.replace("[1.0, 2.0, 0.0]", "[1.0, 2.0]"), b"", "origin"),
    (GOOD.replace("[1.0, 2.0, 0.0]", "[1.0, 2.0, 0.5]"), b"", "yaw"),
    (GOOD + "mode: fancy\n", b"", "mode"),
    (GOOD.replace("resolution: 0.1", "resolution: abc"), b"", "resolution"),
    (GOOD, None, "m.pgm: cannot read"),
    (GOOD, b"P2\n2 1\n255\n0 0", "P5"),
    (GOOD, b"P5\n2 2\n255\n\x00", "raster has 1 bytes"),
    (GOOD, b"P5\n2", "truncated"),
    ("  image: m.pgm\n", b"", "key: value"),
])
def test_bad_maps_name_file_and_field(tmp_path, yaml_text, pgm, match):
    path = _write_map(tmp_path, yaml_text, pgm)
    with pytest.raises(UsageError, match=match):
        load_ros_map(path)


def test_missing_yaml_names_the_file(tmp_path):
    with pytest.raises(UsageError, match="nope.yaml"):
        load_ros_map(tmp_path / "nope.yaml")


def test_yaml_subset_parser():
    meta = parse_map_yaml("a: 1  # c\nb: 'x'\nc: [1, -2.5, 0]\n", "f")
    assert meta == {"a": 1, "b": "x", "c": [1, -2.5, 0]}
    with pytest.raises(UsageError, match="f:2: duplicate"):
        parse_map_yaml("a: 1\na: 2\n", "f")


def test_the_arena_registry_is_the_one_list_of_kinds():
    from netsim.scenario import ARENA_KINDS

    assert ARENA_KINDS == tuple(ARENAS)
    with pytest.raises(UsageError) as err:
        build_arena("moon")
    assert str(err.value).endswith("allowed: " + ", ".join(ARENAS))
    for kind in ARENAS:
        if kind != "map":  # needs a map file; covered by the ROS map tests
            assert isinstance(build_arena(kind, 3, width_m=1.0, height_m=1.0), Arena)
