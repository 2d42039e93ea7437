"""The mappers side by side on identical trajectories: one point of a `compare` sweep.

The first mapper (ATOP) drives; every other mapper replays its recorded commands
(`run_simulation(..., drive=...)`), as `netsim compare` does, so every mapper sees the same
trajectories and the same sensor noise and only the map update differs (decision 0921). The
merge is SCC for all of them: the sweep varies the world, never the baseline.

On `stack.impl = "firmware"` a mapper the firmware lacks (log-odds) runs on the Python stack:
the two stacks are bit-identical in everything else (tests/firmware/test_robot_differential.py)
and the replayed commands fix the trajectory, so only the map update differs, and the
firmware's speed pays for the mappers it has (decision 0921).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from netsim.scenario import FIRMWARE_MAPPERS, FIRMWARE_MERGES, SimConfig, with_overrides

#: The mappers of a compare point, the driver first (the order of the row's column groups).
COMPARE_MAPPERS = ("atop", "logodds", "bresenham")


def run_mappers(cfg: SimConfig, mappers: tuple[str, ...] = COMPARE_MAPPERS) -> dict[str, Any]:
    """Run `cfg` once per mapper, the first driving and the others replaying its commands.

    Returns:
        mapper -> its `RunResult`, in `mappers` order.

    Raises:
        UsageError: if a mapper is not available on the scenario's stack.
    """
    from netsim.runs.engine_run import run_simulation

    variants = [with_overrides(cfg, mapper=m, merge="scc", stack=stack_for(cfg, m))
                for m in mappers]  # every variant is checked before the first runs
    results: dict[str, Any] = {}
    reference: Any = None
    for mapper, variant in zip(mappers, variants, strict=True):
        result = run_simulation(variant, drive=None if reference is None else reference.commands)
        reference = reference or result
        results[mapper] = result
    return results


def stack_for(cfg: SimConfig, mapper: str, merge: str = "scc") -> str:
    """Return the stack a mapper and merge run on: the scenario's, or Python for what it lacks.

    The firmware lacks log-odds and the mean merge; `netsim compare` runs both (decision 0985).
    """
    if cfg.stack.impl == "firmware" and (mapper not in FIRMWARE_MAPPERS
                                         or merge not in FIRMWARE_MERGES):
        return "python"
    return cfg.stack.impl


def compare_summary(cfg: SimConfig) -> dict[str, Any]:
    """One compare point as a nested summary: {mapper: its run summary, ...}.

    `same_trajectories` is 1 when every replay's sampled true positions equal the driver's
    bit for bit (what makes the mappers comparable), else 0.
    """
    results = run_mappers(cfg)
    driver = results[COMPARE_MAPPERS[0]]
    same = all(np.array_equal(r.trajectory, driver.trajectory) for r in results.values())
    out: dict[str, Any] = {m: dict(r.summary) for m, r in results.items()}
    out["same_trajectories"] = int(same)
    return out
