"""scripts/paper_figs_sheet.py: the README's picture of the five `compare --figures` files."""

import importlib.util
from pathlib import Path

from PIL import Image

_SCRIPT = Path(__file__).resolve().parents[3] / "scripts" / "paper_figs_sheet.py"
_spec = importlib.util.spec_from_file_location("paper_figs_sheet", _SCRIPT)
assert _spec is not None and _spec.loader is not None
sheet = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sheet)

SIZES = {"fig9a_iou.png": (64, 42), "fig9b_disagreement.png": (64, 42),
         "fig9c_load.png": (110, 42), "fig9d_energy.png": (110, 44),
         "fig8_coverage.png": (110, 42)}


def test_the_sheet_stacks_the_five_figures_at_one_width(tmp_path):
    for i, (name, size) in enumerate(SIZES.items()):
        Image.new("RGB", size, (40 * i, 0, 255 - 40 * i)).save(tmp_path / name)
    out = tmp_path / "sheet.png"
    assert sheet.main([str(tmp_path), str(out), "--width", "200"]) == 0
    im = Image.open(out)
    assert im.mode == "P" and im.width == 200  # a palette PNG: small in docs/img
    # four rows, each scaled to 200 px wide: IoU beside disagreement (128 x 42), then three
    assert im.height == 66 + 76 + 80 + 76
    # the first row's left half is the IoU figure's colour, the right half the other's
    rgb = im.convert("RGB")
    assert rgb.getpixel((10, 10)) != rgb.getpixel((190, 10))


def test_a_missing_figure_is_named_and_exits_2(tmp_path, capsys):
    assert sheet.main([str(tmp_path), str(tmp_path / "s.png")]) == 2
    assert "fig9a_iou.png: no such file" in capsys.readouterr().err
    assert not (tmp_path / "s.png").exists()
