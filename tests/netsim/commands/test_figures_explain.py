"""Run figures that explain themselves: counts that match the summary, legends, crops."""

import numpy as np
import pandas as pd
from PIL import Image

from netsim import api
from netsim.reports.compare import _settles
from netsim.reports.figure_style import crop_box
from netsim.reports.figures import disagreement_counts, disagreement_figure, maps_figure
from netsim.runs.engine_run import run_simulation


def test_disagreement_count_matches_the_summary_and_figures_are_drawn(tmp_path):
    result = run_simulation(api.load("randomized_clutter", robots=3, duration=3, seed=2))
    inside, outside = disagreement_counts(result)
    assert inside == result.summary["disagreement_final"]
    maps = np.stack(result.maps)
    assert inside + outside == int((maps.min(0) != maps.max(0)).sum())
    for fig in (maps_figure, disagreement_figure):
        path = fig(result, tmp_path / f"{fig.__name__}.png")
        with Image.open(path) as im:
            assert im.size[0] > 300 and im.size[1] > 300


def test_crop_box_keeps_the_evaluated_cells_and_a_margin():
    mask = np.zeros((50, 80), dtype=bool)
    mask[10:20, 30:41] = True
    rows, cols = crop_box(mask, margin=2)
    assert (rows.start, rows.stop, cols.start, cols.stop) == (8, 22, 28, 43)
    assert crop_box(np.zeros((3, 3), dtype=bool)) == (slice(None), slice(None))
    assert crop_box(None) == (slice(None), slice(None))


class _Run:
    def __init__(self, d):
        self.timeseries = pd.DataFrame({"t_s": np.arange(len(d), dtype=float), "disagreement": d})


def test_standing_panel_says_what_the_curves_do():
    assert _settles([_Run([5, 3, 0, 0])]) == "reaches 0 from 2 s"
    assert _settles([_Run([5, 0, 1, 0]), _Run([0, 0, 0, 0])]) == "reaches 0 from 3 s"
    assert _settles([_Run([5, 3, 1, 1])]) == "still differs at the end"
    assert _settles([_Run([5, 0]), _Run([1, 1])]) == "1 of 2 runs still differ at the end"
