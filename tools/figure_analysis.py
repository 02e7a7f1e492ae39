#!/usr/bin/python3
"""Figure sheets after the thesis's figures 4.5-4.10 (quadrants, orientation, absolute, vertical
and horizontal length, on the front and the side plane) and 4.12-4.26 (the same cropped to each
muscle): people by rows, expressions by columns, each face in a front and two side views, with
the legend (the orientation colour wheel of fig. 4.6, the length scale in mm, the quadrants).

    tools/figure_analysis.py --heads out/heads --out out/sheets [--no-muscles] [--length-scale-mm X]

The heads are rendered by Blender in the background (Workbench, tools/render_sheets.py), once
for all sheets; the titles and legends are drawn around the renders with matplotlib.
"""

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, os.environ.get("MIMIC_BUILD_DIR", str(ROOT / "build")))
from mimic.operators import load_template, read_mesh  # noqa: E402
from mimic.operators.analysis import (
    MUSCLES,
    QUADRANT_COLOURS,
    STILL_COLOUR,  # noqa: E402
    analyse_heads,
    head_pose,
    length_colours,
    length_scale,
    maps,
    orientation_colours,
)
from mimic.operators.background import run_blender  # noqa: E402
from mimic.operators.cli import person_and_expression  # noqa: E402

VIEWS = ("front", "left", "right")
KINDS = [
    ("quadrants", "quadrants"),
    ("orientation", "orientation"),
    ("length_absolute", "absolute length"),
    ("length_vertical", "vertical length"),
    ("length_horizontal", "horizontal length"),
]
PLANE_NAMES = {"xy": "front plane (x, y)", "yz": "side plane (z, y)"}


def find_heads(folder: Path):
    heads = {}
    for p in sorted(folder.iterdir()):
        if p.suffix.lower() in (".ply", ".obj"):
            person, expression = person_and_expression(p, None, None)
            if person and expression:
                heads.setdefault(person, {})[expression] = p
    return heads


