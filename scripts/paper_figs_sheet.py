"""Stack the five figures of `netsim compare --figures` into one small PNG for the README.

Usage: python scripts/paper_figs_sheet.py OUT_DIR SHEET.png [--width PX]

OUT_DIR is a `netsim compare --figures --out OUT_DIR` folder. Rows: IoU beside disagreement,
then the load, energy and coverage figures, each row scaled to the same width; saved with a
256-colour palette so that the picture stays small (docs/img; decision 0985). The figures
themselves are unchanged: this only arranges them.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from PIL import Image

ROWS = (("fig9a_iou.png", "fig9b_disagreement.png"), ("fig9c_load.png",),
        ("fig9d_energy.png",), ("fig8_coverage.png",))


def _row(images: list[Image.Image], width_px: int) -> Image.Image:
    height = min(im.height for im in images)
    scaled = [im.resize((max(1, round(im.width * height / im.height)), height), Image.LANCZOS)
              for im in images]
    joined = Image.new("RGB", (sum(im.width for im in scaled), height), "white")
    x = 0
    for im in scaled:
        joined.paste(im, (x, 0))
        x += im.width
    return joined.resize((width_px, max(1, round(height * width_px / joined.width))),
                         Image.LANCZOS)


def main(argv: list[str] | None = None) -> int:
    """Write the sheet; exit 2 naming the missing file when the folder lacks a figure."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out_dir", type=Path, help="a `netsim compare --figures` output folder")
    p.add_argument("sheet", type=Path, help="the PNG to write")
    p.add_argument("--width", type=int, default=900, help="sheet width in pixels (default 900)")
    args = p.parse_args(argv)
    if args.width < 100:
        p.error(f"--width: got {args.width}; allowed >= 100")
    rows = []
    for names in ROWS:
        missing = [n for n in names if not (args.out_dir / n).is_file()]
        if missing:
            print(f"paper_figs_sheet: {args.out_dir / missing[0]}: no such file (run "
                  "`netsim compare --figures --out` into that folder first)", file=sys.stderr)
            return 2
        rows.append(_row([Image.open(args.out_dir / n).convert("RGB") for n in names],
                         args.width))
    sheet = Image.new("RGB", (args.width, sum(r.height for r in rows)), "white")
    y = 0
    for r in rows:
        sheet.paste(r, (0, y))
        y += r.height
    sheet.quantize(colors=256).save(args.sheet, optimize=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
