"""ROS maps as map_server and Nav2 read them (netsim/world/rosmap.py; decisions 0854-0856).

Every image here is written byte by byte (PGM by hand, PNG from its chunks with zlib), never
with Pillow, and compared against classes worked out by hand from the two loaders' rules; the
two shared maps are read in place from ../shared/maps (skipped when absent).
"""

from __future__ import annotations

import math
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest
import yaml

from netsim.errors import UsageError
from netsim.world.rosmap import (
    FREE,
    MAP_LOADERS,
    OCCUPIED,
    UNKNOWN,
    classify,
    load_ros_map,
    parse_map_yaml,
    rotate_classes,
)

REPO = Path(__file__).resolve().parents[3]
MAPS = REPO / ".." / "shared" / "maps"
W, F, U = OCCUPIED, FREE, UNKNOWN  # wall, free, unknown

GOOD = ("image: m.pgm\nresolution: 0.1\norigin: [1.0, 2.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n")


def _pgm(rows: list[list[int]], magic: bytes = b"P5", maxval: int = 255) -> bytes:
    h, w = len(rows), len(rows[0])
    head = magic + b"\n# made by hand\n" + f"{w} {h}\n{maxval}\n".encode()
    if magic == b"P2":
        return head + "\n".join(" ".join(str(v) for v in r) for r in rows).encode() + b"\n"
    fmt = ">H" if maxval > 255 else "B"
    return head + b"".join(struct.pack(fmt, v) for r in rows for v in r)


def _png(rows: list[list[tuple[int, ...]]], color_type: int, bit_depth: int = 8,
         palette: list[tuple[int, int, int]] | None = None, trns: bytes | None = None) -> bytes:
    """A PNG from its chunks (PNG spec: signature, IHDR, PLTE, tRNS, IDAT, IEND)."""
    fmt = ">H" if bit_depth == 16 else "B"
    raw = b"".join(b"\0" + b"".join(struct.pack(fmt, s) for px in r for s in px) for r in rows)

    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))

    ihdr = struct.pack(">IIBBBBB", len(rows[0]), len(rows), bit_depth, color_type, 0, 0, 0)
    out = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr)
    if palette is not None:
        out += chunk(b"PLTE", bytes(v for rgb in palette for v in rgb))
    if trns is not None:
        out += chunk(b"tRNS", trns)
    return out + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")


def _write(tmp: Path, image: bytes | None, yaml_text: str = GOOD, name: str = "m.pgm") -> Path:
    if image is not None:
        (tmp / name).write_bytes(image)
    path = tmp / "m.yaml"
    path.write_text(yaml_text.replace("m.pgm", name))
    return path


def _classes(arena) -> list[list[int]]:
    """The arena's cells as classes, rows top to bottom like the image."""
    cls = np.where(arena.known, np.where(arena.occupancy, W, F), U)
    return np.flipud(cls).tolist()


# ---- images and pixel semantics ------------------------------------------------------------

def test_p5_trinary_rows_thresholds_and_origin(tmp_path):
    # occ = (255 - v) / 255: 0 -> 1.0 occupied; 254 -> 0.004 free; 205 -> 0.19608 is not below
    # free_thresh 0.196 (strict) -> unknown; 89 -> 0.651 occupied; 90 -> 0.647 unknown.
    arena = load_ros_map(_write(tmp_path, _pgm([[0, 254, 89], [205, 254, 90]])))
    assert _classes(arena) == [[W, F, W], [U, F, U]]
    assert arena.origin_m == (1.0, 2.0) and arena.resolution_m == 0.1
    # Raster row 0 is the image's bottom row; unknown cells block robots.
    assert arena.occupancy.tolist() == [[True, False, True], [True, False, True]]
    assert arena.known.tolist() == [[False, True, False], [True, True, True]]


@pytest.mark.parametrize("loader", MAP_LOADERS)
def test_negate_flips_the_shade(tmp_path, loader):
    path = _write(tmp_path, _pgm([[0, 254, 205]]), GOOD.replace("negate: 0", "negate: 1"))
    # occ = v / 255: 0 free, 254 occupied, 205 -> 0.804 occupied.
    assert _classes(load_ros_map(path, loader=loader)) == [[F, W, W]]
    path = _write(tmp_path, _pgm([[0, 254, 205]]), GOOD.replace("negate: 0", "negate: true"))
    assert _classes(load_ros_map(path, loader=loader)) == [[F, W, W]]


