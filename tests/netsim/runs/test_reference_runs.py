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
# dissemination policy, so what every frame carries moves); and for decisions 0838/0839 (under
# `digest` the deltas go first and the sticky pending sets drain instead of emptying, so what
# every frame carries moves again); and once more for decisions 0865 (the digest's hot answers and
# answer cap 4) and 0890/0891 (the TFC in Q16.16 with a budgeted frontier search: the
# trajectories move); and for decision 0930 (the map-consider BA-EKF is the default filter:
# poses, trajectories and the cost model's tick times move), decision 0922 (the energy currents
# from the ESP32-S3 datasheet: energy and battery series move) and decision 0936 (a hot tile's
# answers go first once per request heard: what digest frames carry moves), and decision 0947
# (a hot tile's answers go first until its asker is heard: what digest frames carry moves
# again). (Decision 0979's thinner walls moved them once more and were reverted, restoring these
# digests.) The same digests hold on CPython 3.11, 3.12 and 3.13 and on any CPU.
REFERENCE: dict[str, dict[str, str]] = {
    "bresenham-6r-3s-seed6": {
        "commands": "19e9164646368837",
        "maps": "a85f4fdfa51c7c6a",
        "packets": "158f1e2184d4ac90",
        "receptions": "97405e57062a645f",
        "summary": "18a18c4a4146b9c2",
        "ticks": "a1b2cb138cc748c4",
        "timeseries": "06d4a8a735da6b2f",
        "trajectory": "feb42b6ef9c1c9ac"
    },
    "default-8r-4s-seed0": {
        "commands": "692ec6551ce2dffc",
        "maps": "0cf19fc15d52a076",
        "packets": "98489a91ef24bb01",
        "receptions": "a380578310610a8e",
        "summary": "f3e9a999585b2965",
        "ticks": "6917c97a38e21fbd",
        "timeseries": "d93b06fbc1bedd7a",
        "trajectory": "d92d29c33f1d7d41"
    },
    "default-8r-4s-seed1": {
        "commands": "be8d916d7cb28260",
        "maps": "e7cf2884330fb3b3",
        "packets": "08d19c7034f95db5",
        "receptions": "27f12235e113a061",
        "summary": "b267feb9291575c7",
        "ticks": "e6fd5e4d3f7a3419",
        "timeseries": "f84b3acc1991414e",
        "trajectory": "f22df95db49d1cdc"
    },
    "default-8r-4s-seed2": {
        "commands": "d419540f855df376",
        "maps": "ef66809633ae58d7",
        "packets": "b4ecc44e023f712f",
        "receptions": "0c54020b47ce1c55",
        "summary": "24f10343e2bb438f",
        "ticks": "09df2f9f6920eda6",
        "timeseries": "944d88061492473f",
        "trajectory": "90ff55f435c1545e"
    },
    "dense-40r-2s-seed0": {
        "commands": "88e42810fd9046da",
        "maps": "75a64602fc6da46e",
        "packets": "47ddbf01a084363b",
        "receptions": "718d7151adfab128",
        "summary": "a40223a31d3e0142",
        "ticks": "97d063ba57280145",
        "timeseries": "ba9ceb95ec09dad3",
        "trajectory": "351f74cf328e38d6"
    },
    "logodds-mean-6r-3s-seed5": {
        "commands": "a072c6a45d2d40f7",
        "maps": "a611ec3389186d88",
        "packets": "1ea9a0f0bc3a2de8",
        "receptions": "9c853b47247c6b59",
        "summary": "b0501c05cdd79fea",
        "ticks": "83a86b2a094e9c80",
        "timeseries": "e8f56110b3bb2a2e",
        "trajectory": "470c600fa0f523d4"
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
