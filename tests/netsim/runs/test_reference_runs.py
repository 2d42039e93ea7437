"""Seeded full runs keep their exact bytes: packets, receptions, ticks, maps, series, summary.

Speed work on the Python stack (decision 0700 and 0701) must not move a result by one bit, and
the C twins check bit-identity against this very Python code. The digests are of values in a
fixed binary form (decision 0806), and the runs obey the determinism rule (decision 0801), so
they hold on any CPU and on every supported CPython. Each case below is a seeded run
whose digests were recorded on the code before the speed work; a change that alters any frame,
reception, tick, map cell, trajectory sample, series value or summary figure fails here.

A deliberate change of behaviour (a new protocol rule, a different noise draw) changes these
digests legitimately: re-record them with

    PYTHONPATH=. python tests/netsim/runs/test_reference_runs.py

and say in the commit message why the results moved.
"""

from __future__ import annotations

import hashlib
import json
import math
import sys
from typing import Any

import numpy as np
import pandas as pd
import pytest

from netsim.runs.engine_run import RunResult, run_simulation
from netsim.scenario import build_config, load_scenario, with_overrides

# What was recorded: the columns and summary keys of the reference tree, minus the host's
# wall time. Columns or keys added later (new metrics) are not part of the reference; a
# change to any recorded one fails.
COLUMNS = {
    "packets": ["frame_id", "sender", "bytes", "enqueue_us", "start_us", "airtime_us", "status",
                "n_receivers", "n_delivered"],
    "receptions": ["frame_id", "receiver", "rssi_dbm", "outcome"],
    "ticks": ["robot", "tick", "start_us", "nominal_us", "compute_us", "overrun", "slip_us"],
    "timeseries": ["t_s", "iou", "coverage", "tfrr", "disagreement", "conflicts",
                   "bytes_on_air", "energy_j", "battery_soc"],
}
SUMMARY_KEYS = ["scenario", "robots", "seed", "stack", "mapper", "merge", "sim_s", "iou", "tfrr",
                "coverage", "coverage_union", "disagreement_final", "consensus_time_s",
                "packet_bytes_p50", "packet_bytes_p95", "packet_bytes_max", "packets_sent",
                "packets_delivered", "collisions", "queue_drops", "robot_collisions_per_hour",
                "tick_overruns", "frames_rejected", "measured_B_s"]


# Digests are of values, never of a library's representation: each column is written in one
# fixed binary form (int64 little-endian, IEEE-754 float64 little-endian with one NaN pattern,
# one byte per bool, length-prefixed UTF-8 for text), tagged by that form rather than by a dtype
# name, so an int32 column and an int64 column of the same numbers digest alike, and neither
# pandas' hashing nor numpy's dtype spelling can move a verdict.
_CANONICAL_NAN = np.frombuffer(np.float64(np.nan).tobytes(), dtype="<f8")[0]


def _values_bytes(values: Any) -> tuple[bytes, bytes]:
    """(form tag, bytes) of a 1-D sequence of values in the fixed binary form."""
    s = pd.Series(values)
    if len(s) and s.isna().all() and s.dtype == object:
        s = s.astype("float64")
    if pd.api.types.is_bool_dtype(s.dtype) and not s.isna().any():
        return b"bool", s.to_numpy(dtype=np.uint8).tobytes()
    if pd.api.types.is_integer_dtype(s.dtype) and not s.isna().any():
        return b"int64", s.to_numpy(dtype="<i8").tobytes()
    if pd.api.types.is_numeric_dtype(s.dtype) and not pd.api.types.is_bool_dtype(s.dtype):
        f = s.to_numpy(dtype="<f8", na_value=np.nan)
        f = np.where(np.isnan(f), _CANONICAL_NAN, f).astype("<f8")
        return b"float64", f.tobytes()
    out = bytearray()
    for v in s.astype(object).tolist():
        if v is None or (isinstance(v, float) and math.isnan(v)) or v is pd.NA:
            out += b"\xff\xff\xff\xff"
            continue
        b = str(v).encode("utf-8")
        out += len(b).to_bytes(4, "little") + b
    return b"utf8", bytes(out)


