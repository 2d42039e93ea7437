"""ROS occupancy maps (YAML + PGM/PNG/... image) as arenas, read as map_server or Nav2 reads them.

A map is a YAML file (any valid YAML, read with PyYAML ``safe_load``; keys map_server does not
know are ignored, as map_server ignores them) naming an ``image`` (resolved against the YAML's
folder; an absolute path is taken as is). Images: PGM P5 and P2 at 8 or 16 bits (read here),
and whatever Pillow opens (PNG in grey, grey + alpha, RGB, RGBA, palette, 16-bit grey; ...).

Two loaders' semantics (``loader``; the scenario's ``arena.map_loader``, default ``nav2``,
decision 0854) decide each pixel's class from its channels:

- ``map_server`` (ROS 1 ``loadMapFromFile``): the mean of R, G, B, with the alpha byte averaged
  in only in trinary mode; ``negate`` flips the mean; raw mode takes the (negated) mean itself;
  otherwise ``occ = (255 - mean) / 255``.
- ``nav2`` (``nav2_map_server`` ``map_io``): the mean of R, G, B, with the opacity averaged in
  only in trinary mode; ``shade = mean / 255``, ``occ = shade`` if negate else ``1 - shade``;
  scale mode makes a pixel that is not fully opaque unknown; raw mode takes
  ``round(shade * 255)`` of the UN-negated shade.

Both compare the thresholds strictly: ``occ > occupied_thresh`` is occupied, ``occ <
free_thresh`` free. The ground truth here is three-way: scale mode's in-between values are
unknown, and a raw value 0..100 is a percentage held against the thresholds (anything else is
unknown). 16-bit images keep their precision (``255`` above reads as the image's maxval).

Image row 0 is the top of the map; ``origin`` is the pose of the lower-left pixel. A nonzero
yaw rotates the raster once at load into an axis-aligned raster over its bounding box,
conservatively (`rotate_classes`, decision 0855); the arena's origin is then the bounding
box's lower-left corner.
"""

from __future__ import annotations

import io
import math
import re
from pathlib import Path
from typing import Any

import numpy as np
from netsim_protocol import detmath

from netsim.errors import UsageError, read_text_file
from netsim.world.arena import Arena

_REQUIRED = ("image", "resolution", "origin", "occupied_thresh", "free_thresh", "negate")
_MODES = ("trinary", "scale", "raw")
#: The loaders whose pixel semantics a map can be read with (``arena.map_loader``).
MAP_LOADERS = ("nav2", "map_server")
DEFAULT_MAP_LOADER = "nav2"

#: Cell classes of a loaded map (the OccupancyGrid's three-way split).
OCCUPIED, FREE, UNKNOWN = 1, 0, -1

# yaml-cpp (which both loaders use) reads a scalar as a number whatever its YAML tag, so
# ``resolution: "0.05"`` and ``resolution: 5e-2`` (a string to PyYAML's YAML 1.1 resolver)
# are numbers to map_server: accept the decimal numerals they would accept, nothing looser.
_NUMERAL = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")


def parse_map_yaml(text: str, origin: str) -> dict[str, Any]:
    """Parse a map YAML (any valid YAML) into its top-level mapping.

    Args:
        text: the file's content.
        origin: the file name used in error messages.

    Raises:
        UsageError: on YAML that does not parse (names file and line) or is not a mapping.
    """
    import yaml

    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"{origin}:{mark.line + 1}" if mark is not None else origin
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise UsageError(f"{where}: not valid YAML ({problem}); allowed a ROS map YAML "
                         "file") from None
    if not isinstance(doc, dict):
        raise UsageError(f"{origin}: holds {type(doc).__name__}, not a mapping of keys; "
                         f"allowed a ROS map YAML with {', '.join(_REQUIRED)}")
    return {str(k): v for k, v in doc.items()}


def _read_map_yaml(path: Path) -> dict[str, Any]:
    """Read and parse the map YAML (the one place that reads its text)."""
    text = read_text_file(path, "the map YAML", "a ROS map_server .yaml file")
    return parse_map_yaml(text, str(path))


