"""Held-out landmarks on the real scan (Lee Perry-Smith): the 68 picks split into three folds,
each left out of the fit in turn; how far each fitted head's landmark vertices land from the
picks it did not see (mm, by the registration's scale). Prints JSON for bench/run.

    bench/held_out_landmarks.py
"""

import json

import numpy as np
from common import ROOT

from mimic.operators import load_template, read_landmarks, read_mesh
from mimic.operators.evaluate import held_out_landmark_errors
from mimic.operators.fit import DEFAULT_METHOD, METHODS

METHODS_IN_ORDER = [DEFAULT_METHOD] + [m for m in METHODS if m != DEFAULT_METHOD]
FOLDS = 3


def main():
    d = ROOT / "data" / "lee_perry_smith"
    scan = read_mesh(d / "LeePerrySmith.obj.xz")
    lm = read_landmarks(d / "LeePerrySmith_landmarks.json")
    t = load_template()
    rows = []
    for method in METHODS_IN_ORDER:
        e, off_span = held_out_landmark_errors(scan, lm, t, method, FOLDS)
        rows.append(
            {
                "method": method,
                "median": float(np.median(e)),
                "p90": float(np.percentile(e, 90)),
                "max": float(e.max()),
                "off_span_folds": sum(off_span),
            }
        )
    print(json.dumps({"landmarks": len(lm.names), "folds": FOLDS, "rows": rows}))


if __name__ == "__main__":
    main()