def compose(render: Path, out: Path, people, expressions, title, legend, scale_mm):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    image = plt.imread(render)
    h, w = image.shape[:2]
    fig = plt.figure(figsize=(w / 100 + 1.2, h / 100 + 1.9), dpi=100)
    ax = fig.add_axes(
        [
            1.0 / (w / 100 + 1.2),
            1.3 / (h / 100 + 1.9),
            w / 100 / (w / 100 + 1.2),
            h / 100 / (h / 100 + 1.9),
        ]
    )
    ax.imshow(image)
    ax.set_axis_off()
    cols = len(expressions) * len(VIEWS)
    for c in range(cols):
        e, v = expressions[c // len(VIEWS)], VIEWS[c % len(VIEWS)]
        label = f"{e.replace('_', ' ')}\n{v}" if v == "front" else v
        ax.text((c + 0.5) * w / cols, -8, label, ha="center", va="bottom", fontsize=9)
    for r, person in enumerate(people):
        ax.text(-10, (r + 0.5) * h / len(people), person, ha="right", va="center", fontsize=11)
    fig.suptitle(title, fontsize=11, y=0.995)
    # The legend, bottom left.
    lg = fig.add_axes(
        [0.03, 0.06, 0.16, 0.9 / (h / 100 + 1.9)], projection="polar" if legend == "wheel" else None
    )
    if legend == "wheel":
        theta = np.radians(np.arange(0, 360, 2))
        lg.bar(
            theta,
            np.ones_like(theta),
            width=np.radians(2.2),
            color=orientation_colours(np.degrees(theta)),
            bottom=0.4,
        )
        lg.set_yticklabels([])
        lg.set_xticks(np.radians([0, 90, 180, 270]))
        lg.tick_params(labelsize=7, pad=-2)
        lg.set_title("orientation", fontsize=8)
    elif legend == "bar":
        x = np.linspace(0, 1, 200)
        lg.imshow(length_colours(x, 1.0)[None, :, :], aspect="auto", extent=(0, scale_mm, 0, 1))
        lg.set_yticks([])
        lg.set_xlabel(f"mm (red: {scale_mm:.1f} mm and above)", fontsize=8)
        lg.tick_params(labelsize=7)
    else:
        names = ["Q1", "Q2", "Q3", "Q4", "still"]
        colours = [QUADRANT_COLOURS[k] for k in (1, 2, 3, 4)] + [STILL_COLOUR]
        for k, (n, c) in enumerate(zip(names, colours)):
            lg.add_patch(matplotlib.patches.Rectangle((k * 1.1, 0), 1, 1, color=c))
            lg.text(k * 1.1 + 0.5, -0.15, n, ha="center", va="top", fontsize=8)
        lg.set_xlim(-0.1, 5.6)
        lg.set_ylim(-0.8, 1.1)
        lg.set_axis_off()
    fig.savefig(out, dpi=100)
    plt.close(fig)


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
    t0 = time.perf_counter()
    template = load_template()
    heads = find_heads(args.heads)
    people = sorted(p for p in heads if "neutral" in heads[p])
    expressions = sorted({e for p in people for e in heads[p] if e != "neutral"})
    analyses, neutrals = {}, {}
    for person in people:
        n = read_mesh(heads[person]["neutral"])
        pose = head_pose(n.vertices, template, n.meta)
        v = (n.vertices - n.vertices.mean(axis=0)) @ pose.rotation.T * pose.mm_per_unit
        neutrals[person] = v
        for e in expressions:
            if e in heads[person]:
                analyses[person, e] = analyse_heads(
                    n.vertices, read_mesh(heads[person][e]).vertices, template, neutral_meta=n.meta
                )
    scale = length_scale(list(analyses.values()), args.length_scale_mm)
    level = next(iter(analyses.values())).level
    face = template.at(level).region("analysis")
    faces = np.asarray(template.at(level).subdivision.refined_faces)
    faces = faces[face[faces].all(axis=1)]
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        np.save(tmp / "faces.npy", faces)
        spec = {"meshes": [], "panels": [], "sheets": [], "cell_width": 260}
        for person in people:
            np.save(tmp / f"{person}.npy", neutrals[person])
            spec["meshes"].append(
                {"vertices": str(tmp / f"{person}.npy"), "faces": str(tmp / "faces.npy")}
            )
        cells = []
        for r, person in enumerate(people):
            for c, e in enumerate(expressions):
                for k, view in enumerate(VIEWS):
                    spec["panels"].append(
                        {"mesh": r, "view": view, "row": r, "col": c * len(VIEWS) + k}
                    )
                    cells.append((person, e))
        grey = np.tile(STILL_COLOUR * 1.3, (len(face), 1))
        sheets = []
        regions = [("face", None)] + ([] if args.no_muscles else [(m, m) for m in MUSCLES])
        for region, muscle in regions:
            for key, name in KINDS:
                for plane in ("xy", "yz"):
                    if muscle and (
                        plane == "yz" or key in ("length_vertical", "length_horizontal")
                    ):
                        continue  # per muscle: quadrants, orientation and length, front plane
                    colour_key = f"colour_{key}_{plane}"
                    stem = f"{region}_{key}_{plane}"
                    if args.only and stem not in args.only.split(","):
                        continue
                    paths = []
                    for i, (person, e) in enumerate(cells):
                        a = analyses.get((person, e))
                        rgb = grey.copy() if a is None else maps(a, scale)[colour_key]
                        if muscle and a is not None:
                            rgb[~a.regions[muscle]] = grey[~a.regions[muscle]]
                        p = tmp / f"c_{region}_{key}_{plane}_{i}.npy"
                        np.save(p, rgb)
                        paths.append(str(p))
                    spec["sheets"].append({"out": str(tmp / f"{stem}.png"), "colours": paths})
                    legend = (
                        "wheel"
                        if key == "orientation"
                        else ("quadrants" if key == "quadrants" else "bar")
                    )
                    where = "the face" if muscle is None else muscle.replace("_", " ")
                    sheets.append(
                        (
                            stem,
                            f"{name.capitalize()} of the motion on the "
                            f"{PLANE_NAMES[plane]}, {where}",
                            legend,
                        )
                    )
        (tmp / "spec.json").write_text(json.dumps(spec))
        t1 = time.perf_counter()
        run_blender("--python", HERE / "render_sheets.py", "--", tmp / "spec.json")
        t2 = time.perf_counter()
        for stem, title, legend in sheets:
            compose(
                tmp / f"{stem}.png",
                args.out / f"{stem}.png",
                people,
                expressions,
                title,
                legend,
                scale,
            )
    t3 = time.perf_counter()
    print(
        json.dumps(
            {
                "sheets": len(sheets),
                "people": len(people),
                "expressions": len(expressions),
                "views": len(VIEWS),
                "length_scale_mm": scale,
                "seconds": {
                    "analysis": round(t1 - t0, 2),
                    "render": round(t2 - t1, 2),
                    "compose": round(t3 - t2, 2),
                    "total": round(t3 - t0, 2),
                },
            }
        )
    )


if __name__ == "__main__":
    main()