def _as_number(value: object) -> float | None:
    if isinstance(value, bool):
        return None
    if isinstance(value, int | float):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, str) and _NUMERAL.fullmatch(value.strip()):
        out = float(value)
        return out if math.isfinite(out) else None
    return None


def _number(meta: dict[str, Any], key: str, origin: str, lo: float, hi: float) -> float:
    value = _as_number(meta[key])
    if value is None:
        raise UsageError(f"{origin}: {key} = {meta[key]!r}; allowed: a number in [{lo}, {hi}]")
    if not (lo <= value <= hi):
        raise UsageError(f"{origin}: {key} = {value}; allowed: [{lo}, {hi}]")
    return value


# ---- images -------------------------------------------------------------------------------

def _pgm(data: bytes, where: str) -> tuple[np.ndarray, int]:
    """Decode a P5 or P2 PGM: (uint16 array (h, w) with rows top to bottom, maxval)."""
    tokens: list[bytes] = []
    pos = 0
    while len(tokens) < 4:
        while pos < len(data) and data[pos : pos + 1].isspace():
            pos += 1
        if pos < len(data) and data[pos : pos + 1] == b"#":
            while pos < len(data) and data[pos : pos + 1] not in (b"\n", b"\r"):
                pos += 1
            continue
        start = pos
        while pos < len(data) and not data[pos : pos + 1].isspace():
            pos += 1
        if start == pos:
            raise UsageError(f"{where}: truncated PGM header (need magic, width, height, maxval)")
        tokens.append(data[start:pos])
    magic = tokens[0]
    try:
        width, height, maxval = (int(t) for t in tokens[1:4])
    except ValueError:
        raise UsageError(f"{where}: PGM width/height/maxval are not integers") from None
    if not (width > 0 and height > 0 and 0 < maxval < 65536):
        raise UsageError(f"{where}: PGM size {width}x{height} maxval {maxval}; allowed: "
                         "width, height >= 1 and maxval 1..65535")
    pos += 1  # exactly one whitespace byte separates the header from the raster
    count = width * height
    if magic == b"P5":
        depth = 1 if maxval < 256 else 2
        need = count * depth
        if len(data) - pos < need:
            raise UsageError(f"{where}: PGM raster has {len(data) - pos} bytes, needs {need} "
                             f"for {width}x{height}")
        dtype = np.uint8 if depth == 1 else np.dtype(">u2")
        pixels = np.frombuffer(data, dtype=dtype, count=count, offset=pos).astype(np.uint16)
    else:  # P2: decimal samples separated by whitespace (comments tolerated, as Pillow does)
        text = re.sub(rb"#[^\r\n]*", b" ", data[pos:])
        words = text.split()
        if len(words) < count:
            raise UsageError(f"{where}: PGM (P2) raster has {len(words)} samples, needs "
                             f"{count} for {width}x{height}")
        if not all(w.isdigit() and len(w) <= 5 for w in words[:count]):
            bad = next(w for w in words[:count] if not (w.isdigit() and len(w) <= 5))
            raise UsageError(f"{where}: PGM (P2) sample {bad[:12]!r} is not an integer "
                             f"0..{maxval}")
        pixels = np.array([int(w) for w in words[:count]], dtype=np.uint32)
    over = np.flatnonzero(pixels > maxval)
    if over.size:
        row, col = divmod(int(over[0]), width)
        raise UsageError(f"{where}: PGM pixel (row {row}, column {col}) = {int(pixels[over[0]])} "
                         f"exceeds maxval {maxval}")
    return pixels.reshape(height, width).astype(np.uint16), maxval


def read_pgm(path: Path) -> tuple[np.ndarray, int]:
    """Read a PGM (P5 or P2, 8 or 16 bits) as (uint16 array, rows top to bottom, maxval).

    Raises:
        UsageError: naming the file when it is missing, unreadable or not a valid PGM.
    """
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise UsageError(f"{path}: cannot read the map image ({exc.strerror})") from None
    if data[:2] not in (b"P5", b"P2"):
        raise UsageError(f"{path}: magic {data[:8]!r} is not a PGM; allowed: P5, P2")
    return _pgm(data, str(path))