def test_p2_ascii_and_16_bit_pgm_read_as_the_8_bit_one(tmp_path):
    want = [[W, F, U], [F, F, W]]
    rows8 = [[0, 254, 205], [254, 250, 10]]
    assert _classes(load_ros_map(_write(tmp_path, _pgm(rows8, b"P2")))) == want
    rows16 = [[v * 257 for v in r] for r in rows8]  # 257 * 255 = 65535: the same shades
    assert _classes(load_ros_map(_write(tmp_path, _pgm(rows16, maxval=65535)))) == want
    assert _classes(load_ros_map(_write(tmp_path, _pgm(rows16, b"P2", 65535)))) == want
    # maxval 1000: occ = (1000 - v) / 1000.
    path = _write(tmp_path, _pgm([[0, 1000, 700, 850]], maxval=1000))
    assert _classes(load_ros_map(path)) == [[W, F, U, F]]


@pytest.mark.parametrize("loader", MAP_LOADERS)
def test_png_grey_rgb_palette_and_16_bit(tmp_path, loader):
    grey = _png([[(0,), (254,), (205,)]], color_type=0)
    assert _classes(load_ros_map(_write(tmp_path, grey, name="m.png"), loader=loader)) == [
        [W, F, U]]
    # The mean of R, G, B (not a luminance): yellow (255, 255, 0) has mean 170, occ 0.333 ->
    # unknown (its luminance 226 would be free); blue (0, 0, 255): mean 85, occ 0.667 ->
    # occupied; (200, 220, 240): mean 220, occ 0.137 -> free.
    rgb = _png([[(255, 255, 0), (0, 0, 255), (200, 220, 240)]], color_type=2)
    assert _classes(load_ros_map(_write(tmp_path, rgb, name="m.png"), loader=loader)) == [
        [U, W, F]]
    # A palette image reads its colours (not its indices): index 1 is white.
    pal = _png([[(0,), (1,), (2,)]], color_type=3,
               palette=[(0, 0, 0), (255, 255, 255), (255, 255, 0)])
    assert _classes(load_ros_map(_write(tmp_path, pal, name="m.png"), loader=loader)) == [
        [W, F, U]]
    g16 = _png([[(0,), (65535,), (205 * 257,)]], color_type=0, bit_depth=16)
    assert _classes(load_ros_map(_write(tmp_path, g16, name="m.png"), loader=loader)) == [
        [W, F, U]]


RGBA = [[(255, 255, 255, 255), (255, 255, 255, 0), (0, 0, 0, 0), (40, 40, 40, 255),
         (0, 0, 0, 128), (255, 255, 255, 128)]]


@pytest.mark.parametrize("loader", MAP_LOADERS)
def test_trinary_averages_the_alpha_in_for_both_loaders(tmp_path, loader):
    # mean of R, G, B, A: white opaque 255 free; white transparent 191.25 (occ 0.25) unknown;
    # black transparent 0 occupied; (40, 40, 40, 255): 93.75 (occ 0.632) unknown; black at
    # alpha 128: 32 (occ 0.875) occupied; white at 128: 223.25 (occ 0.125) free.
    path = _write(tmp_path, _png(RGBA, color_type=6), name="m.png")
    assert _classes(load_ros_map(path, loader=loader)) == [[F, U, W, U, W, F]]
    # Grey + alpha is R = G = B = grey with the same alpha.
    la = _png([[(255, 0), (40, 255), (0, 128), (255, 255)]], color_type=4)
    assert _classes(load_ros_map(_write(tmp_path, la, name="m.png"), loader=loader)) == [
        [U, U, W, F]]


