#!/usr/bin/python3
"""Figure: a scan, its fit and the fit's distance to the scan (fit_error), side by side.

    tools/figure_fit.py SCAN LANDMARKS OUT.png [--view front|side|three_quarter]

The colours are those of Blender's `fit_error` attribute: blue on the scan, through green and
yellow, red at 2 mm and beyond, grey where there is no scan within 20 mm.
"""

import argparse
import json
import os
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.environ.get("MIMIC_BUILD_DIR", os.path.join(HERE, "..", "build")))
from mimic import operators as mo  # noqa: E402
from mimic.operators.background import run_blender  # noqa: E402
from mimic.operators.quality import error_colours, measure  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scan")
    ap.add_argument("landmarks")
    ap.add_argument("out")
    ap.add_argument("--view", default="three_quarter")
    ap.add_argument("--subdivisions", type=int, default=1)
    args = ap.parse_args()
    scan = mo.read_mesh(args.scan)
    options = mo.FitOptions(subdivisions=args.subdivisions)
    result = mo.fit(scan, mo.read_landmarks(args.landmarks), mo.load_template(), options)
    q = measure(result)
    with tempfile.TemporaryDirectory() as tmp:
        # Everything in template space (mm, +Y up) so that the panels share one scale.
        surface = mo.Mesh(result.scan_surface.vertices, scan.faces)
        mo.write_mesh(os.path.join(tmp, "scan.ply"), surface)
        mo.write_mesh(os.path.join(tmp, "fit.ply"), mo.Mesh(result.vertices, result.faces))
        np.save(os.path.join(tmp, "error.npy"), error_colours(q.fit_to_scan))
        med = q.as_dict()["fit_to_scan"]["median"]
        panels = [
            {"mesh": os.path.join(tmp, "scan.ply"), "title": "scan"},
            {
                "mesh": os.path.join(tmp, "fit.ply"),
                "title": "fitted template",
                "colour": [0.72, 0.78, 0.86, 1.0],
            },
            {
                "mesh": os.path.join(tmp, "fit.ply"),
                "title": f"fit_error: median {med:.3f} mm, red at 2 mm",
                "colours": os.path.join(tmp, "error.npy"),
            },
        ]
        spec = {"panels": panels, "view": args.view, "width": 1800, "height": 800}
        spec_path = os.path.join(tmp, "spec.json")
        json.dump(spec, open(spec_path, "w"))
        run_blender("--python", os.path.join(HERE, "render_views.py"), "--", args.out, spec_path)
    print(json.dumps(q.as_dict(), indent=1))


if __name__ == "__main__":
    main()
