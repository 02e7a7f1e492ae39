"""Fidelity by landmark set: every shipped scan fitted (default method, level 0) with the
thesis's 13 registration points, the 68 iBUG points of its landmark file, and the full 128 (the
file's 68 plus the other 60 picked from truth with the files' 1 mm noise, where the scan shows
them). Prints JSON rows for bench/run."""

import json

import numpy as np
from common import ROOT

from mimic.operators import FitOptions, fit, load_template, read_landmarks, read_mesh
from mimic.operators.evaluate import fidelity
from mimic.operators.perturb import simulated_picks

SCANS = [f"S{p}_{e}" for p in (1, 2, 3) for e in ("neutral", "small_smile", "big_smile")]


def main():
    t = load_template()
    rows = []
    for name in SCANS:
        d = ROOT / "data" / "scans"
        scan = read_mesh(d / f"{name}.ply.xz")
        lm = read_landmarks(d / f"{name}_landmarks.json")
        truth = np.load(d / f"{name}_truth.npz")["skin"].astype(np.float64)
        for landmark_set in ("registration13", "ibug68", "full128"):
            names = t.landmark_sets[landmark_set]
            picks = lm
            if landmark_set == "full128":
                extra = [n for n in names if n not in lm.names]
                sim = simulated_picks(truth, t, extra, scan, noise=1.0, seed=11)
                picks = type(lm)(
                    list(lm.names) + sim.names, np.vstack([lm.positions, sim.positions]), lm.units
                )
                names = picks.names
            r = fit(scan, picks, t, FitOptions(landmarks_used=list(names)))
            f = fidelity(r, truth)
            rows.append(
                {
                    "scan": name,
                    "set": landmark_set,
                    "landmarks": len(names),
                    "left_out": len(r.landmark_check.inconsistent) if r.landmark_check else 0,
                    "scanned_median": f["scanned"]["correspondence"]["median"],
                    "scanned_p95": f["scanned"]["correspondence"]["p95"],
                    "all_p95": f["all"]["correspondence"]["p95"],
                    "flipped": f["flipped_triangles"],
                }
            )
    print(json.dumps(rows))


if __name__ == "__main__":
    main()