@pytest.mark.parametrize("loader", MAP_LOADERS)
def test_a_palette_with_transparency_averages_its_alpha_in(tmp_path, loader):
    # tRNS gives index 1 (white) alpha 0: mean 191.25, occ 0.25 -> unknown; index 2 is white
    # and opaque (no tRNS entry) -> free; index 0 black opaque -> mean 63.75 -> occupied.
    pal = _png([[(0,), (1,), (2,)]], color_type=3,
               palette=[(0, 0, 0), (255, 255, 255), (255, 255, 255)], trns=bytes([255, 0]))
    assert _classes(load_ros_map(_write(tmp_path, pal, name="m.png"), loader=loader)) == [
        [W, U, F]]


def test_scale_mode_alpha_differs_between_the_loaders(tmp_path):
    path = _write(tmp_path, _png(RGBA, color_type=6), GOOD + "mode: scale\n", name="m.png")
    # Both leave the alpha out of the mean: (40, 40, 40) has occ 0.843 -> occupied.
    # map_server decides occupied/free before looking at the alpha; Nav2 makes every pixel
    # that is not fully opaque unknown.
    assert _classes(load_ros_map(path, loader="map_server")) == [[F, F, W, W, W, F]]
    assert _classes(load_ros_map(path, loader="nav2")) == [[F, U, U, W, U, U]]


def test_raw_mode_negate_differs_between_the_loaders(tmp_path):
    rows = [[10, 250, 90, 175]]
    plain = _write(tmp_path, _pgm(rows), GOOD + "mode: raw\n")
    # Raw: the value is a percentage; > 65 occupied, < 19.6 free, else (and > 100) unknown.
    for loader in MAP_LOADERS:
        assert _classes(load_ros_map(plain, loader=loader)) == [[F, U, W, U]]
    neg = _write(tmp_path, _pgm(rows), GOOD.replace("negate: 0", "negate: 1") + "mode: raw\n")
    # map_server negates first (255 - v: 245, 5, 165, 80); Nav2 uses the un-negated value.
    assert _classes(load_ros_map(neg, loader="map_server")) == [[U, F, U, W]]
    assert _classes(load_ros_map(neg, loader="nav2")) == [[F, U, W, U]]


def test_classify_rounds_raw_rgb_means_as_each_loader_does():
    # Mean of (10, 10, 11) = 10.333: map_server truncates to 10, Nav2 rounds to 10; mean of
    # (19, 20, 20) = 19.667: map_server 19 (free, < 19.6), Nav2 20 (unknown).
    px = np.array([[[19, 20, 20]]], dtype=np.uint16)
    kw = dict(mode="raw", negate=False, occupied_thresh=0.65, free_thresh=0.196)
    assert classify(px, 255, loader="map_server", **kw).tolist() == [[F]]
    assert classify(px, 255, loader="nav2", **kw).tolist() == [[U]]


# ---- rotation ------------------------------------------------------------------------------

def test_quarter_turn_is_exact_and_moves_the_origin(tmp_path):
    # Image [[a, b], [c, d]] turned a quarter counter-clockwise reads [[b, d], [a, c]].
    path = _write(tmp_path, _pgm([[0, 254], [254, 205]]),
                  GOOD.replace("[1.0, 2.0, 0.0]", f"[1.0, 2.0, {math.pi / 2!r}]"))
    arena = load_ros_map(path)
    assert _classes(arena) == [[F, U], [W, F]]
    assert arena.origin_m == (0.8, 2.0)  # the bounding box's lower-left: 2 px to the left
    # 1.5708 is within 1/100 px of a quarter turn on this raster: the same exact result.
    approx = _write(tmp_path, _pgm([[0, 254], [254, 205]]),
                    GOOD.replace("[1.0, 2.0, 0.0]", "[1.0, 2.0, 1.5708]"))
    assert _classes(load_ros_map(approx)) == _classes(arena)
    half = _write(tmp_path, _pgm([[0, 254], [254, 205]]),
                  GOOD.replace("[1.0, 2.0, 0.0]", f"[1.0, 2.0, {-math.pi!r}]"))
    assert _classes(load_ros_map(half)) == [[U, F], [F, W]]