def _frame_digest(df: pd.DataFrame) -> str:
    h = hashlib.sha256()
    h.update(len(df).to_bytes(8, "little"))
    for col in df.columns:
        tag, data = _values_bytes(df[col])
        name = str(col).encode("utf-8")
        h.update(len(name).to_bytes(4, "little") + name + tag + b":")
        h.update(len(data).to_bytes(8, "little") + data)
    return h.hexdigest()[:16]


def _array_digest(a: np.ndarray) -> str:
    h = hashlib.sha256()
    a = np.asarray(a)
    h.update(repr(tuple(int(d) for d in a.shape)).encode())
    tag, data = _values_bytes(a.reshape(-1))
    h.update(tag + b":" + data)
    return h.hexdigest()[:16]


def _plain(v: Any) -> Any:
    """A summary value as a plain Python value (numpy scalars have version-dependent reprs)."""
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_plain(x) for x in v]
    return v


def run_digests(result: RunResult) -> dict[str, str]:
    """Digest every result of a run except the host's wall time."""
    summary = {k: _plain(result.summary[k]) for k in SUMMARY_KEYS}
    maps = hashlib.sha256()
    for m in result.maps:
        maps.update(_array_digest(m).encode())
    return {
        "packets": _frame_digest(result.packets[COLUMNS["packets"]]),
        "receptions": _frame_digest(result.receptions[COLUMNS["receptions"]]),
        "ticks": _frame_digest(result.ticks[COLUMNS["ticks"]]),
        "timeseries": _frame_digest(result.timeseries[COLUMNS["timeseries"]]),
        "maps": maps.hexdigest()[:16],
        "trajectory": _array_digest(result.trajectory),
        "commands": _array_digest(result.commands),
        "summary": hashlib.sha256(
            json.dumps(summary, sort_keys=True, allow_nan=True).encode()).hexdigest()[:16],
    }


def _dense(n: int, duration_s: float, seed: int) -> Any:
    """The benchmark's fixed density (40 robots per 2 m x 2 m room), as bench_full builds it."""
    cfg = load_scenario(None, robots=n, duration=duration_s, seed=seed)
    data = cfg.to_dict()
    scale = n / 40
    side = round(2.0 * math.sqrt(scale), 2)
    arena = data["arena"]
    arena["width_m"] = arena["height_m"] = side
    arena["obstacles"] = max(1, round(arena["obstacles"] * scale))
    arena["thin_obstacles"] = max(0, round(arena["thin_obstacles"] * scale))
    return build_config(data, f"reference dense n={n}")


CASES = {
    "default-8r-4s-seed0": lambda: load_scenario(None, robots=8, duration=4, seed=0),
    "default-8r-4s-seed1": lambda: load_scenario(None, robots=8, duration=4, seed=1),
    "default-8r-4s-seed2": lambda: load_scenario(None, robots=8, duration=4, seed=2),
    "dense-40r-2s-seed0": lambda: _dense(40, 2.0, 0),
    "logodds-mean-6r-3s-seed5": lambda: with_overrides(
        load_scenario(None, robots=6, duration=3, seed=5), mapper="logodds", merge="mean"),
    "bresenham-6r-3s-seed6": lambda: with_overrides(
        load_scenario(None, robots=6, duration=3, seed=6), mapper="bresenham"),
}

