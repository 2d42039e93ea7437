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
    assert rep["files"] == ["compare.png", "compare.json"]  # no --figures: no paper figures
    assert "figures" not in rep and "coverage_fit" not in rep
    assert json.loads((tmp_path / "compare.json").read_text()) == rep


def test_compare_bad_input_exits_2(tmp_path, capsys):
    assert main(["compare", "--robots", "5000", "--out", str(tmp_path), "--no-progress"]) == 2
    assert "--robots: got 5000" in capsys.readouterr().err


def test_compare_figures_writes_the_paper_figures_and_names_them(tmp_path, capsys):
    code = main(["compare", "--robots", "2", "--duration", "6", "--out", str(tmp_path),
                 "--no-progress", "--figures", "--json"])
    assert code == 0
    rep = json.loads(capsys.readouterr().out)
    want = ["fig9a_iou.png", "fig9b_disagreement.png", "fig9c_load.png", "fig9d_energy.png",
            "fig8_coverage.png"]
    assert rep["files"] == ["compare.png", *want, "compare.json"]
    assert [f["file"] for f in rep["figures"]] == want
    for name in want:
        head = (tmp_path / name).read_bytes()[:8]
        assert head == b"\x89PNG\r\n\x1a\n", name
    for f in rep["figures"]:
        assert "paper" in f["paper"] and ("Fig." in f["paper"] or "Table" in f["paper"])
    # the energy figure states the model's currents as EnergyConfig has them, not a copy
    from netsim.metrics.meters import EnergyConfig

    energy = next(f for f in rep["figures"] if f["file"] == "fig9d_energy.png")
    assert energy["energy_config"]["tx_ma"] == EnergyConfig().tx_ma
    # the figures' end values, as numbers for the README's tables: the same runs as the rows
    rows = {f"{v['mapper']}+{v['merge']}": v for v in rep["variants"]}
    assert set(rep["values"]) == set(rows)
    for name, v in rep["values"].items():
        assert v["iou_final"] == round(rows[name]["iou"], 4)
        assert v["disagreement_final"] == rows[name]["disagreement_final"]
        assert v["packets_sent"] > 0 and 0 < v["packet_bytes_mean"] <= 110  # the budget
        # 2 robots x 6 s: the bytes per robot per second are the sent bytes over 12 robot-s
        # (the mean packet size is rounded to 0.01 B, hence the tolerance)
        assert abs(v["bytes_per_robot_s"] - v["packet_bytes_mean"] * v["packets_sent"] / 12) \
            <= 0.005 * v["packets_sent"] / 12 + 0.05
        assert v["energy_j_final"] > 0 and 0 < v["battery_soc_final"] < 1
        assert abs(v["watts_per_robot"] - v["energy_j_final"] / 6 / 2) <= 0.005 / 12 + 1e-4
    fit = rep["coverage_fit"]
    assert "exp(-k (x - x0))" in fit["model"]
    assert "not_fitted" in fit or {"c_max", "k", "x0", "rmse", "r2"} <= set(fit)
    assert json.loads((tmp_path / "compare.json").read_text()) == rep


def test_compare_figures_text_report_lists_the_files(tmp_path, capsys):
    code = main(["compare", "--robots", "2", "--duration", "6", "--out", str(tmp_path),
                 "--no-progress", "--figures"])
    assert code == 0
    out = capsys.readouterr().out
    for name in ("fig9a_iou.png", "fig8_coverage.png"):
        assert name in out
    assert "coverage fit" in out


def test_compare_figures_with_a_run_too_short_to_fit_is_a_clear_error(tmp_path, capsys):
    code = main(["compare", "--robots", "2", "--duration", "5", "--out", str(tmp_path),
                 "--no-progress", "--figures"])
    assert code == 2
    err = capsys.readouterr().err
    assert "--figures" in err and "--duration 5 s" in err and "Traceback" not in err
    assert not (tmp_path / "compare.json").exists()  # refused before any run


def test_compare_on_the_firmware_stack_runs_what_it_lacks_on_python_and_agrees(tmp_path,
                                                                             capsys):
    # log-odds and the mean merge are not in the firmware: they run on the Python stack, the
    # others on the firmware's; the stacks are bit-identical, so every row equals Python's
    reps = {}
    for stack in ("python", "firmware"):
        code = main(["compare", "--robots", "2", "--duration", "2", "--set",
                     f"stack.impl={stack}", "--out", str(tmp_path / stack), "--no-progress",
                     "--json"])
        assert code == 0
        reps[stack] = json.loads(capsys.readouterr().out)
    assert reps["firmware"]["stacks"] == {"atop+scc": "firmware", "logodds+scc": "python",
                                          "bresenham+scc": "firmware", "atop+mean": "python"}
    assert set(reps["python"]["stacks"].values()) == {"python"}
    assert reps["firmware"]["variants"] == reps["python"]["variants"]
    assert reps["firmware"]["standing"] == reps["python"]["standing"]