def _square_hits(cells_shape, corner, yaw, pixel, samples=40):
    """Target cells that sampled points of a rotated source pixel fall in (an oracle)."""
    c, s = math.cos(yaw), math.sin(yaw)  # test-side oracle only: not on the run path
    hits = set()
    i, j = pixel
    for a in range(samples):
        for b in range(samples):
            u, v = i + (a + 0.5) / samples, j + (b + 0.5) / samples
            x, y = c * u - s * v - corner[0], s * u + c * v - corner[1]
            hits.add((int(math.floor(y)), int(math.floor(x))))
    return {h for h in hits if 0 <= h[0] < cells_shape[0] and 0 <= h[1] < cells_shape[1]}


def _clip(poly: list[tuple[float, float]], axis: int, bound: float, keep_above: bool):
    """Sutherland-Hodgman: the part of a polygon on one side of the line x[axis] = bound."""
    def inside(p):
        return p[axis] >= bound if keep_above else p[axis] <= bound

    def cut(p, q):
        t = (bound - p[axis]) / (q[axis] - p[axis])
        return (p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]))

    out = []
    for k, p in enumerate(poly):
        q = poly[(k + 1) % len(poly)]
        if inside(p):
            out.append(p)
        if inside(p) != inside(q):
            out.append(cut(p, q))
    return out


def _clip_area(poly: list[tuple[float, float]], x0: float, y0: float) -> float:
    """Area of a convex polygon inside the unit cell [x0, x0 + 1] x [y0, y0 + 1] (an oracle)."""
    for axis, bound, above in ((0, x0, True), (0, x0 + 1, False), (1, y0, True),
                               (1, y0 + 1, False)):
        poly = _clip(poly, axis, bound, above)
        if not poly:
            return 0.0
    n = len(poly)
    return abs(math.fsum(poly[k][0] * poly[(k + 1) % n][1] - poly[(k + 1) % n][0] * poly[k][1]
                         for k in range(n))) / 2


def _overlapped_cells(shape, corner, yaw, pixel) -> set[tuple[int, int]]:
    """Target cells a rotated source pixel overlaps with positive area (exact oracle)."""
    c, s = math.cos(yaw), math.sin(yaw)  # test-side oracle only: not on the run path
    i, j = pixel
    square = [(c * u - s * v - corner[0], s * u + c * v - corner[1])
              for u, v in ((i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1))]
    return {(iy, ix) for iy in range(shape[0]) for ix in range(shape[1])
            if _clip_area(square, ix, iy) > 1e-9}


@pytest.mark.parametrize("yaw", [math.pi / 6, -2.5, *np.linspace(0.05, 3.0, 10).tolist()])
def test_a_pole_occupies_exactly_the_cells_its_square_overlaps(yaw):
    for pixel in ((4, 4), (2, 5), (6, 1)):
        src = np.full((9, 9), FREE, dtype=np.int8)
        src[pixel[1], pixel[0]] = OCCUPIED
        out, corner = rotate_classes(src, yaw)
        occupied = {(int(a), int(b)) for a, b in np.argwhere(out == OCCUPIED)}
        assert occupied == _overlapped_cells(out.shape, corner, yaw, pixel), (yaw, pixel)


def test_a_one_pixel_pole_survives_a_30_degree_turn():
    src = np.full((21, 21), FREE, dtype=np.int8)
    src[10, 10] = OCCUPIED  # row 0 at the bottom: the pole at pixel (10, 10)
    yaw = math.pi / 6
    out, corner = rotate_classes(src, yaw)
    assert corner[1] == 0.0 and corner[0] == pytest.approx(-21 * 0.5)
    assert out.shape == (math.ceil(21 * (0.5 + math.sqrt(3) / 2)),) * 2  # 29 x 29
    occupied = {tuple(ix) for ix in np.argwhere(out == OCCUPIED)}
    # Every cell the pole's square reaches is occupied, and nothing far from it is.
    hits = _square_hits(out.shape, corner, yaw, (10, 10))
    assert hits and hits <= occupied and len(occupied) <= 9
    centre = (math.cos(yaw) * 10.5 - math.sin(yaw) * 10.5 - corner[0],
              math.sin(yaw) * 10.5 + math.cos(yaw) * 10.5 - corner[1])
    for iy, ix in occupied:
        assert abs(ix + 0.5 - centre[0]) < 2 and abs(iy + 0.5 - centre[1]) < 2
    # Corners of the bounding box are outside the rotated raster: unknown; the middle is free.
    assert out[0, 0] == UNKNOWN and out[-1, -1] == UNKNOWN and out[0, -1] == UNKNOWN
    assert out[14, 6] == FREE and (out == FREE).sum() > 300


