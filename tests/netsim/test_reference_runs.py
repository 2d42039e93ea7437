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

# Recorded before the speed work of decision 0701 (commit 967e788); re-recorded when decision
# 0405 changed the mapper, the sensing depth, the world gyro and the EKF noise on purpose.
REFERENCE: dict[str, dict[str, str]] = {
    "bresenham-6r-3s-seed6": {
        "commands": "80a5311128298870",
        "maps": "5fcb8a1614721a51",
        "packets": "ffb35c6025114c33",
        "receptions": "f887404a9a568182",
        "summary": "00e1c1c0f75e9630",
        "ticks": "0448d35212616fac",
        "timeseries": "983f4c593c0b0cbb",
        "trajectory": "12b70c8e634d2fe7"
    },
    "default-8r-4s-seed0": {
        "commands": "f7ab0eb0d9b698b2",
        "maps": "dce762c68dad4846",
        "packets": "f293660a5de5f35e",
        "receptions": "ec3a9d5a232992e2",
        "summary": "2b384c9dabf6fe57",
        "ticks": "96f29e701095d160",
        "timeseries": "7b9d4df84d4c4c35",
        "trajectory": "5a41d89c97aa4ad4"
    },
    "default-8r-4s-seed1": {
        "commands": "2315a1de29ed50af",
        "maps": "711b110969d1ea07",
        "packets": "31cda2e6a493f1e4",
        "receptions": "af0b3927b1847124",
        "summary": "7ee7f30114668e76",
        "ticks": "9aaef8b6067101c7",
        "timeseries": "a3dae222723ee25f",
        "trajectory": "82a3082e5c8752e6"
    },
    "default-8r-4s-seed2": {
        "commands": "1d3107c98813157c",
        "maps": "98227afc184bcf6b",
        "packets": "3f6f090907cadcdf",
        "receptions": "b4d8c49afe9587e4",
        "summary": "59a794be015c3684",
        "ticks": "def077680afafb21",
        "timeseries": "f43c8ed53c68fa58",
        "trajectory": "62d12e4e1772ce92"
    },
    "dense-40r-2s-seed0": {
        "commands": "e4dec91707bde012",
        "maps": "b449c0f2948a0773",
        "packets": "390f5eefa58cb21f",
        "receptions": "ddbfe63d1505b143",
        "summary": "1e2c1eb5eb152d4e",
        "ticks": "716da6e051d5c433",
        "timeseries": "bdfda92afe37ae00",
        "trajectory": "f2ce4e0ebad5a1d8"
    },
    "logodds-mean-6r-3s-seed5": {
        "commands": "c54281b2faec1b0f",
        "maps": "ae162eb08679085c",
        "packets": "557d0d45acabad00",
        "receptions": "8c34a016d5c99217",
        "summary": "4629632df56153fb",
        "ticks": "9bd70a18712a8b4b",
        "timeseries": "190b8eb57723f7c7",
        "trajectory": "53ea95f1876719ca"
    }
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
