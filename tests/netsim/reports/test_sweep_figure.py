"""What the sweep figure tells a reader: the bounds drawn and explained, empty metrics named."""

from __future__ import annotations

import numpy as np
import pandas as pd

from netsim.reports.sweep_figure import (
    BOUND_NOTE,
    FLOOD_NOTE,
    SAMPLED_NOTE,
    build_sweep_figure,
    sweep_figure,
)


def _texts(fig) -> str:
    out = [t.get_text() for t in fig.texts]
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
        "update_latency_p95_s": [1.3, 3.5, 10.0, 17.1],
        "update_latency_bound_p95_s": [0.1, 0.2, 0.3, 0.4]})


def test_the_bounds_are_drawn_and_explained_on_the_figure():
    fig = build_sweep_figure(_runs(), ("measured_B_s",),
                             ("consensus_time_s", "update_latency_p95_s"), True)
    text = _texts(fig)
    assert "consensus_lower_bound_s (lower bound)" in text
    assert "update_latency_bound_p95_s (lower bound)" in text
    assert "(n - 1) B flooding bound" in text
    for note in (BOUND_NOTE, FLOOD_NOTE.strip(), SAMPLED_NOTE.strip()):
        assert note in text
    # the run that never agreed is counted in the consensus panel's title, with its reason
    assert "1 of 4 runs: never" in fig.axes[0].get_title()
    # the lower bounds are the runs' own values, one cross per run
    crosses = [c for c in fig.axes[0].collections if c.get_label().endswith("(lower bound)")]
    assert len(crosses) == 1
    assert sorted(crosses[0].get_offsets()[:, 1].tolist()) == [0.05, 0.1, 0.12, 0.25]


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