def _pillow(data: bytes, where: str) -> tuple[np.ndarray, int]:
    """Decode any image Pillow opens into (uint16 channels (h, w, n), maxval).

    n is 1 (grey), 2 (grey + alpha), 3 (RGB) or 4 (RGBA); palettes become RGB or RGBA.
    """
    from PIL import Image

    img: Image.Image
    try:
        opened = Image.open(io.BytesIO(data))
        opened.load()
        img = opened
    # Pillow's decoders signal a broken file with many types (UnidentifiedImageError, OSError,
    # SyntaxError, ValueError, EOFError, struct.error, DecompressionBombError ...): all mean
    # "this is not an image we can read".
    except Exception as exc:
        raise UsageError(f"{where}: not a readable image ({type(exc).__name__}: "
                         f"{str(exc).splitlines()[0] if str(exc) else 'no detail'}); allowed: "
                         "PGM (P5, P2) or an image Pillow opens (PNG ...)") from None
    mode = img.mode
    transparent = "transparency" in img.info
    if mode in ("I;16", "I;16L", "I;16B", "I;16N", "I"):
        arr = np.asarray(img).astype(np.int64)
        if arr.size and (int(arr.min()) < 0 or int(arr.max()) > 65535):
            raise UsageError(f"{where}: {mode} image values {int(arr.min())}..{int(arr.max())}; "
                             "allowed: 0..65535")
        return arr.astype(np.uint16)[:, :, None], 65535
    if mode in ("1", "L") and not transparent:
        img = img.convert("L")
    elif mode in ("1", "L", "LA", "La"):
        img = img.convert("LA")
    elif mode in ("RGBA", "RGBa", "PA") or (mode in ("P", "RGB") and transparent):
        img = img.convert("RGBA")
    elif mode in ("P", "RGB", "RGBX", "CMYK", "YCbCr", "LAB", "HSV"):
        img = img.convert("RGB")
    else:
        raise UsageError(f"{where}: image mode {mode!r} (e.g. floating-point samples); allowed: "
                         "grey, grey + alpha, RGB, RGBA, palette, 16-bit grey")
    arr = np.asarray(img, dtype=np.uint8)
    if arr.ndim == 2:
        arr = arr[:, :, None]
    return arr.astype(np.uint16), 255


