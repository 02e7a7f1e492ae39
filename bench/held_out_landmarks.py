"""Held-out landmarks on the real scan (Lee Perry-Smith): the 68 picks split into three folds,
each left out of the fit in turn; how far each fitted head's landmark vertices land from the
picks it did not see (mm, by the registration's scale). Prints JSON for bench/run.

    bench/held_out_landmarks.py
"""

import json

import numpy as np
from common import ROOT

from mimic.operators import FitOptions, fit, load_template, read_landmarks, read_mesh
from mimic.operators.fit import DEFAULT_METHOD, METHODS

METHODS_IN_ORDER = [DEFAULT_METHOD] + [m for m in METHODS if m != DEFAULT_METHOD]
FOLDS = 3


def main():
    d = ROOT / "data" / "lee_perry_smith"
    scan = read_mesh(d / "LeePerrySmith.obj.xz")
    lm = read_landmarks(d / "LeePerrySmith_landmarks.json")
    t = load_template()
    names = list(lm.names)
    rows = []
    for method in METHODS_IN_ORDER:
        errors, off_span = [], []
        for k in range(FOLDS):
            held = names[k::FOLDS]
            used = [n for n in names if n not in held]
            r = fit(scan, lm, t, FitOptions(method=method, landmarks_used=used))
            found = t.landmark_positions(held, r.vertices_in("scan")[: t.num_vertices])
            e = np.linalg.norm(found - lm.subset(held).positions, axis=1) * r.registration.scale
            errors += list(e)
            off_span.append(bool(r.off_span))
        e = np.array(errors)
        rows.append(
            {
                "method": method,
                "median": float(np.median(e)),
                "p90": float(np.percentile(e, 90)),
                "max": float(e.max()),
                "off_span_folds": sum(off_span),
            }
        )
    print(json.dumps({"landmarks": len(names), "folds": FOLDS, "rows": rows}))


if __name__ == "__main__":
    main()
