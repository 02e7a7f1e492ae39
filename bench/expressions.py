"""Expressions against truth: motion vectors of each shipped person's smiles, and every smile
cloned onto every other person, by each cloning method. Prints JSON for bench/run (and is what
tests/operators/test_expressions.py measures on a subset)."""

import json
import time

import numpy as np
from common import ROOT

from mimic.operators import FitOptions, fit, load_template, read_landmarks, read_mesh
from mimic.operators.evaluate import scanned_mask
from mimic.operators.expression import CLONE_METHODS, Cloner, motion_vectors

PEOPLE = ("S1", "S2", "S3")
SMILES = ("small_smile", "big_smile")
DATA = ROOT / "data" / "scans"


def load(name):
    return (
        read_mesh(DATA / f"{name}.ply.xz"),
        read_landmarks(DATA / f"{name}_landmarks.json"),
        np.load(DATA / f"{name}_truth.npz")["skin"].astype(np.float64),
    )


def main():
    t = load_template()
    face = t.regions["face"]
    truth = np.load(DATA / "expression_truth.npz")
    fits, masks = {}, {}
    for p in PEOPLE:
        mesh, lm, skin = load(f"{p}_neutral")
        fits[p, "neutral"] = fit(mesh, lm, t).vertices_in("scan")
        masks[p, "neutral"] = scanned_mask(mesh, skin)
        for e in SMILES:
            mesh, lm, skin = load(f"{p}_{e}")
            fits[p, e] = fit(mesh, lm, t, FitOptions(neutral=fits[p, "neutral"])).vertices_in(
                "scan"
            )
            masks[p, e] = scanned_mask(mesh, skin)
    rows = {"motion": [], "clone": []}
    for p in PEOPLE:
        for e in SMILES:
            mv = motion_vectors(fits[p, "neutral"], fits[p, e], t)
            true = truth[f"{p}_{e}_mv"].astype(np.float64)
            m = face & masks[p, "neutral"] & masks[p, e]
            err = np.linalg.norm(mv.vectors - true, axis=1)[m]
            err_u = np.linalg.norm(mv.unstabilised - true, axis=1)[m]
            big = np.linalg.norm(true, axis=1)[m] > 3.0
            # Beyond the face, where a smile moves little or nothing: confined and not.
            out = ~face
            whole = motion_vectors(fits[p, "neutral"], fits[p, e], t, confine=False).vectors
            err_out = np.linalg.norm(mv.vectors - true, axis=1)[out]
            err_whole = np.linalg.norm(whole - true, axis=1)[out]
            rows["motion"].append(
                {
                    "person": p,
                    "expression": e,
                    "median": float(np.median(err)),
                    "p95": float(np.percentile(err, 95)),
                    "moving_median": float(np.median(err[big])),
                    "unstabilised_median": float(np.median(err_u)),
                    "outside_face_median": float(np.median(err_out)),
                    "outside_face_unconfined_median": float(np.median(err_whole)),
                    "true_motion_median": float(np.median(np.linalg.norm(true, axis=1)[m])),
                }
            )
    for b in PEOPLE:
        cloner = Cloner(fits[b, "neutral"], t)
        b_true = np.load(DATA / f"{b}_neutral_truth.npz")["skin"].astype(np.float64)
        m = face & masks[b, "neutral"]
        for a in PEOPLE:
            if a == b:
                continue
            for e in SMILES:
                true_disp = truth[f"{a}_{e}__on__{b}"].astype(np.float64) - b_true
                for method in CLONE_METHODS:
                    t0 = time.perf_counter()
                    out = cloner.clone(fits[a, "neutral"], fits[a, e], method=method)
                    ms = (time.perf_counter() - t0) * 1e3
                    err = np.linalg.norm((out - fits[b, "neutral"]) - true_disp, axis=1)[m]
                    rows["clone"].append(
                        {
                            "source": a,
                            "target": b,
                            "expression": e,
                            "method": method,
                            "median": float(np.median(err)),
                            "p95": float(np.percentile(err, 95)),
                            "ms": ms,
                        }
                    )
    print(json.dumps(rows))


if __name__ == "__main__":
    main()