def read_image(path: Path, yaml_path: Path | None = None) -> tuple[np.ndarray, int]:
    """Read a map image as (uint16 channels (h, w, n), rows top to bottom; maxval).

    Args:
        path: the resolved image path.
        yaml_path: the YAML that named it (errors name both).

    Raises:
        UsageError: naming the YAML and the image path when the image is missing or unreadable.
    """
    where = f"{yaml_path}: image {path}" if yaml_path is not None else str(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise UsageError(f"{where}: cannot read the map image ({exc.strerror})") from None
    if data[:2] in (b"P5", b"P2"):
        grey, maxval = _pgm(data, where)
        return grey[:, :, None], maxval
    return _pillow(data, where)


# ---- pixel semantics ----------------------------------------------------------------------

def classify(channels: np.ndarray, maxval: int, *, mode: str, negate: bool,
             occupied_thresh: float, free_thresh: float,
             loader: str = DEFAULT_MAP_LOADER) -> np.ndarray:
    """Return each pixel's class (int8 OCCUPIED / FREE / UNKNOWN), rows as in the image.

    Args:
        channels: (h, w, n) samples 0..maxval; n = 1 grey, 2 grey + alpha, 3 RGB, 4 RGBA.
        maxval: the samples' full scale (255 for 8-bit images).
        mode: trinary, scale or raw.
        negate: the YAML's negate.
        occupied_thresh: occupied above this occupancy (strictly).
        free_thresh: free below this occupancy (strictly).
        loader: ``nav2`` or ``map_server`` semantics (module docstring).
    """
    c = channels.astype(np.float64)
    n = c.shape[2]
    has_alpha = n in (2, 4)
    top = float(maxval)
    # Grey stands for R = G = B, as both image libraries expand it (3 g / 3 is g exactly).
    rgb_sum = c[:, :, 0] * 3.0 if n <= 2 else c[:, :, 0] + c[:, :, 1] + c[:, :, 2]
    alpha = c[:, :, n - 1] if has_alpha else None
    if mode == "trinary" and alpha is not None:
        mean = (rgb_sum + alpha) / 4.0
    else:
        mean = rgb_sum / 3.0
    out = np.full(mean.shape, UNKNOWN, dtype=np.int8)
    if mode == "raw":
        if loader == "map_server":
            value = top - mean if negate else mean
            # map_server truncates the (negated) mean into an int; 16 bits scale to 8 first.
            percent = np.floor(value if maxval == 255 else value * 255.0 / top)
        else:
            # Nav2: std::round (half away from zero) of the un-negated shade times 255.
            percent = np.floor(mean / top * 255.0 + 0.5)
        valid = (percent >= 0) & (percent <= 100)
        out[valid & (percent > occupied_thresh * 100)] = OCCUPIED
        out[valid & (percent < free_thresh * 100)] = FREE
        return out
    if loader == "map_server":
        avg = top - mean if negate else mean
        occ = (top - avg) / top
    else:
        shade = mean / top
        occ = shade if negate else 1.0 - shade
    out[occ > occupied_thresh] = OCCUPIED
    out[occ < free_thresh] = FREE
    if mode == "scale" and loader == "nav2" and alpha is not None:
        out[alpha != top] = UNKNOWN  # Nav2: a pixel that is not fully opaque is unknown
    return out


# ---- rotation -----------------------------------------------------------------------------

# A yaw within 1/100 pixel of a quarter turn at the raster's far edge is that quarter turn,
# done exactly (1.5708 for pi/2 must not thicken every wall by a pixel).
_SNAP_PX = 0.01
_EPS_PX = 1e-9  # overlaps and coverage thinner than this (in pixels) are rounding noise
_CHUNK = 1 << 20


def _quarter_turn(classes: np.ndarray) -> np.ndarray:
    """Rotate a raster (row 0 at the bottom) a quarter turn counter-clockwise."""
    return np.ascontiguousarray(classes[::-1].T)


def rotate_classes(classes: np.ndarray, yaw_rad: float) -> tuple[np.ndarray, tuple[float, float]]:
    """Rotate a class raster (row 0 at the bottom) by yaw about its lower-left corner.

    The result is axis-aligned over the rotated raster's bounding box, at the same cell size,
    conservatively: a target cell is occupied if any occupied source pixel overlaps it (so
    1-pixel poles survive); else unknown if any unknown source pixel overlaps it or the rotated
    raster does not cover it fully; else free.

    Returns:
        (the rotated classes, the bounding box's lower-left corner in source pixels, relative
        to the source's lower-left corner, in world axes).
    """
    ny, nx = classes.shape
    quarters = round(yaw_rad / (math.pi / 2))
    if abs(yaw_rad - quarters * (math.pi / 2)) * max(nx, ny) <= _SNAP_PX:
        out = classes
        for _ in range(quarters % 4):
            out = _quarter_turn(out)
        corner = {0: (0.0, 0.0), 1: (-float(ny), 0.0), 2: (-float(nx), -float(ny)),
                  3: (0.0, -float(nx))}[quarters % 4]
        return out, corner
    s, c = detmath.sincos(yaw_rad)
    # World (pixel units, origin at the source's lower-left) of source (u, v): (c u - s v,
    # s u + c v). The bounding box of the four corners:
    xs = (0.0, c * nx, -s * ny, c * nx - s * ny)
    ys = (0.0, s * nx, c * ny, s * nx + c * ny)
    bx0, by0 = min(xs), min(ys)
    tnx = max(1, math.ceil(max(xs) - bx0 - _EPS_PX))
    tny = max(1, math.ceil(max(ys) - by0 - _EPS_PX))
    out = np.full((tny, tnx), FREE, dtype=np.int8)

    # Coverage: a target cell is covered iff its four corners lie in the source rectangle
    # (in blocks of rows, so that a large raster needs no full-size float grids).
    gx = np.arange(tnx + 1, dtype=np.float64) + bx0
    rows = max(1, _CHUNK // (tnx + 1))
    for r0 in range(0, tny, rows):
        r1 = min(tny, r0 + rows)
        gy = np.arange(r0, r1 + 1, dtype=np.float64) + by0
        u = c * gx[None, :] + s * gy[:, None]
        v = -s * gx[None, :] + c * gy[:, None]
        inside = (u >= -_EPS_PX) & (u <= nx + _EPS_PX) & (v >= -_EPS_PX) & (v <= ny + _EPS_PX)
        covered = inside[:-1, :-1] & inside[:-1, 1:] & inside[1:, :-1] & inside[1:, 1:]
        out[r0:r1][~covered] = UNKNOWN

    # Extents of a unit square's projections: onto world x and y for a source pixel, onto the
    # source axes u and v for a target cell.
    px_lo, px_hi = min(0.0, c, -s, c - s), max(0.0, c, -s, c - s)
    py_lo, py_hi = min(0.0, s, c, s + c), max(0.0, s, c, s + c)
    cu_lo, cu_hi = min(0.0, c, s, c + s), max(0.0, c, s, c + s)
    cv_lo, cv_hi = min(0.0, -s, c, c - s), max(0.0, -s, c, c - s)
    for cls in (UNKNOWN, OCCUPIED):  # occupied last: it wins over unknown
        jj, ii = np.nonzero(classes == cls)
        for start in range(0, ii.size, _CHUNK):
            i = ii[start : start + _CHUNK].astype(np.float64)
            j = jj[start : start + _CHUNK].astype(np.float64)
            x0 = c * i - s * j - bx0  # the pixel's (u, v) = (i, j) corner, bbox-relative
            y0 = s * i + c * j - by0
            kx0 = np.floor(x0 + px_lo).astype(np.int64)
            ky0 = np.floor(y0 + py_lo).astype(np.int64)
            for dkx in range(3):  # a unit square's shadow spans at most 3 cells per axis
                kx = kx0 + dkx
                for dky in range(3):
                    ky = ky0 + dky
                    hit = ((kx >= 0) & (kx < tnx) & (ky >= 0) & (ky < tny)
                           & (x0 + px_lo < kx + 1 - _EPS_PX) & (x0 + px_hi > kx + _EPS_PX)
                           & (y0 + py_lo < ky + 1 - _EPS_PX) & (y0 + py_hi > ky + _EPS_PX))
                    wx = kx + bx0  # the cell's lower-left corner in world pixel units
                    wy = ky + by0
                    cu = c * wx + s * wy
                    cv = -s * wx + c * wy
                    hit &= ((cu + cu_lo < i + 1 - _EPS_PX) & (cu + cu_hi > i + _EPS_PX)
                            & (cv + cv_lo < j + 1 - _EPS_PX) & (cv + cv_hi > j + _EPS_PX))
                    out[ky[hit], kx[hit]] = cls
    return out, (bx0, by0)


# ---- the map ------------------------------------------------------------------------------

def _flag(meta: dict[str, Any], key: str, origin: str) -> bool:
    value = meta[key]
    if isinstance(value, bool):
        return value  # Nav2 reads negate: true/false as well as 0/1
    number = _as_number(value)
    if number not in (0.0, 1.0):
        raise UsageError(f"{origin}: {key} = {value!r}; allowed: 0 or 1 (or false, true)")
    return number == 1.0


def map_label(yaml_path: Path, resolution_m: float, file_resolution_m: float) -> str:
    """Name a loaded map and the scale it runs at, for the run's label."""
    path = Path(yaml_path)
    folder = path.resolve().parent.name
    name = f"{folder}/{path.name}" if folder else path.name
    label = f"map {name} at {resolution_m:g} m/px"
    if resolution_m != file_resolution_m:
        label += f" (the file's {file_resolution_m:g} m/px rescaled)"
    return label


def load_ros_map(yaml_path: str | Path, resolution_m: float | None = None,
                 unknown_as_occupied: bool = True,
                 loader: str = DEFAULT_MAP_LOADER) -> Arena:
    """Load a ROS map (map_server / Nav2 YAML and its image) as an arena.

    Args:
        yaml_path: the map's YAML file; its ``image`` is resolved against the YAML's folder.
        resolution_m: rescale: metres per pixel to use instead of the file's ``resolution``
            (e.g. 0.01 to treat a 5 cm/px building map as a 1 cm/px tabletop); the origin is
            scaled by the same factor.
        unknown_as_occupied: unknown pixels block robots (they are outside the mapped area);
            either way they are marked not ``known`` so metrics ignore them.
        loader: whose pixel semantics: ``nav2`` (default) or ``map_server`` (ROS 1).

    Raises:
        UsageError: naming the file and the key for a missing or unreadable file, a wrong
            format, or inconsistent values (image errors name the YAML and the image).
    """
    if loader not in MAP_LOADERS:
        raise UsageError(f"arena.map_loader = {loader!r}; allowed: {', '.join(MAP_LOADERS)}")
    path = Path(yaml_path)
    meta = _read_map_yaml(path)
    missing = [k for k in _REQUIRED if k not in meta]
    if missing:
        raise UsageError(f"{path}: missing key(s) {', '.join(missing)}; map_server needs "
                         f"{', '.join(_REQUIRED)}")
    image = meta["image"]
    if not isinstance(image, str) or not image.strip():
        raise UsageError(f"{path}: image = {image!r}; allowed: an image file name")
    file_res = _number(meta, "resolution", str(path), 1e-6, 100.0)
    if file_res <= 0:
        raise UsageError(f"{path}: resolution = {file_res}; allowed: > 0")
    occ_t = _number(meta, "occupied_thresh", str(path), 0.0, 1.0)
    free_t = _number(meta, "free_thresh", str(path), 0.0, 1.0)
    if free_t >= occ_t:
        raise UsageError(f"{path}: free_thresh = {free_t} must be below occupied_thresh = "
                         f"{occ_t}")
    negate = _flag(meta, "negate", str(path))
    mode = meta.get("mode", "trinary")
    if mode not in _MODES:
        raise UsageError(f"{path}: mode = {mode!r}; allowed: {', '.join(_MODES)}")
    origin = meta["origin"]
    pose = [p for p in map(_as_number, origin) if p is not None] if isinstance(
        origin, list) else []
    if not isinstance(origin, list) or len(origin) != 3 or len(pose) != 3:
        raise UsageError(f"{path}: origin = {origin!r}; allowed: [x, y, yaw] numbers")
    ox, oy, yaw = pose
    if not abs(yaw) <= detmath.TRIG_MAX_ABS:
        raise UsageError(f"{path}: origin yaw = {yaw}; allowed: |yaw| <= "
                         f"{detmath.TRIG_MAX_ABS:g} rad")
    if resolution_m is not None and not (1e-4 <= resolution_m <= 10.0):
        raise UsageError(f"rescale of {path}: resolution_m = {resolution_m}; allowed: "
                         "1e-4 to 10 m per pixel")
    image_path = Path(image)
    if not image_path.is_absolute():
        image_path = path.parent / image_path
    channels, maxval = read_image(image_path, path)
    classes = classify(channels, maxval, mode=mode, negate=negate, occupied_thresh=occ_t,
                       free_thresh=free_t, loader=loader)
    classes, (bx0, by0) = rotate_classes(np.flipud(classes), yaw)
    known = classes != UNKNOWN
    occupied = classes == OCCUPIED
    occupancy = occupied | ~known if unknown_as_occupied else occupied
    scale = 1.0 if resolution_m is None else resolution_m / file_res
    res = file_res * scale
    # Rounded to a picometre so that e.g. -10 m * (0.01 / 0.05) reads -2.0, not -1.999...
    origin_m = (round((ox + bx0 * file_res) * scale, 12),
                round((oy + by0 * file_res) * scale, 12))
    return Arena(occupancy, res, origin_m, map_label(path, res, file_res), known)
