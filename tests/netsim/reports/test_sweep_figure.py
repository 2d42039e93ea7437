"""What the sweep figure tells a reader: the bounds drawn and explained, empty metrics named."""

from __future__ import annotations

import numpy as np
import pandas as pd

from netsim.reports.sweep_figure import (
    BOUND_NOTE,
    FLOOD_NOTE,
    NEVER_NOTE,
    SAMPLED_NOTE,
    build_sweep_figure,
    sweep_figure,
)


def _texts(fig) -> str:
    out = [t.get_text() for t in fig.texts]
    for leg in fig.legends:
        out += [t.get_text() for t in leg.get_texts()]
    for ax in fig.axes:
        out.append(ax.get_title())
        out += [t.get_text() for t in ax.texts]
        leg = ax.get_legend()
        if leg is not None:
            out += [t.get_text() for t in leg.get_texts()]
    return "\n".join(out)


def _runs() -> pd.DataFrame:
    return pd.DataFrame({
        "measured_B_s": [0.05, 0.05, 0.1, 0.1], "swarm.robots": [6, 12, 6, 12],
        "consensus_time_s": [1.0, 2.0, 3.0, None],
        "consensus_reason": [None, None, None, "never: 2 cells still differ at the end"],
        "consensus_lower_bound_s": [0.05, 0.12, 0.1, 0.25],
        "consensus_bytes_bound_s": [0.04, 0.12, 0.08, 0.2],
        "sim_s": [30.0, 30.0, 30.0, 30.0], "settle_s": [10.0, 10.0, 10.0, 10.0],
        "update_latency_p95_s": [1.3, 3.5, 10.0, 17.1],
        "update_latency_bound_p95_s": [0.1, 0.2, 0.3, 0.4]})


def test_the_bounds_are_drawn_and_explained_on_the_figure():
    fig = build_sweep_figure(_runs(), ("measured_B_s",),
                             ("consensus_time_s", "update_latency_p95_s"), True)
    text = _texts(fig)
    assert "consensus_lower_bound_s (lower bound): largest of flooding, records, bytes" in text
    assert "consensus_bytes_bound_s (lower bound): lacking record bytes" in text
    assert "update_latency_bound_p95_s (lower bound)" in text
    assert "(n - 1) B flooding bound" in text
    for note in (BOUND_NOTE, NEVER_NOTE.strip(), FLOOD_NOTE.strip(), SAMPLED_NOTE.strip()):
        assert note in text
    # the run that never agreed is counted in the consensus panel's title, with its reason
    assert "1 of 4 runs: never" in fig.axes[0].get_title()
    # both bounds are the runs' own values, one mark per run
    marks = {c.get_label().split(" ")[0]: sorted(c.get_offsets()[:, 1].tolist())
             for c in fig.axes[0].collections if "(lower bound)" in c.get_label()}
    assert marks == {"consensus_lower_bound_s": [0.05, 0.1, 0.12, 0.25],
                     "consensus_bytes_bound_s": [0.04, 0.08, 0.12, 0.2]}
    # the latency row has no bytes bound: it is a consensus bound only
    assert not any("consensus_bytes" in c.get_label() for c in fig.axes[1].collections)


def test_a_never_run_is_a_triangle_at_the_settle_window_it_had():
    fig = build_sweep_figure(_runs(), ("measured_B_s",), ("consensus_time_s",), True)
    never = [c for c in fig.axes[0].collections if c.get_label().startswith("never")]
    assert len(never) == 1 and never[0].get_label() == "never: the value is above the triangle"
    assert "never: the value is above the triangle" in _texts(fig)
    # the n = 12, B = 0.1 s run had 30 - 10 = 20 s to agree: at least that
    assert never[0].get_offsets().tolist() == [[0.1, 20.0]]


def test_runs_without_a_measured_b_are_counted_in_the_title():
    df = _runs()
    df.loc[3, "measured_B_s"] = None  # its contacts never connected the robots
    fig = build_sweep_figure(df, ("measured_B_s",), ("consensus_time_s",), True)
    assert "1 of 4 runs have no measured_B_s (not drawn)" in fig.axes[0].get_title()
    assert not any(c.get_label().startswith("never") for c in fig.axes[0].collections)


def test_without_bound_no_bound_is_drawn_or_explained():
    text = _texts(build_sweep_figure(_runs(), ("measured_B_s",), ("consensus_time_s",), False))
    assert "lower bound" not in text and BOUND_NOTE not in text and FLOOD_NOTE.strip() not in text


def test_an_empty_metric_is_written_across_its_panel_and_warned(tmp_path, capsys):
    df = _runs().assign(update_latency_p95_s=np.nan,
                        update_latency_reason="no update tracked")
    fig = build_sweep_figure(df, ("measured_B_s",), ("update_latency_p95_s",), True)
    assert "no update_latency_p95_s in any run:\nno update tracked" in _texts(fig)
    assert ("warning: sweep figure: update_latency_p95_s has no value in any of the 4 runs "
            "(no update tracked)") in capsys.readouterr().err
    assert sweep_figure(df, ("measured_B_s",), ("update_latency_p95_s",), True,
                        tmp_path / "f.png").stat().st_size > 0
