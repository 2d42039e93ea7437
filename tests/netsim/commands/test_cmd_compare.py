"""`netsim compare` on a tiny case: every variant, the paper's figures, files, bad input."""

import json

from netsim.cli import main


def test_compare_runs_every_variant_and_writes_the_figure(tmp_path, capsys):
    code = main(["compare", "--robots", "2", "--duration", "1", "--out", str(tmp_path),
                 "--no-progress", "--json"])
    assert code == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1
    rep = json.loads(out)
    got = [(v["mapper"], v["merge"]) for v in rep["variants"]]
    assert got == [("atop", "scc"), ("logodds", "scc"), ("bresenham", "scc"), ("atop", "mean")]
    by = {(v["mapper"], v["merge"]): v for v in rep["variants"]}
    assert by[("atop", "scc")]["paper_tfrr"] == 0.982
    assert by[("logodds", "scc")]["paper_tfrr"] == 0.584
    assert "never" in by[("atop", "mean")]["paper_consensus"]
    assert by[("atop", "scc")]["trajectories_identical"] is True  # the reference itself
    for v in rep["variants"]:
        assert {"tfrr", "iou", "disagreement_final", "consensus_time_s", "seeds"} <= set(v)
    assert [r["merge"] for r in rep["standing"]] == ["scc", "mean"]
    for r in rep["standing"]:
        assert {"consensus_time_s", "disagreement_final", "disagreement_second_half_max"} <= set(r)
    assert (tmp_path / "compare.png").stat().st_size > 0
    assert json.loads((tmp_path / "compare.json").read_text()) == rep


def test_compare_bad_input_exits_2(tmp_path, capsys):
    assert main(["compare", "--robots", "5000", "--out", str(tmp_path), "--no-progress"]) == 2
    assert "--robots: got 5000" in capsys.readouterr().err
