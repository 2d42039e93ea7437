"""Map limits (decision 0886): a map beyond the wire's 65,535 tiles is exit 2 before `--out`,
naming the limit and what would fit; `arena.region` runs a rectangle of a large map."""

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from netsim.cli import main
from netsim.errors import UsageError
from netsim.metrics import truth
from netsim.metrics.truth import map_tiles
from netsim.runs import maplimits
from netsim.runs.swarm import scenario_arena
from netsim.scenario import load_scenario
from netsim.world.arena import Arena, randomized_clutter_arena

YAML = ("image: {image}\nresolution: {res}\norigin: [{ox}, {oy}, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n")


def write_map(folder: Path, nx: int, ny: int, res: float, ox: float = 0.0,
              oy: float = 0.0) -> Path:
    """A synthetic P5 floor: free inside a 1-pixel wall, a wall every 50 rows."""
    img = np.full((ny, nx), 254, np.uint8)
    img[0, :] = img[-1, :] = 0
    img[:, 0] = img[:, -1] = 0
    img[::50, nx // 3:] = 0
    (folder / "floor.pgm").write_bytes(b"P5\n%d %d\n255\n" % (nx, ny) + img.tobytes())
    path = folder / "floor.yaml"
    path.write_text(YAML.format(image="floor.pgm", res=res, ox=ox, oy=oy))
    return path


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def test_a_floor_beyond_the_wire_is_exit_2_naming_the_limit_and_what_fits(tmp_path, capsys):
    # 42 m x 42 m at 10 cm/px: 263 x 263 = 69,169 tiles of 0.16 m.
    yaml = write_map(tmp_path, 420, 420, 0.1, ox=-5.0, oy=2.0)
    out = tmp_path / "out"
    assert main(["run", "--map", str(yaml), "--out", str(out), "--no-progress",
                 "--stack", "firmware"]) == 2
    line = one_line(capsys.readouterr().err)
    assert "42 m x 42 m needs 263 x 263 = 69,169 tiles of 0.16 m" in line
    assert "a map holds at most 65,535 tiles (u16 tile ids on the wire)" in line
    assert ("run a region of at most 41.12 m x 40.8 m, e.g. --set "
            "'arena.region=[-5, 2, 36.12, 42.8]'") in line
    m = re.search(r"--set arena\.map_m_per_px=([0-9.]+) or less \(now 0\.1 m/px\)", line)
    assert m, line
    r = float(m.group(1))
    assert math.prod(map_tiles(Arena(np.zeros((420, 420), bool), r))) <= 65535
    assert math.prod(map_tiles(Arena(np.zeros((420, 420), bool), r * 1.02))) > 65535
    assert not out.exists()  # refused before anything was written


def test_the_advised_region_and_scale_fit(tmp_path):
    yaml = write_map(tmp_path, 420, 420, 0.1, ox=-5.0, oy=2.0)
    cfg = load_scenario(None, map=str(yaml),
                        sets=[("arena.region", "[-5, 2, 36.12, 42.8]", "--set")])
    arena = scenario_arena(cfg)
    assert math.prod(map_tiles(arena)) <= 65535
    assert arena.origin_m == (-5.0, 2.0)
    assert arena.shape == (408, 411)  # whole 10 cm cells, never beyond the region
    assert "region [-5, 2, 36.12, 42.8] m" in arena.name
    r = maplimits.largest_m_per_px(420, 420)
    scaled = scenario_arena(load_scenario(None, map=str(yaml),
                                          sets=[("arena.map_m_per_px", str(r), "--set")]))
    assert math.prod(map_tiles(scaled)) <= 65535


def test_a_region_too_large_names_the_region(tmp_path, capsys):
    yaml = write_map(tmp_path, 420, 420, 0.1)
    assert main(["run", "--map", str(yaml), "--out", str(tmp_path / "o"), "--no-progress",
                 "--set", "arena.region=[0, 0, 42, 41]"]) == 2
    line = one_line(capsys.readouterr().err)
    assert "arena.region = [0, 0, 42, 41] of map" in line
    assert "263 x 257 = 67,591 tiles" in line
    assert "map_m_per_px" not in line  # a region is cut at the file's scale
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(("value", "message"), [
    ("[1, 2, 3]", "--set arena.region: got [1, 2, 3]; allowed a list [x0, y0, x1, y1]"),
    ("[3, 0, 1, 2]", "--set arena.region: got [3, 0, 1, 2]; allowed a list"),
    ('[0, 0, "a", 2]', "--set arena.region: got [0, 0, 'a', 2]; allowed a list"),
    ("[0, 0, 1, true]", "--set arena.region: got [0, 0, 1, True]; allowed a list"),
    ("7", "--set arena.region: got 7; allowed a list"),
    ("[-1, 0, 2, 2]", "arena.region = [-1, 0, 2, 2]: outside the arena map"),
    ("[0, 0, 0.01, 2]", "arena.region = [0, 0, 0.01, 2]: narrower than one cell of the "
                        "arena (0.05 m)"),
])
def test_bad_regions_are_exit_2_naming_the_key(tmp_path, capsys, value, message):
    yaml = write_map(tmp_path, 60, 60, 0.05)  # 3 m x 3 m
    assert main(["run", "--map", str(yaml), "--out", str(tmp_path / "o"), "--no-progress",
                 "--set", f"arena.region={value}"]) == 2
    assert message in one_line(capsys.readouterr().err)
    assert not (tmp_path / "o").exists()


def test_a_region_in_a_scenario_file_is_checked_and_named(tmp_path, capsys):
    yaml = write_map(tmp_path, 60, 60, 0.05)
    scen = tmp_path / "s.toml"
    scen.write_text(f'[arena]\nkind = "map"\nmap = "{yaml.name}"\nregion = [0, 0, 1]\n')
    assert main(["run", str(scen), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    assert f"{scen}: arena.region: got [0, 0, 1]; allowed a list" in one_line(
        capsys.readouterr().err)


def test_a_region_of_a_procedural_arena_is_refused(tmp_path, capsys):
    assert main(["run", "--out", str(tmp_path / "o"), "--no-progress",
                 "--set", "arena.region=[0, 0, 1, 1]"]) == 2
    assert "arena.region: applies to kind = 'map'" in one_line(capsys.readouterr().err)
    assert not (tmp_path / "o").exists()


def test_a_procedural_arena_beyond_the_wire_is_exit_2_before_it_is_drawn(tmp_path, capsys):
    assert main(["run", "--out", str(tmp_path / "o"), "--no-progress", "--set",
                 "arena.width_m=100", "--set", "arena.height_m=50"]) == 2
    line = one_line(capsys.readouterr().err)
    assert ("arena.width_m x arena.height_m of randomized_clutter: 100 m x 50 m needs 625 x "
            "313 = 195,625 tiles") in line
    m = re.search(r"--set arena\.width_m=([0-9.]+) --set arena\.height_m=([0-9.]+)", line)
    assert m, line
    w, h = float(m.group(1)), float(m.group(2))
    assert math.prod(maplimits.tiles_of(w, h)) <= 65535
    assert not (tmp_path / "o").exists()


def test_a_region_runs_and_names_itself(tmp_path, capsys):
    yaml = write_map(tmp_path, 60, 60, 0.05, ox=1.0, oy=1.0)
    out = tmp_path / "out"
    assert main(["run", "--map", str(yaml), "--out", str(out), "--no-progress", "--robots", "2",
                 "--duration", "0.3", "--stack", "firmware",
                 "--set", "arena.region=[1.5, 1.5, 3.5, 3.0]"]) == 0
    assert "floor.yaml at 0.05 m/px, region [1.5, 1.5, 3.5, 3] m, 2 robots" in (
        capsys.readouterr().out)
    assert json.loads((out / "summary.json").read_text())["robots"] == 2


def test_cut_region_keeps_whole_cells_of_the_rectangle():
    rng = np.random.default_rng(4)
    occ = rng.random((50, 80)) < 0.2
    occ[10:20, 10:30] = False
    known = rng.random((50, 80)) < 0.95
    known[10:20, 10:30] = True
    arena = Arena(occ, 0.05, (2.0, -1.0), "a", known)
    cut = maplimits.cut_region(arena, (2.5, -0.5, 3.52, 0.26))
    assert cut.origin_m == (2.5, -0.5)
    assert np.array_equal(cut.occupancy, occ[10:25, 10:30])  # 0.76 m -> 15 cells, 1.02 -> 20
    assert np.array_equal(cut.known, known[10:25, 10:30])
    with pytest.raises(UsageError, match="outside the arena a"):
        maplimits.cut_region(arena, (2.0, -1.0, 6.01, 1.0))


def test_largest_fit_is_the_largest_region_of_the_map_s_shape():
    assert maplimits.largest_fit(263, 263) == (257, 255)
    assert maplimits.largest_fit(1000, 100) == (819, 80)
    assert maplimits.largest_fit(100, 50) == (100, 50)  # fits already
    for tx, ty in ((583, 590), (70000, 1), (300, 10000)):
        fx, fy = maplimits.largest_fit(tx, ty)
        assert fx * fy <= 65535 and fx <= tx and fy <= ty


def test_lattice_classes_in_bands_equal_one_band(monkeypatch):
    arena = randomized_clutter_arena(5, 3.3, 2.7)
    rng = np.random.default_rng(2)
    odd = Arena(rng.random((90, 70)) < 0.2, 0.037, (-0.3, 0.4), "odd", rng.random((90, 70)) < 0.9)
    whole = [truth.lattice_classes(a) for a in (arena, odd)]
    monkeypatch.setattr(truth, "BLOCK_SAMPLES", 1000)  # a block of one coarse row
    for a, cls in zip((arena, odd), whole, strict=True):
        assert np.array_equal(truth.lattice_classes(a), cls)