def test_rotation_marks_partly_covered_and_unknown_overlaps_unknown():
    src = np.full((6, 8), FREE, dtype=np.int8)
    src[:, 0] = UNKNOWN
    out, corner = rotate_classes(src, 0.3)
    unknown = {tuple(ix) for ix in np.argwhere(out == UNKNOWN)}
    for j in range(6):
        assert _square_hits(out.shape, corner, 0.3, (0, j)) <= unknown
    assert not (out == OCCUPIED).any()
    # A free cell lies fully inside the rotated raster: all its corners map into [0, 8] x [0, 6].
    c, s = math.cos(0.3), math.sin(0.3)
    for iy, ix in np.argwhere(out == FREE):
        for dx in (0, 1):
            for dy in (0, 1):
                x, y = ix + dx + corner[0], iy + dy + corner[1]
                u, v = c * x + s * y, -s * x + c * y
                assert -1e-9 <= u <= 8 + 1e-9 and -1e-9 <= v <= 6 + 1e-9


def test_rotated_map_file_origin_is_the_bounding_box_corner(tmp_path):
    rows = [[254] * 10 for _ in range(4)]
    rows[1][3] = 0
    path = _write(tmp_path, _pgm(rows), GOOD.replace("[1.0, 2.0, 0.0]", "[1.0, 2.0, 0.5236]"))
    arena = load_ros_map(path)
    # The bounding box's lower-left corner: x at -sin(yaw) * 4 px, y at 0.
    assert arena.origin_m[0] == pytest.approx(1.0 - math.sin(0.5236) * 0.4, abs=1e-12)
    assert arena.origin_m[1] == pytest.approx(2.0, abs=1e-12)
    assert int((arena.occupancy & arena.known).sum()) >= 1
    assert arena.name == "map " + tmp_path.name + "/m.yaml at 0.1 m/px"


# ---- YAML ----------------------------------------------------------------------------------

META = {"image": "m.pgm", "resolution": 0.1, "origin": [1.0, 2.0, 0.0], "negate": 0,
        "occupied_thresh": 0.65, "free_thresh": 0.196, "mode": "trinary"}


def test_block_style_yaml_quoted_strings_comments_and_extra_keys(tmp_path):
    block = yaml.safe_dump({**META, "origin_frame": "map"}, default_flow_style=False)
    assert "- 1.0\n" in block  # origin as a block list
    want = [[W, F, U]]
    assert _classes(load_ros_map(_write(tmp_path, _pgm([[0, 254, 205]]), block))) == want
    text = ('# a map by hand\nimage: "m.pgm"   # quoted\nresolution: 5e-2\n'
            "origin:\n  - 1\n  - '2.0'\n  - 0\nnegate: false\noccupied_thresh: .65\n"
            "free_thresh: 0.196\nmode: 'trinary'\nsaved_by: {tool: gimp, version: [2, 10]}\n")
    arena = load_ros_map(_write(tmp_path, _pgm([[0, 254, 205]]), text))
    assert _classes(arena) == want and arena.resolution_m == 0.05 and arena.origin_m == (1, 2)


def test_image_is_resolved_against_the_yaml_folder(tmp_path, monkeypatch):
    (tmp_path / "img").mkdir()
    (tmp_path / "img" / "m.pgm").write_bytes(_pgm([[0, 254]]))
    path = tmp_path / "m.yaml"
    path.write_text(GOOD.replace("m.pgm", "img/m.pgm"))
    monkeypatch.chdir(tmp_path / "img")  # not the folder the image is relative to
    assert _classes(load_ros_map(path)) == [[W, F]]
    absolute = tmp_path / "abs.yaml"
    absolute.write_text(GOOD.replace("m.pgm", str(tmp_path / "img" / "m.pgm")))
    assert _classes(load_ros_map(absolute)) == [[W, F]]


