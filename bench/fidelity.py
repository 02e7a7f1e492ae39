"""The fidelity table: every shipped scan (or those named), every fitting method (the default
first), subdivision level 0, against truth. Prints JSON rows for bench/run."""

import json
import sys

import numpy as np
from common import ROOT

from mimic.operators import FitOptions, fit, load_template, read_landmarks, read_mesh
from mimic.operators.evaluate import fidelity
from mimic.operators.fit import DEFAULT_METHOD, METHODS

METHODS_IN_ORDER = [DEFAULT_METHOD] + [m for m in METHODS if m != DEFAULT_METHOD]
SCANS = [f"S{p}_{e}" for p in (1, 2, 3) for e in ("neutral", "small_smile", "big_smile")]


def main(names):
    t = load_template()
    rows = []
    for name in names or SCANS:
        d = ROOT / "data" / "scans"
        scan = read_mesh(d / f"{name}.ply.xz")
        lm = read_landmarks(d / f"{name}_landmarks.json")
        truth = np.load(d / f"{name}_truth.npz")["skin"].astype(np.float64)
        for method in METHODS_IN_ORDER:
            r = fit(scan, lm, t, FitOptions(method=method))
            f = fidelity(r, truth)
            rows.append(
                {
                    "scan": name,
                    "method": method,
                    "scanned_median": f["scanned"]["correspondence"]["median"],
                    "scanned_p95": f["scanned"]["correspondence"]["p95"],
                    "surface_median": f["scanned"]["surface_distance"]["median"],
                    "all_p95": f["all"]["correspondence"]["p95"],
                    "flipped": f["flipped_triangles"],
                    "fit_ms": sum(v for k, v in r.timings_ms.items()),
                }
            )
    print(json.dumps(rows))


if __name__ == "__main__":
    main(sys.argv[1:])
