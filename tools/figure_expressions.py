#!/usr/bin/python3
"""Figure after the thesis's fig. 4.2: the neutral faces of the shipped people, their big smiles,
and every big smile cloned onto the first person's neutral, coloured by how far each point moved.

    tools/figure_expressions.py OUT.png [--subdivisions 1] [--method transfer]

Each expression is fitted from the person's own fitted neutral, taken as stabilised motion
vectors, and cloned with the chosen method; everything is shown in template space.
"""

import argparse
import json
import os
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, os.environ.get("MIMIC_BUILD_DIR", os.path.join(ROOT, "build")))
from mimic.operators import (
    Cloner,
    FitOptions,
    Mesh,
    fit,
    load_template,
    motion_vectors,  # noqa: E402
    read_landmarks,
    read_mesh,
    write_mesh,
)
from mimic.operators.background import run_blender  # noqa: E402
from mimic.operators.progress import TerminalBar  # noqa: E402

SCANS = os.path.join(ROOT, "data", "scans")
PEOPLE = ("S1", "S2", "S3")
# Motion (mm) to colour: still skin, then yellow, orange and red at 12 mm and beyond.
RAMP = [
    (0.0, (0.80, 0.78, 0.76)),
    (3.0, (0.93, 0.84, 0.50)),
    (7.0, (0.93, 0.52, 0.18)),
    (12.0, (0.70, 0.10, 0.10)),
]


def motion_colours(length):
    stops = np.array([s for s, _ in RAMP])
    rgb = np.stack([np.interp(length, stops, [c[k] for _, c in RAMP]) for k in range(3)], axis=1)
    return np.hstack([rgb, np.ones((len(length), 1))])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--subdivisions", type=int, default=1)
    ap.add_argument("--method", default="transfer")
    ap.add_argument("--expression", default="big_smile")
    args = ap.parse_args()
    t = load_template()
    bar = TerminalBar()
    neutral, smile = {}, {}
    for k, p in enumerate(PEOPLE):

        def scan(e):
            return (
                read_mesh(os.path.join(SCANS, f"{p}_{e}.ply.xz")),
                read_landmarks(os.path.join(SCANS, f"{p}_{e}_landmarks.json")),
            )

        neutral[p] = fit(*scan("neutral"), t, FitOptions(subdivisions=args.subdivisions)).vertices
        smile[p] = fit(
            *scan(args.expression),
            t,
            FitOptions(subdivisions=args.subdivisions, neutral=neutral[p]),
        ).vertices
        bar(f"fitted {p}", (k + 1) / len(PEOPLE))
    faces = np.asarray(t.at(args.subdivisions).subdivision.refined_faces)
    first = PEOPLE[0]
    cloner = Cloner(neutral[first], t)
    label = args.expression.replace("_", " ")
    rows, panels, stats = [], [], {}
    with tempfile.TemporaryDirectory() as tmp:

        def panel(name, v, moved, title):
            path = os.path.join(tmp, f"{name}.ply")
            write_mesh(path, Mesh(v, faces))
            colours = os.path.join(tmp, f"{name}.npy")
            np.save(colours, motion_colours(moved))
            panels.append({"mesh": path, "title": title, "colours": colours})
            return len(panels) - 1

        rows.append(
            [panel(f"{p}_n", neutral[p], np.zeros(len(neutral[p])), f"{p} neutral") for p in PEOPLE]
        )
        row = []
        for p in PEOPLE:
            mv = motion_vectors(neutral[p], smile[p], t).vectors
            length = np.linalg.norm(mv, axis=1)
            stats[f"{p} {label}"] = float(length.max())
            row.append(panel(f"{p}_e", neutral[p] + mv, length, f"{p} {label}"))
        rows.append(row)
        row = []
        for p in PEOPLE:
            out = cloner.clone(neutral[p], smile[p], method=args.method)
            length = np.linalg.norm(out - neutral[first], axis=1)
            stats[f"{p} on {first}"] = float(length.max())
            title = f"{first}'s own {label}" if p == first else f"{p}'s {label} on {first}"
            row.append(panel(f"{p}_on", out, length, title))
        rows.append(row)
        spec = {
            "panels": panels,
            "rows": rows,
            "view": "front",
            "width": 1500,
            "height": 1700,
            "crop_to_face": False,
            "caption": f"Top: neutral fits. Middle: {label}s (stabilised motion vectors). "
            f"Bottom: each {label} on {first}'s neutral ({args.method}).\n"
            "Colour: how far each point moved; yellow 3 mm, orange 7 mm, red 12 mm.",
            "caption_size": 0.04,
        }
        spec_path = os.path.join(tmp, "spec.json")
        json.dump(spec, open(spec_path, "w"))
        run_blender("--python", os.path.join(HERE, "render_views.py"), "--", args.out, spec_path)
    print(json.dumps({"max_motion_mm": stats}, indent=1))


if __name__ == "__main__":
    main()
