"""ROS map_server maps (PGM + YAML) as arenas.

The YAML subset map_server writes is a flat mapping of scalars plus one flow list (origin);
a strict reader of that subset (``parse_map_yaml``) avoids a YAML dependency and rejects
anything outside it with the file and the line. Semantics follow map_server's
``loadMapFromFile``: with ``negate: 0`` a pixel's occupancy probability is
``p = (255 - value) / 255`` (``value / 255`` with ``negate: 1``); ``p > occupied_thresh`` is
occupied, ``p < free_thresh`` free, anything between unknown. ``mode`` (trinary, scale, raw)
changes only how map_server publishes the in-between values; the ground truth here is the
same three-way split for every mode, except ``raw`` where the pixel value itself is the
occupancy in percent (0-100, anything else unknown). Image row 0 is the top of the map;
``origin`` is the pose of the lower-left pixel (its yaw must be 0 here).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from netsim.errors import UsageError, read_text_file
from netsim.world.arena import Arena

_REQUIRED = ("image", "resolution", "origin", "occupied_thresh", "free_thresh", "negate")
_OPTIONAL = ("mode",)
_MODES = ("trinary", "scale", "raw")


def _scalar(text: str) -> object:
    text = text.strip()
    if len(text) >= 2 and text[0] == text[-1] and text[0] in "'\"":
        return text[1:-1]
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def parse_map_yaml(text: str, origin: str) -> dict[str, object]:
    """Parse the flat map_server YAML subset: ``key: scalar`` and ``key: [a, b, c]`` lines.

    Args:
        text: the file's content.
        origin: the file name used in error messages.

    Raises:
        UsageError: on a line outside the subset or a duplicate key (names file and line).
    """
    out: dict[str, object] = {}
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].rstrip()
        if not line.strip():
            continue
        if line[0].isspace() or ":" not in line:
            raise UsageError(f"{origin}:{lineno}: expected 'key: value' (flat map_server YAML), "
                             f"got {raw.strip()!r}")
        key, value = line.split(":", 1)
        key = key.strip()
        value = value.strip()
        if key in out:
            raise UsageError(f"{origin}:{lineno}: duplicate key {key!r}")
        if value.startswith("["):
            if not value.endswith("]"):
                raise UsageError(f"{origin}:{lineno}: {key}: unterminated list {value!r}")
            items = [v for v in value[1:-1].split(",") if v.strip()]
            out[key] = [_scalar(v) for v in items]
        else:
            out[key] = _scalar(value)
    return out


def _number(meta: dict[str, object], key: str, origin: str, lo: float, hi: float) -> float:
    value = meta[key]
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise UsageError(f"{origin}: {key} = {value!r}; allowed: a number in [{lo}, {hi}]")
    if not (lo <= float(value) <= hi):
        raise UsageError(f"{origin}: {key} = {value}; allowed: [{lo}, {hi}]")
    return float(value)


def read_pgm(path: Path) -> tuple[np.ndarray, int]:
    """Read a binary PGM (P5) image as (uint16 array with rows top to bottom, maxval).

    Raises:
        UsageError: naming the file when it is missing, unreadable or not a valid P5 PGM.
    """
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise UsageError(f"{path}: cannot read the map image ({exc.strerror})") from exc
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
            raise UsageError(f"{path}: truncated PGM header (need magic, width, height, maxval)")
        tokens.append(data[start:pos])
    if tokens[0] != b"P5":
        raise UsageError(f"{path}: magic {tokens[0][:8]!r} is not a binary PGM; allowed: P5")
    try:
        width, height, maxval = (int(t) for t in tokens[1:4])
    except ValueError as exc:
        raise UsageError(f"{path}: PGM width/height/maxval are not integers") from exc
    if not (width > 0 and height > 0 and 0 < maxval < 65536):
        raise UsageError(f"{path}: PGM size {width}x{height} maxval {maxval}; allowed: "
                         "width, height >= 1 and maxval 1..65535")
    pos += 1  # exactly one whitespace byte separates the header from the raster
    depth = 1 if maxval < 256 else 2
    need = width * height * depth
    if len(data) - pos < need:
        raise UsageError(f"{path}: PGM raster has {len(data) - pos} bytes, needs {need} "
                         f"for {width}x{height}")
    dtype = np.uint8 if depth == 1 else np.dtype(">u2")
    pixels = np.frombuffer(data, dtype=dtype, count=width * height, offset=pos)
    return pixels.reshape(height, width).astype(np.uint16), maxval


def load_ros_map(yaml_path: str | Path, resolution_m: float | None = None,
                 unknown_as_occupied: bool = True) -> Arena:
    """Load a ROS map_server map as an arena.

    Args:
        yaml_path: the map's YAML file; its ``image`` is resolved against the YAML's folder.
        resolution_m: rescale: metres per pixel to use instead of the file's ``resolution``
            (e.g. 0.01 to treat a 5 cm/px building map as a 1 cm/px tabletop); the origin is
            scaled by the same factor.
        unknown_as_occupied: unknown pixels block robots (they are outside the mapped area);
            either way they are marked not ``known`` so metrics ignore them.

    Raises:
        UsageError: naming the file and the field for a missing or unreadable file, a wrong
            format, or inconsistent values.
    """
    path = Path(yaml_path)
    # Newlines as they are: parse_map_yaml splits with str.splitlines, which takes \r\n and \r.
    text = read_text_file(path, "the map YAML", "a ROS map_server .yaml file")
    meta = parse_map_yaml(text, str(path))
    missing = [k for k in _REQUIRED if k not in meta]
    if missing:
        raise UsageError(f"{path}: missing field(s) {', '.join(missing)}; map_server needs "
                         f"{', '.join(_REQUIRED)}")
    unknown = sorted(set(meta) - set(_REQUIRED) - set(_OPTIONAL))
    if unknown:
        raise UsageError(f"{path}: unknown field(s) {', '.join(unknown)}; allowed: "
                         f"{', '.join(_REQUIRED + _OPTIONAL)}")
    if not isinstance(meta["image"], str) or not meta["image"]:
        raise UsageError(f"{path}: image = {meta['image']!r}; allowed: a PGM file name")
    file_res = _number(meta, "resolution", str(path), 1e-6, 100.0)
    if file_res <= 0:
        raise UsageError(f"{path}: resolution = {file_res}; allowed: > 0")
    occ_t = _number(meta, "occupied_thresh", str(path), 0.0, 1.0)
    free_t = _number(meta, "free_thresh", str(path), 0.0, 1.0)
    if free_t >= occ_t:
        raise UsageError(f"{path}: free_thresh = {free_t} must be below occupied_thresh = "
                         f"{occ_t}")
    negate = meta["negate"]
    if negate not in (0, 1) or isinstance(negate, bool):
        raise UsageError(f"{path}: negate = {negate!r}; allowed: 0 or 1")
    mode = meta.get("mode", "trinary")
    if mode not in _MODES:
        raise UsageError(f"{path}: mode = {mode!r}; allowed: {', '.join(_MODES)}")
    origin = meta["origin"]
    if (not isinstance(origin, list) or len(origin) != 3
            or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in origin)):
        raise UsageError(f"{path}: origin = {origin!r}; allowed: [x, y, yaw] numbers")
    if origin[2] != 0:
        raise UsageError(f"{path}: origin yaw = {origin[2]}; allowed: 0 (rotated maps are not "
                         "supported)")
    if resolution_m is not None and not (1e-4 <= resolution_m <= 10.0):
        raise UsageError(f"rescale of {path}: resolution_m = {resolution_m}; allowed: "
                         "1e-4 to 10 m per pixel")
    pixels, maxval = read_pgm(path.parent / meta["image"])
    values = pixels.astype(np.float64)
    if mode == "raw":
        occupied = (values > occ_t * 100) & (values <= 100)
        free = values < free_t * 100
    else:
        p = values / maxval if negate else (maxval - values) / maxval
        occupied = p > occ_t
        free = p < free_t
    occupied = np.flipud(occupied)
    free = np.flipud(free)
    known = occupied | free
    if unknown_as_occupied:
        occupancy = occupied | ~known
    else:
        occupancy = occupied
    scale = 1.0 if resolution_m is None else resolution_m / file_res
    res = file_res * scale
    # Rounded to a picometre so that e.g. -10 m * (0.01 / 0.05) reads -2.0, not -1.999...
    origin_m = (round(float(origin[0]) * scale, 12), round(float(origin[1]) * scale, 12))
    return Arena(occupancy, res, origin_m,
                 f"map:{path.parent.name}", known)
