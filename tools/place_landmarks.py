#!/usr/bin/python3
"""Places the template's landmarks on a scan that has none, once, for a person to check.

    tools/place_landmarks.py SCAN OUT_landmarks.json [--units unknown]

How: the template is put on the scan without landmarks (its nose tip and crown on the scan's,
then similarity ICP of the face), fitted by non-rigid ICP, and its landmarks are read off the
fitted head and snapped to the scan. Look at them (tools/render_views.py) before trusting them.
This is how data/lee_perry_smith/LeePerrySmith_landmarks.json was made.
"""

import argparse
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.environ.get("MIMIC_BUILD_DIR", os.path.join(HERE, "..", "build")))
from mimic import _core  # noqa: E402
from mimic.operators import Landmarks, load_template, read_mesh, write_landmarks  # noqa: E402
from mimic.operators.dense import ScanSurface  # noqa: E402


def initial_similarity(scan_v, template):
    """Scale and translation from the nose tip (most forward point of the upper body) and the
    crown (highest point), both +Y up and facing +Z."""
    t = template.vertices
    t_nose = template.landmark_positions(["ibug68_30"])[0]
    t_top = t[np.argmax(t[:, 1])]
    top = scan_v[np.argmax(scan_v[:, 1])]
    upper = scan_v[scan_v[:, 1] > top[1] - (top[1] - scan_v[:, 1].min()) * 0.6]
    nose = upper[np.argmax(upper[:, 2])]
    s = (t_top[1] - t_nose[1]) / (top[1] - nose[1])
    return s, t_nose - s * nose


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scan")
    ap.add_argument("out")
    ap.add_argument("--units", default="unknown")
    args = ap.parse_args()
    template = load_template()
    scan = read_mesh(args.scan)
    s, t = initial_similarity(scan.vertices, template)
    v = scan.vertices * s + t  # the scan in template space (mm)
    surface = ScanSurface(v, scan.faces)
    face = template.regions["face"] & template.at(0).fitted
    x = template.vertices.copy()
    for _ in range(30):  # similarity ICP of the template's face onto the scan
        hits = surface.bvh.closest_points(x[face], 15.0)
        ok = np.asarray(hits.triangle) >= 0
        r = _core.robust_procrustes(x[face][ok], np.asarray(hits.points)[ok], min_scale=0.5)
        x = np.asarray(r.transform.apply(x))
    opts = _core.NonrigidIcpOptions()
    opts.stiffness = [300.0, 100.0, 30.0, 10.0]
    opts.iterations_per_stage = 4
    opts.bending_weights = np.where(template.at(0).fitted, 1.0, 1000.0)
    empty = np.zeros((0, 3))
    fit = template.nonrigid_icp().fit(
        x, x, surface.bvh, np.zeros((0, 3), np.int32), empty, empty, template.at(0).fitted, opts
    )
    on_fit = template.landmark_positions(vertices=np.asarray(fit.vertices))
    snapped = np.asarray(surface.bvh.closest_points(on_fit).points)
    positions = (snapped - t) / s  # back to the scan's own frame and units
    write_landmarks(
        args.out,
        Landmarks(
            template.landmark_names,
            positions,
            args.units,
            {
                "source": os.path.basename(args.scan),
                "placed_by": "tools/place_landmarks.py, then checked",
            },
        ),
    )
    print(f"{args.out}: {len(positions)} landmarks; scale guess {s:.4g} mm per unit")


if __name__ == "__main__":
    main()
