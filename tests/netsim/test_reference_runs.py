"""Seeded full runs keep their exact bytes: packets, receptions, ticks, maps, series, summary.

Speed work on the Python stack (decision 0700 and 0701) must not move a result by one bit, and
the C twins check bit-identity against this very Python code. Each case below is a seeded run
whose digests were recorded on the code before the speed work; a change that alters any frame,
reception, tick, map cell, trajectory sample, series value or summary figure fails here.

A deliberate change of behaviour (a new protocol rule, a different noise draw) changes these
digests legitimately: re-record them with

    PYTHONPATH=. python tests/netsim/test_reference_runs.py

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

from netsim.scenario import build_config, load_scenario, with_overrides
from netsim.sim import RunResult, run_simulation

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


def _frame_digest(df: pd.DataFrame) -> str:
    h = hashlib.sha256()
    h.update(repr((list(df.columns), [str(t) for t in df.dtypes], len(df))).encode())
    for col in df.columns:
        h.update(pd.util.hash_pandas_object(df[col], index=False).to_numpy().tobytes())
    h.update(pd.util.hash_pandas_object(df.index.to_series(), index=False).to_numpy().tobytes())
    return h.hexdigest()[:16]


def _array_digest(a: np.ndarray) -> str:
    h = hashlib.sha256()
    h.update(repr((a.dtype.str, a.shape)).encode())
    h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


def run_digests(result: RunResult) -> dict[str, str]:
    """Digest every result of a run except the host's wall time."""
    summary = {k: result.summary[k] for k in SUMMARY_KEYS}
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
            json.dumps(summary, sort_keys=True, default=repr).encode()).hexdigest()[:16],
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

# Recorded on the tree before the speed work of decision 0701 (commit 967e788).
REFERENCE: dict[str, dict[str, str]] = {
    "bresenham-6r-3s-seed6": {
        "commands": "6898b88077365284",
        "maps": "46e33883db3413bb",
        "packets": "e41f8296eb8185e5",
        "receptions": "340e38e98adca07d",
        "summary": "06dbbcd350a53711",
        "ticks": "f9b66e72534ebd94",
        "timeseries": "c4365249adc35c8a",
        "trajectory": "77b6516b59607bb4",
    },
    "default-8r-4s-seed0": {
        "commands": "5a615a54d8e80571",
        "maps": "085125675608f632",
        "packets": "511773c3d19042d4",
        "receptions": "4be4c986219daca6",
        "summary": "29f12b49f9b0ce39",
        "ticks": "d38e569d96d3453d",
        "timeseries": "5b24da345c2a38fd",
        "trajectory": "46ec99e977807efc",
    },
    "default-8r-4s-seed1": {
        "commands": "2e94924a798c2742",
        "maps": "8968fb1c856bff88",
        "packets": "4469820a8d873885",
        "receptions": "5832a6843db4f984",
        "summary": "81b0496979359e9b",
        "ticks": "017c9abdd0cfb7f0",
        "timeseries": "a34755503b32b214",
        "trajectory": "b11063c22c187a8c",
    },
    "default-8r-4s-seed2": {
        "commands": "637fd5a724c4bd27",
        "maps": "4c1d98cf2d8868dc",
        "packets": "a128ff823f22fb31",
        "receptions": "4b2eccc71ab03a34",
        "summary": "6107a82a162b228b",
        "ticks": "def077680afafb21",
        "timeseries": "22e7e53c8add1e65",
        "trajectory": "23ac8de87e367baf",
    },
    "dense-40r-2s-seed0": {
        "commands": "0360cce2b0a57585",
        "maps": "d047e1fbfbfcf461",
        "packets": "0c9d3b9248024712",
        "receptions": "61f75b507d1b2871",
        "summary": "db58f02c9d43fce6",
        "ticks": "343ec47938a9d3af",
        "timeseries": "45b45b168770296d",
        "trajectory": "4705339105476a46",
    },
    "logodds-mean-6r-3s-seed5": {
        "commands": "a7b51bb3aa7342a7",
        "maps": "af7ea96de053042a",
        "packets": "c9f09ff45324b3c6",
        "receptions": "30aa4ec6ae50e728",
        "summary": "8138f678ed1d0aea",
        "ticks": "c0383a9940e31020",
        "timeseries": "8c04dabed691c0dc",
        "trajectory": "dcdcc8d2077eb929",
    },
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_seeded_run_is_byte_identical_to_its_reference(name):
    assert run_digests(run_simulation(CASES[name]())) == REFERENCE[name]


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