def test_an_absolute_image_path_that_does_not_exist_names_yaml_and_path(tmp_path):
    gone = "/home/someone/maps/office.pgm"
    path = _write(tmp_path, None, GOOD.replace("m.pgm", gone))
    with pytest.raises(UsageError) as err:
        load_ros_map(path)
    assert str(err.value).startswith(f"{path}: image {gone}: cannot read the map image")


@pytest.mark.parametrize("yaml_text, image, match", [
    (GOOD.replace("resolution: 0.1\n", ""), b"", r"m\.yaml: missing key\(s\) resolution"),
    (GOOD.replace("resolution: 0.1", "resolution: [0.1]"), b"", r"m\.yaml: resolution = \[0.1\]"),
    (GOOD.replace("resolution: 0.1", "resolution: abc"), b"", "resolution = 'abc'"),
    (GOOD.replace("resolution: 0.1", "resolution: 0"), b"", "resolution = 0.0"),
    (GOOD.replace("resolution: 0.1", "resolution: .nan"), b"", "resolution = nan"),
    (GOOD.replace("negate: 0", "negate: 2"), b"", "negate = 2; allowed: 0 or 1"),
    (GOOD.replace("free_thresh: 0.196", "free_thresh: 0.9"), b"", "free_thresh = 0.9 must"),
    (GOOD.replace("occupied_thresh: 0.65", "occupied_thresh: 1.5"), b"", "occupied_thresh = 1.5"),
    (GOOD.replace("[1.0, 2.0, 0.0]", "[1.0, 2.0]"), b"", r"origin = \[1.0, 2.0\]"),
    (GOOD.replace("[1.0, 2.0, 0.0]", "[1.0, 2.0, east]"), b"", "origin = "),
    (GOOD.replace("[1.0, 2.0, 0.0]", "[1.0, 2.0, 1e9]"), b"", "origin yaw = 1000000000.0"),
    (GOOD + "mode: fancy\n", b"", "mode = 'fancy'; allowed: trinary, scale, raw"),
    (GOOD.replace("image: m.pgm", "image: 7"), b"", "image = 7"),
    (GOOD + "  bad: [\n", b"", r"m\.yaml:\d+: not valid YAML"),
    ("- image\n- m.pgm\n", b"", "holds list, not a mapping"),
    (GOOD, None, r"m\.yaml: image .*m\.pgm: cannot read the map image"),
    (GOOD, b"P5\n2 2\n255\n\x00", r"m\.yaml: image .*m\.pgm: PGM raster has 1 bytes"),
    (GOOD, b"P5\n2", "truncated PGM header"),
    (GOOD, b"P5\n2 1\n100\n\x00\xc8", r"pixel \(row 0, column 1\) = 200 exceeds maxval 100"),
    (GOOD, b"P2\n2 1\n255\n0 x\n", r"sample b'x' is not an integer"),
    (GOOD, b"P2\n2 1\n255\n0\n", "has 1 samples, needs 2"),
    (GOOD, b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR", r"m\.yaml: image .*m\.pgm: not a readable image"),
    (GOOD, b"GIF89a", "not a readable image"),
])
def test_bad_maps_name_file_and_key(tmp_path, yaml_text, image, match):
    path = _write(tmp_path, image, yaml_text)
    with pytest.raises(UsageError, match=match):
        load_ros_map(path)


def test_an_unknown_loader_is_refused(tmp_path):
    with pytest.raises(UsageError, match="arena.map_loader = 'ros3'; allowed: nav2, map_server"):
        load_ros_map(_write(tmp_path, _pgm([[0, 254]])), loader="ros3")


def test_missing_yaml_names_the_file(tmp_path):
    with pytest.raises(UsageError, match="nope.yaml: cannot read the map YAML"):
        load_ros_map(tmp_path / "nope.yaml")


def test_parse_map_yaml_reads_any_yaml_mapping():
    assert parse_map_yaml("a: 1  # c\nb: 'x'\nc:\n- 1\n- -2.5\n", "f") == {
        "a": 1, "b": "x", "c": [1, -2.5]}
    with pytest.raises(UsageError, match="f:2: not valid YAML"):
        parse_map_yaml("a: 1\n b: [\n", "f")


# ---- the two shared maps, read in place ----------------------------------------------------

def _shared(name: str) -> Path:
    path = MAPS / name / "map.yaml"
    if not path.is_file():
        pytest.skip(f"{path} is not present")
    return path


@pytest.mark.parametrize("loader", MAP_LOADERS)
@pytest.mark.parametrize("name", ["turtlebot3_world", "depot"])
def test_shared_maps_load_in_place(name, loader):
    arena = load_ros_map(_shared(name), loader=loader)
    assert arena.resolution_m == pytest.approx(0.05)
    assert arena.known.any() and (~arena.occupancy & arena.known).any()
    assert arena.name == f"map {name}/map.yaml at 0.05 m/px"
    scaled = load_ros_map(_shared(name), resolution_m=0.01, loader=loader)
    assert scaled.resolution_m == pytest.approx(0.01)
    assert np.array_equal(scaled.occupancy, arena.occupancy)
    assert scaled.origin_m[0] == pytest.approx(arena.origin_m[0] / 5)
    assert scaled.name == f"map {name}/map.yaml at 0.01 m/px (the file's 0.05 m/px rescaled)"
    if name == "turtlebot3_world":
        assert arena.shape == (384, 384) and arena.origin_m == (-10.0, -10.0)
        assert scaled.origin_m == (-2.0, -2.0)
        assert arena.known.mean() < 0.2  # the mapped area is small: most pixels are unknown
    else:
        assert arena.shape == (307, 604) and arena.origin_m == (0.0, 0.0)


def test_shared_map_rotated_keeps_every_wall_pixel(tmp_path):
    src = _shared("depot")
    image = (src.parent / "map.pgm").resolve()
    text = src.read_text().replace("map.pgm", str(image)).replace("[0.0, 0.0, 0]",
                                                                  "[0.0, 0.0, 0.5236]")
    (tmp_path / "depot30.yaml").write_text(text)
    plain = load_ros_map(src)
    turned = load_ros_map(tmp_path / "depot30.yaml")
    # Each occupied source pixel's centre lands in an occupied cell of the turned raster.
    c, s = math.cos(0.5236), math.sin(0.5236)
    iy, ix = np.nonzero(plain.occupancy & plain.known)
    u, v = (ix + 0.5) * 0.05, (iy + 0.5) * 0.05
    cx, cy = turned.cell_of(np.stack([c * u - s * v, s * u + c * v], axis=-1))
    assert (turned.occupancy & turned.known)[cy, cx].all()


# ---- malformed bytes -----------------------------------------------------------------------

@pytest.mark.parametrize("image", [
    _pgm([[0, 254, 205], [254, 0, 254]]),
    _pgm([[0, 254, 205], [254, 0, 254]], b"P2"),
    _pgm([[0, 65535, 300], [65535, 0, 65535]], maxval=65535),
    _png([[(0, 0, 0, 255), (255, 255, 255, 255)], [(9, 9, 9, 0), (255, 255, 255, 255)]], 6),
    _png([[(0,), (1,)], [(1,), (1,)]], 3, palette=[(0, 0, 0), (255, 255, 255)]),
], ids=["p5", "p2", "p5-16", "png-rgba", "png-palette"])
def test_corrupted_images_load_or_are_refused_with_a_usage_error(tmp_path, image):
    rng = np.random.default_rng(15)
    path = _write(tmp_path, image)
    for _ in range(150):
        data = bytearray(image)
        for _ in range(int(rng.integers(1, 4))):
            op = int(rng.integers(3))
            at = int(rng.integers(max(1, len(data))))
            if op == 0 and data:
                data[at] = int(rng.integers(256))
            elif op == 1:
                del data[at:]
            else:
                data[at:at] = bytes(rng.integers(0, 256, int(rng.integers(1, 8))).tolist())
        (tmp_path / "m.pgm").write_bytes(bytes(data))
        try:
            load_ros_map(path)
        except UsageError as exc:
            assert str(exc).startswith(f"{path}: image {tmp_path / 'm.pgm'}: ") or (
                "no free space" in str(exc)), exc
