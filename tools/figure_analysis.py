#!/usr/bin/python3
"""Figure sheets after the thesis's figures 4.5-4.10 (quadrants, orientation, absolute, vertical
and horizontal length, on the front and the side plane) and 4.12-4.26 (the same cropped to each
muscle): people by rows, expressions by columns, each face in a front and two side views, with
the legend (the orientation colour wheel of fig. 4.6, the length scale in mm, the quadrants).

    tools/figure_analysis.py --heads out/heads --out out/sheets [--no-muscles] [--length-scale-mm X]

The sheets are drawn by mimic.operators.analysis_sheets (as the database batch draws them):
the heads rendered by Blender in the background, the titles and legends by matplotlib.
"""

import argparse
import json
import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, os.environ.get("MIMIC_BUILD_DIR", str(ROOT / "build")))
from mimic.operators import load_template, read_mesh  # noqa: E402
from mimic.operators.analysis import analyse_heads  # noqa: E402
from mimic.operators.analysis_sheets import neutral_in_template_axes, render_sheets  # noqa: E402
from mimic.operators.database import person_and_expression  # noqa: E402


def find_heads(folder: Path):
    heads = {}
    for p in sorted(folder.iterdir()):
        if p.suffix.lower() in (".ply", ".obj"):
            person, expression = person_and_expression(p, None, None)
            if person and expression:
                heads.setdefault(person, {})[expression] = p
    return heads


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--heads", type=Path, required=True)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--length-scale-mm", type=float)
    ap.add_argument("--no-muscles", action="store_true")
    ap.add_argument(
        "--only",
        help="comma-separated sheet names (face_quadrants_xy, "
        "zygomaticus_major_orientation_xy, ...)",
    )
    args = ap.parse_args()
    template = load_template()
    heads = find_heads(args.heads)
    people = sorted(p for p in heads if "neutral" in heads[p])
    analyses, neutrals = {}, {}
    for person in people:
        n = read_mesh(heads[person]["neutral"])
        neutrals[person] = neutral_in_template_axes(n.vertices, template, n.meta)
        for e, path in heads[person].items():
            if e != "neutral":
                analyses[person, e] = analyse_heads(
                    n.vertices, read_mesh(path).vertices, template, neutral_meta=n.meta
                )
    result = render_sheets(
        analyses,
        neutrals,
        template,
        args.out,
        muscles=not args.no_muscles,
        only=args.only.split(",") if args.only else None,
        length_scale_mm=args.length_scale_mm,
    )
    result["sheets"] = len(result["sheets"])
    print(json.dumps(result))


if __name__ == "__main__":
    main()
