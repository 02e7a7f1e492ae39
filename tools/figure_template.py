#!/usr/bin/python3
"""Figures of a template: its regions coloured (front and side) and its landmarks with names.

tools/figure_template.py [TEMPLATE] --out-dir docs
"""

import argparse
import json
import os
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.environ.get("MIMIC_BUILD_DIR", os.path.join(HERE, "..", "build")))
from mimic.operators import Mesh, load_template, write_mesh  # noqa: E402
from mimic.operators.background import run_blender  # noqa: E402

# Muscles first (they are drawn over the broader regions), each L/R pair one colour.
PALETTE = {
    "orbicularis_oris": (0.85, 0.2, 0.2),
    "zygomaticus_major": (0.95, 0.6, 0.1),
    "zygomaticus_minor": (0.95, 0.85, 0.2),
    "masseter": (0.55, 0.25, 0.7),
    "depressor_anguli_oris": (0.2, 0.55, 0.9),
    "orbicularis_oculi": (0.2, 0.7, 0.4),
    "frontalis": (0.6, 0.75, 0.95),
}
BASE = (0.88, 0.76, 0.68)


def render(spec, out):
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
        json.dump(spec, f)
    try:
        run_blender("--python", os.path.join(HERE, "render_views.py"), "--", out, f.name)
    finally:
        os.unlink(f.name)


def label_landmarks(t, mesh_path, out):
    """Landmarks as dots, rendered by Blender; names drawn over the image by matplotlib."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pts = t.landmark_positions()
    with tempfile.TemporaryDirectory() as tmp:
        raw = os.path.join(tmp, "dots.png")
        render(
            {
                "panels": [
                    {"mesh": mesh_path, "title": "", "points": pts.tolist(), "point_radius": 0.004}
                ],
                "view": "front",
                "width": 2000,
                "height": 2000,
                "crop_to_face": True,
            },
            raw,
        )
        image = plt.imread(raw)
        where = json.load(open(raw + ".json"))["points"]
    h, w = image.shape[:2]
    fig = plt.figure(figsize=(w / 150, h / 150), dpi=150)
    ax = fig.add_axes([0, 0, 1, 1])
    ax.imshow(image)
    ax.axis("off")
    for p in where:
        name = t.landmark_names[p["index"]].replace("ibug68_", "")
        x, y = p["xy"][0] * w, (1.0 - p["xy"][1]) * h
        ibug = name.isdigit()
        ax.annotate(
            name,
            (x, y),
            xytext=(3, 3) if ibug else (4, -9),
            textcoords="offset points",
            fontsize=6.5 if ibug else 5.2,
            color="#1a237e" if ibug else "#004d40",
        )
    fig.text(
        0.01,
        0.005,
        "iBUG-68 points by number (dark blue); Mimic's 60 further feature "
        "points by name (green); 128 in all",
        fontsize=9,
    )
    fig.savefig(out, dpi=150, pil_kwargs={"optimize": True})
    plt.close(fig)


VIEWS = ["front", "three_quarter", "side"]


def three_views(mesh_path, colours, legend, out):
    """The template from the front, three-quarter and side, coloured per vertex."""
    render(
        {
            "panels": [
                {"mesh": mesh_path, "title": v.replace("_", "-"), "colours": colours} for v in VIEWS
            ],
            "views": VIEWS,
            "width": 2100,
            "height": 1000,
            "caption": legend,
        },
        out,
    )


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("template", nargs="?", default="ict_skin")
    ap.add_argument("--out-dir", default=os.path.join(HERE, "..", "docs"))
    args = ap.parse_args()
    t = load_template(args.template)
    with tempfile.TemporaryDirectory() as tmp:
        mesh_path = os.path.join(tmp, "template.ply")
        write_mesh(mesh_path, Mesh(t.vertices, t.faces))
        rgba = np.tile(BASE + (1.0,), (t.num_vertices, 1))
        for muscle, colour in PALETTE.items():
            for side in ("_R", "_L"):
                rgba[t.regions[muscle + side]] = colour + (1.0,)
        colours = os.path.join(tmp, "muscles.npy")
        np.save(colours, rgba)
        legend = (
            "red orbicularis oris, orange zygomaticus major, yellow zygomaticus minor, purple "
            "masseter, blue depressor anguli oris, green orbicularis oculi, light blue "
            "frontalis (each split left and right)"
        )
        three_views(mesh_path, colours, legend, os.path.join(args.out_dir, "template_regions.png"))
        # The structural regions: what takes data, where it meets the generic head, the
        # analysis mask and the rigid parts.
        rgba = np.tile((0.55, 0.55, 0.58, 1.0), (t.num_vertices, 1))
        rgba[t.regions["fitted"]] = (0.93, 0.82, 0.7, 1.0)
        rgba[t.regions["analysis"] & t.regions["fitted"]] = (0.95, 0.7, 0.55, 1.0)
        rgba[t.regions["border"]] = (0.9, 0.3, 0.6, 1.0)
        rgba[t.regions["rigid"]] = (0.3, 0.7, 0.65, 1.0)
        colours = os.path.join(tmp, "structure.npy")
        np.save(colours, rgba)
        legend = (
            "orange: analysis mask (fitted); beige: rest of the fitted region; pink: border "
            "ring; teal: rigid (forehead, nose bridge, ears); grey: outside the fitted region"
        )
        out = os.path.join(args.out_dir, "template_structure.png")
        three_views(mesh_path, colours, legend, out)
        label_landmarks(t, mesh_path, os.path.join(args.out_dir, "template_landmarks.png"))
    print(
        "wrote template_regions.png, template_structure.png and template_landmarks.png in",
        args.out_dir,
    )


if __name__ == "__main__":
    main()
