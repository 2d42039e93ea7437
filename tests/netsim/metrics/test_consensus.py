"""Consensus metrics on hand-built cases, the settle switch in both stacks, and bad input."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from netsim_protocol.atop import Beam
from netsim_protocol.node import Node, NodeConfig
from netsim_protocol.records import Pose

from netsim import api
from netsim.cstack.binding import available
from netsim.errors import UsageError
from netsim.metrics.consensus import (
    NEVER,
    UpdateMeter,
    dominates,
    foremost_arrivals,
    full_records_per_frame,
    max_records_per_frame,
)
from netsim.metrics.maps import MapSeries
from netsim.runs.engine_run import SUMMARY_KEYS, consensus_summary, run_simulation
from netsim.scenario import apply_dotted

NO_DELIVERIES = np.zeros((0, 4), dtype=np.int64)


def view(n_tiles: int, cells: dict[tuple[int, int], int]) -> bytes:
    """A coarse view with the given (tile, cell) -> byte set, everything else bottom."""
    b = bytearray(n_tiles * 64)
    for (t, i), v in cells.items():
        b[t * 64 + i] = v
    return bytes(b)


def empty_frames() -> tuple[pd.DataFrame, pd.DataFrame]:
    packets = pd.DataFrame({"frame_id": [], "sender": [], "enqueue_us": [], "start_us": [],
                            "airtime_us": []})
    receptions = pd.DataFrame({"frame_id": [], "receiver": [], "outcome": []})
    return packets, receptions


def test_dominates_is_the_nibble_order():
    a = np.array([0x21] * 64, dtype=np.uint8)
    assert dominates(a, np.array([0x11] * 64, dtype=np.uint8))
    assert dominates(a, a)
    assert not dominates(a, np.array([0x12] + [0] * 63, dtype=np.uint8))  # free nibble higher
    assert not dominates(np.array([0x30] * 64, dtype=np.uint8), a)  # occ higher, free lower


def test_an_update_reaches_robots_at_known_times():
    m = UpdateMeter(3, 2)
    for r in range(3):
        m.before_tick(r, 0, view(2, {}))
        m.after_tick(r, 0, view(2, {}))
    # robot 0 senses cell 5 of tile 1 at t = 1 s: one update, the origin reached at once
    m.before_tick(0, 1_000_000, view(2, {}))
    m.after_tick(0, 1_000_000, view(2, {(1, 5): 0x02}))
    assert m.updates_seen == 1 and m.open_updates == 1
    # robot 1 merges a state that does not dominate it (another cell): not reached
    m.before_tick(1, 1_200_000, view(2, {(1, 6): 0x02}))
    # robot 2 merges it at 1.3 s; robot 1 gets more than it (0x12 >= 0x02) at 1.5 s
    m.before_tick(2, 1_300_000, view(2, {(1, 5): 0x02}))
    m.before_tick(1, 1_500_000, view(2, {(1, 5): 0x12, (1, 6): 0x02}))
    assert m.open_updates == 0
    packets, receptions = empty_frames()
    out, df = m.finish(packets, receptions, 2_000_000, 110)
    assert out["updates_seen"] == 1 and out["updates_reached_all_share"] == 1.0
    assert out["update_latency_p50_s"] == pytest.approx(0.3)
    assert out["update_latency_max_s"] == pytest.approx(0.5)
    assert df.loc[0, "latency_all_s"] == pytest.approx(0.5)
    # no frame was delivered: the contacts allowed nothing, so there is no latency bound
    assert out["update_latency_bound_p95_s"] is None
    assert "no delivered frame" in out["update_latency_bound_reason"]
    assert out["update_latency_by_hops"] == {
        "none": {"pairs": 2, "p50_s": pytest.approx(0.3), "p95_s": pytest.approx(0.3),
                 "max_s": pytest.approx(0.5)}}
    # robot 1's own tick changed tile 1 at 1.5 s? no: that was a merge, so not an update
    assert m.updates_seen == 1


def test_an_update_nobody_gets_says_so():
    m = UpdateMeter(2, 1)
    m.before_tick(0, 0, view(1, {}))
    m.after_tick(0, 0, view(1, {(0, 0): 0x01}))
    m.before_tick(1, 10, view(1, {}))
    out, _ = m.finish(*empty_frames(), 1_000_000, 110)
    assert out["updates_reached_all_share"] == 0.0
    assert out["update_latency_p95_s"] is None
    assert out["update_latency_reason"] == "no tracked update reached another robot"
    assert out["state_consensus_time_s"] is None
    assert "1 tiles still differ" in out["state_consensus_reason"]
    assert out["consensus_lower_bound_s"] is None
    assert "never carried robot 0's last update" in out["consensus_bound_note"]


def test_the_sample_stays_bounded_and_deterministic():
    m = UpdateMeter(2, 64, max_tracked=8)
    for k in range(40):
        m.before_tick(0, k, view(64, {(t, 0): (k // 64) + 1 for t in range(k % 64)}))
        m.after_tick(0, k, view(64, {(t, 0): (k // 64) + 1 for t in range(k % 64 + 1)}))
    assert m.updates_seen == 40
    assert len(m.tracked) <= 8 and m.stride == 8
    assert sorted(m.tracked) == [0, 8, 16, 24, 32]
    assert m.open_updates == len(m.tracked)  # robot 1 never ticked


def test_foremost_journeys_on_a_scripted_line():
    # 0 - 1 - 2: 0 -> 1 leaves at 10, arrives 12; 1 -> 2 leaves at 11 (before it held
    # anything from 0) and again at 20 (arrives 22); 2 -> 1 at 30.
    d = np.array([[0, 1, 10, 12], [1, 2, 11, 13], [1, 2, 20, 22], [2, 1, 30, 31]],
                 dtype=np.int64)
    ea = foremost_arrivals(3, d, [(0, 5), (0, 10), (0, 15), (2, 0), (1, 12)])
    assert ea[(0, 5)].tolist() == [5, 12, 22]
    assert ea[(0, 10)].tolist() == [10, 12, 22]  # a frame packed at t carries what t holds
    assert ea[(0, 15)].tolist() == [15, NEVER, NEVER]
    assert ea[(2, 0)].tolist() == [NEVER, 31, 0]
    assert ea[(1, 12)].tolist() == [NEVER, 12, 22]


def test_the_compiled_sweep_refuses_a_robot_outside_the_run():
    d = np.array([[0, 3, 10, 12]], dtype=np.int64)
    with pytest.raises(UsageError, match="outside 0..2"):
        foremost_arrivals(3, d, [(0, 5)], compiled=True)
    with pytest.raises(UsageError, match="outside 0..2"):
        foremost_arrivals(3, d[:0], [(3, 5)], compiled=True)


def test_the_bounds_of_a_settled_line():
    # Robot 0 senses tile 0 at 1 s, settle at 2 s; frames 0 -> 1 -> 2 carry it by 2.5 s.
    m = UpdateMeter(3, 1)
    for r in range(3):
        m.before_tick(r, 0, view(1, {}))
        m.after_tick(r, 0, view(1, {}))
    m.before_tick(0, 1_000_000, view(1, {}))
    m.after_tick(0, 1_000_000, view(1, {(0, 0): 0x01}))
    m.settle(2_000_000, [view(1, {(0, 0): 0x01}), view(1, {}), view(1, {})])
    assert m.lacking_at_settle == [0, 1, 1]
    packets = pd.DataFrame({"frame_id": [0, 1], "sender": [0, 1], "enqueue_us": [1_000_000,
                            2_400_000], "start_us": [2_100_000, 2_400_000],
                            "airtime_us": [1000, 1000]})
    receptions = pd.DataFrame({"frame_id": [0, 1], "receiver": [1, 2],
                               "outcome": ["delivered", "delivered"]})
    m.before_tick(1, 2_150_000, view(1, {(0, 0): 0x01}))
    m.before_tick(2, 2_450_000, view(1, {(0, 0): 0x01}))
    out, _ = m.finish(packets, receptions, 4_000_000, 110)
    # foremost journey: robot 2 holds it at 2.401 s, 0.401 s after the settle started
    assert out["consensus_flood_bound_s"] == pytest.approx(0.401)
    # robots 1 and 2 lack 1 tile each: they cannot agree before their first frame after the
    # settle start (2.101 s and 2.401 s); a 110 B frame holds one full record, 16 tiny ones
    assert full_records_per_frame(110) == 1 and max_records_per_frame(110) == 16
    assert out["consensus_bandwidth_bound_s"] == pytest.approx(0.401)
    assert out["consensus_lower_bound_s"] == pytest.approx(0.401)
    assert out["state_consensus_time_s"] == pytest.approx(0.45)
    assert out["update_latency_max_s"] == pytest.approx(1.45)
    assert out["update_latency_bound_max_s"] == pytest.approx(1.401)
    assert out["update_latency_by_hops"]["1"]["pairs"] == 1
    assert out["update_latency_by_hops"]["2"]["pairs"] == 1


def _series(diffs: list[int]) -> MapSeries:
    s = MapSeries()
    s.times_s = [float(k + 1) for k in range(len(diffs))]
    s.differing_cells = diffs
    return s


def test_consensus_counts_from_the_settle_phase():
    s = _series([3, 0, 2, 0, 0])
    out = consensus_summary(s, 2.5)
    assert out["consensus_at_s"] == 4.0 and out["consensus_time_s"] == 1.5
    assert consensus_summary(s, None)["consensus_time_s"] == 4.0
    assert consensus_summary(_series([0, 0]), 1.5)["consensus_time_s"] == 0.0


def test_a_run_that_never_agrees_says_so():
    out = consensus_summary(_series([3, 0, 2]), None)
    assert out["consensus_time_s"] is None
    assert out["consensus_reason"] == ("never: 2 cells still differ between robots at the "
                                       "last sample (3 s)")


BEAMS = [Beam(200, 200, 200 + 7 * k, 230, True) for k in range(6)]


def _nodes(cls):
    a, b = cls(NodeConfig(1, 25, 25)), cls(NodeConfig(2, 25, 25))
    b.observing = False
    return a, b


def _settle_switch(cls):
    a, b = _nodes(cls)
    pose = Pose(200, 200, 0)
    for k in range(10):
        before = b.grid.state()
        frames = b.on_tick(k * 50, pose, BEAMS)
        assert len(frames) == 1  # it still sends (a pose beacon)
        assert b.grid.state() == before  # and its beams changed nothing
        for f in a.on_tick(k * 50, pose, BEAMS):
            b.on_packet(f, k * 50)  # but it still merges
    assert b.frames_applied == 10
    assert sum(b.grid.ranks) > 0  # it holds what the observing robot sent
    before = b.grid.state()
    b.observing = True
    far = [Beam(b0.x0 + 100, b0.y0 + 100, b0.x1 + 100, b0.y1 + 100, True) for b0 in BEAMS]
    for k in range(10):
        b.on_tick(1000 + k * 50, pose, far)
    assert b.grid.state() != before  # observing again, it maps


def test_the_settle_switch_in_the_python_node():
    _settle_switch(Node)


@pytest.mark.skipif(not available(), reason="firmware binding not built")
def test_the_settle_switch_in_the_firmware_node():
    from netsim.cstack.node import FirmwareNode

    _settle_switch(FirmwareNode)
    with pytest.raises(Exception, match="observing must be a bool"):
        FirmwareNode(NodeConfig(1, 4, 4)).observing = 1  # type: ignore[assignment]


def _ring(stack: str, settle: float | None):
    cfg = api.load("contacts_ring", duration=3.0, seed=2, stack=stack)
    params: dict = {"swarm.robots": 4, "swarm.speed_mps": 0.0, "contacts.window_steps": 1}
    if settle is not None:
        params["run.settle_s"] = settle
    return apply_dotted(cfg, params, "test")


@pytest.mark.skipif(not available(), reason="firmware binding not built")
def test_both_stacks_feed_the_meters_alike_and_settle_stops_updates():
    py = run_simulation(_ring("python", 1.5))
    fw = run_simulation(_ring("firmware", 1.5))
    keys = [k for k in SUMMARY_KEYS if k in py.summary and k not in ("wall_s", "stack",
                                                                      "real_time_factor")]
    assert {k: py.summary[k] for k in keys} == {k: fw.summary[k] for k in keys}
    s = py.summary
    assert set(s) <= set(SUMMARY_KEYS)
    assert s["updates_seen"] > 0 and s["settle_s"] == 1.5
    assert (py.updates["t_s"] <= 1.5).all()  # nothing is sensed into the map after settle
    if s["state_consensus_time_s"] is not None and s["consensus_lower_bound_s"] is not None:
        assert s["consensus_lower_bound_s"] <= s["state_consensus_time_s"]
    assert s["update_latency_bound_max_s"] <= s["update_latency_max_s"]


@pytest.mark.parametrize("value, message", [
    (3.0, r"run\.settle_s: got 3\.0; allowed a number with 0 <= value < run\.duration_s = 3"),
    (-1.0, r"run\.settle_s: got -1\.0; allowed a number"),
    ("soon", r"run\.settle_s: got 'soon'"),
])
def test_bad_settle_is_refused_naming_the_key(value, message):
    with pytest.raises(UsageError, match=message):
        apply_dotted(api.load("contacts_ring", duration=3.0), {"run.settle_s": value}, "test")


def test_meter_arguments_are_checked():
    with pytest.raises(UsageError, match="max_tracked"):
        UpdateMeter(2, 2, max_tracked=1)
    with pytest.raises(UsageError, match="n_robots"):
        UpdateMeter(0, 2)
    with pytest.raises(UsageError, match="needs 128"):
        UpdateMeter(2, 2).before_tick(0, 0, b"\0" * 64)


@pytest.mark.parametrize("name", ["consensus_b", "consensus_radio"])
def test_the_shipped_consensus_sweeps_load_with_a_settle_phase(name):
    from netsim.runs.sweep import load_sweep, points, resolve_sweep

    spec = load_sweep(str(resolve_sweep(name)))
    assert spec.fig_ys == ("consensus_time_s", "update_latency_p95_s") and spec.bound
    assert all(p.config.run.settle_s == 20.0 for p in points(spec))


def test_a_figure_column_typo_exits_2_naming_the_key(tmp_path, capsys):
    from netsim.cli import main

    p = tmp_path / "sw.toml"
    p.write_text("[sweep]\nscenario = 'contacts_ring'\n[sweep.grid]\n'run.duration_s' = [1.0]\n"
                 "[sweep.figure]\ny = ['consensus_time_s', 'update_latency_p59_s']\n")
    assert main(["sweep", str(p), "--out", str(tmp_path / "o"), "--json"]) == 2
    err = capsys.readouterr().err
    assert "sweep.figure.y: 'update_latency_p59_s' is not a column" in err
    assert "update_latency_p95_s" in err  # the close match


def test_an_empty_metric_warns_on_stderr_and_on_the_figure(tmp_path, capsys):
    from netsim.reports.sweep_figure import sweep_figure

    df = pd.DataFrame({"measured_B_s": [0.05, 0.1], "swarm.robots": [6, 6],
                       "consensus_time_s": [None, None], "consensus_lower_bound_s": [0.5, 1.0],
                       "consensus_reason": ["never: 3 cells still differ", "never: 1 cell"]})
    sweep_figure(df, ("measured_B_s",), ("consensus_time_s",), True, tmp_path / "f.png")
    assert "warning: sweep figure: consensus_time_s has no value in any of the 2 runs (never)" \
        in capsys.readouterr().err
    assert (tmp_path / "f.png").stat().st_size > 0


def test_nibble_lanes_order_is_dominates():
    from netsim.metrics.consensus import _GUARD, nibble_lanes

    rng = np.random.default_rng(5)
    for _ in range(400):
        a = rng.integers(0, 256, 64, dtype=np.uint8)
        b = a.copy()
        # nudge some nibbles down or up so both answers occur
        k = rng.integers(0, 64, 3)
        b[k] = rng.integers(0, 256, 3, dtype=np.uint8)
        if rng.random() < 0.5:
            b = np.minimum(a & 0xF0, b & 0xF0) | np.minimum(a & 0x0F, b & 0x0F)
        (af, ao), (bf, bo) = nibble_lanes(a), nibble_lanes(b)
        fast = ((af | _GUARD) - bf) & _GUARD == _GUARD and ((ao | _GUARD) - bo) & _GUARD == _GUARD
        assert fast == dominates(a, b)
    full, zero = np.full(64, 0xFF, dtype=np.uint8), np.zeros(64, dtype=np.uint8)
    (ff, fo), (zf, zo) = nibble_lanes(full), nibble_lanes(zero)
    assert ((zf | _GUARD) - ff) & _GUARD != _GUARD and ((ff | _GUARD) - zf) & _GUARD == _GUARD
    assert ((zo | _GUARD) - fo) & _GUARD != _GUARD and ((fo | _GUARD) - zo) & _GUARD == _GUARD