# Recorded before the speed work of decision 0701 (commit 967e788); re-recorded when decision
# 0405 changed the mapper, the sensing depth, the world gyro and the EKF noise on purpose; and
# re-recorded once more for the determinism rule (decisions 0801-0803: the project's own
# transcendental functions and draws, ordered sums, one seed root, quarter-dB RSSI), which moves
# every result on purpose, in the value digests of decision 0806; and re-recorded for wire v2
# (decision 0810: every frame one byte longer, so airtime, loss and hence everything after it
# moves); and once for this session's consensus work (decision 0831: `digest` is the default
# dissemination policy, so what every frame carries moves). The same digests hold on CPython
# 3.11, 3.12 and 3.13 and on any CPU.
REFERENCE: dict[str, dict[str, str]] = {
    "bresenham-6r-3s-seed6": {
        "commands": "9fdd9aca3f961c78",
        "maps": "ad1e6331e424feec",
        "packets": "cf31c7781c86d3ef",
        "receptions": "376a0c512071f923",
        "summary": "c29dc3158ad7aed9",
        "ticks": "a61394e44d81ae7b",
        "timeseries": "980365d2c1203edd",
        "trajectory": "0b4a7a570c995caa"
    },
    "default-8r-4s-seed0": {
        "commands": "b15ddbdfc9ecb881",
        "maps": "af5a305b4ff0e568",
        "packets": "b1fe5f266f140906",
        "receptions": "48584cde5eed7ee1",
        "summary": "fccb5b9d3b8854f5",
        "ticks": "ffb81170cb60f77c",
        "timeseries": "372cdfe1fca4baad",
        "trajectory": "0cfa2df2c681545c"
    },
    "default-8r-4s-seed1": {
        "commands": "5e84117b26fd6e16",
        "maps": "84e2bb33beac154d",
        "packets": "4b0f7cc8cd359e04",
        "receptions": "970765dfb45aff6d",
        "summary": "0bf6d221df4331f2",
        "ticks": "3a4ba3eb2d7df805",
        "timeseries": "0299015c1b4d17b5",
        "trajectory": "8e2b10179c5dc981"
    },
    "default-8r-4s-seed2": {
        "commands": "e065ec63e52ea21f",
        "maps": "83ac40cd59ac02b5",
        "packets": "c95f47f5a26ce07b",
        "receptions": "f3ee2332e64c285a",
        "summary": "cedd4458d0a64218",
        "ticks": "57a9242711cfa162",
        "timeseries": "d52d2f3a219de2f8",
        "trajectory": "30e3a745d96c610c"
    },
    "dense-40r-2s-seed0": {
        "commands": "2b82a52dfff1c0ee",
        "maps": "de16360179fd45aa",
        "packets": "6a4ac20dee96f467",
        "receptions": "6305b1d51f3fa10f",
        "summary": "dc0a9f9e9629a99f",
        "ticks": "8bd651ec534b70dc",
        "timeseries": "fe5d8eb193fd3073",
        "trajectory": "6056ac3d1cbbffcf"
    },
    "logodds-mean-6r-3s-seed5": {
        "commands": "d074356f92f202ef",
        "maps": "44b07b4bd739f7f7",
        "packets": "086ded0e6fde32ea",
        "receptions": "01bff80eefeb9b61",
        "summary": "89139ee8fe487450",
        "ticks": "0e0723c8fb2e2775",
        "timeseries": "efba52fc207c5bb0",
        "trajectory": "dd3890f5be769044"
    }
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_seeded_run_is_byte_identical_to_its_reference(name):
    assert run_digests(run_simulation(CASES[name]())) == REFERENCE[name]


def test_digests_are_of_values_not_of_dtypes():
    ints = pd.DataFrame({"a": np.array([1, -2, 3], dtype=np.int32), "s": ["x", "y", "x"]})
    wide = pd.DataFrame({"a": np.array([1, -2, 3], dtype=np.int64),
                         "s": pd.Categorical(["x", "y", "x"])})
    assert _frame_digest(ints) == _frame_digest(wide)
    assert _array_digest(np.array([[1, 2]], dtype=np.int8)) == _array_digest(
        np.array([[1, 2]], dtype=np.int64))
    # One ulp of one float, one character of one string, a moved column boundary: all seen.
    f = pd.DataFrame({"x": [0.1, 0.2]})
    g = pd.DataFrame({"x": [0.1, float(np.nextafter(0.2, 1.0))]})
    assert _frame_digest(f) != _frame_digest(g)
    assert _frame_digest(pd.DataFrame({"s": ["ab", "c"]})) != _frame_digest(
        pd.DataFrame({"s": ["a", "bc"]}))
    # Every NaN digests alike (payload bits are not a value).
    quiet = np.frombuffer(np.uint64(0x7FF8000000000001).tobytes(), dtype=np.float64)
    assert _array_digest(quiet) == _array_digest(np.array([np.nan]))


def test_the_digest_sees_a_one_cell_change():
    result = run_simulation(load_scenario(None, robots=2, duration=1, seed=0))
    before = run_digests(result)
    result.maps[0][0, 0] ^= 1
    assert run_digests(result)["maps"] != before["maps"]
    result.packets.loc[0, "bytes"] += 1
    assert run_digests(result)["packets"] != before["packets"]


if __name__ == "__main__":
    names = sys.argv[1:] or sorted(CASES)
    out = {n: run_digests(run_simulation(CASES[n]())) for n in names}
    print(json.dumps(out, indent=4, sort_keys=True))
