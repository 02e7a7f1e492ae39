"""Fidelity on people the benchmarks make themselves (bench/people/*.json, scanned by the team's
simulator through make_people.py): people outside the morphable model's span, in other units and
frames. Every scan fitted by every method from the generic head, against its truth; every smile
fitted again from its person's fitted neutral, and its motion vectors against the true motion,
and chapter 4's region checks of its analysis against the analysis of the true motion (as
bench/analysis.py on the shipped people). All figures in mm. Prints JSON for bench/run.

    bench/fidelity_people.py [RECIPE]     (default: out_of_span)
"""

import json
import sys

import numpy as np
from common import region_checks
from make_people import RECIPES, people

from mimic.operators import FitOptions, fit, load_template, read_landmarks, read_mesh
from mimic.operators.analysis import analyse_expression, analyse_heads
from mimic.operators.evaluate import fidelity, scanned_mask
from mimic.operators.expression import motion_vectors
from mimic.operators.fit import DEFAULT_METHOD, METHODS

METHODS_IN_ORDER = [DEFAULT_METHOD] + [m for m in METHODS if m != DEFAULT_METHOD]


def main(name):
    recipe_path = RECIPES / f"{name}.json"
    recipe = json.loads(recipe_path.read_text())
    folder = people(recipe_path)
    t = load_template()
    face = t.regions["face"]
    rows, motion, checks = [], [], []
    for person in recipe["people"]:
        p = person["name"]
        mm = 1.0 / person.get("output", {}).get("scale", 1.0)  # millimetres per scan unit
        scans = {}
        for e in person["expressions"]:
            stem = folder / f"{p}_{e}"
            truth = np.load(f"{stem}_truth.npz")
            scans[e] = (read_mesh(f"{stem}.ply"), read_landmarks(f"{stem}_landmarks.json"), truth)
        neutrals, neutral_meta = {}, {}
        for e, (scan, lm, truth) in scans.items():
            skin = truth["skin"].astype(np.float64)
            for method in METHODS_IN_ORDER:
                r = fit(scan, lm, t, FitOptions(method=method))
                if e == "neutral":
                    neutrals[method] = r.vertices_in("scan")
                    neutral_meta[method] = r.mesh("scan").meta
                f = fidelity(r, skin, scanned_within=1.0 / mm)
                rows.append(
                    {
                        "person": p,
                        "scan": f"{p}_{e}",
                        "method": method,
                        "warp": person.get("warp", {}),
                        "scanned_median": mm * f["scanned"]["correspondence"]["median"],
                        "scanned_p95": mm * f["scanned"]["correspondence"]["p95"],
                        "surface_median": mm * f["scanned"]["surface_distance"]["median"],
                        "all_p95": mm * f["all"]["correspondence"]["p95"],
                        "flipped": f["flipped_triangles"],
                    }
                )
        # Motion: each smile from its person's fitted neutral, against the truth's own motion
        # (the model-frame offsets turned into the neutral scan's frame and units).
        scan_n, _, truth_n = scans["neutral"]
        turn = truth_n["scan_from_model"][:3, :3]
        seen_n = scanned_mask(scan_n, truth_n["skin"].astype(np.float64), 1.0 / mm)
        for e, (scan, lm, truth) in scans.items():
            if e == "neutral":
                continue
            true = truth["expression_offsets_mm"].astype(np.float64) @ turn.T
            seen = seen_n & scanned_mask(scan, truth["skin"].astype(np.float64), 1.0 / mm)
            m = face & seen
            moving = np.linalg.norm(true, axis=1)[m] * mm > 3.0
            # The true motion's own analysis: its offsets are in the model's frame, which is
            # the template's axes, in mm.
            want = analyse_expression(truth["expression_offsets_mm"].astype(np.float64), t)
            runs = [(method, None) for method in METHODS_IN_ORDER]
            if scan.colours is not None and scan_n.colours is not None:
                # With the neutral's scan, the skin followed by its colour (stage "track").
                runs += [(method, scan_n) for method in METHODS_IN_ORDER if method != "thesis"]
            for method, neutral_scan in runs:
                options = FitOptions(
                    method=method, neutral=neutrals[method], neutral_scan=neutral_scan
                )
                r = fit(scan, lm, t, options)
                mv = motion_vectors(neutrals[method], r.vertices_in("scan"), t).vectors
                err = mm * np.linalg.norm(mv - true, axis=1)[m]
                label = method + (" + colour" if neutral_scan is not None else "")
                got = analyse_heads(
                    neutrals[method], r.vertices_in("scan"), t, neutral_meta=neutral_meta[method]
                )
                checks += region_checks(got, want, smile=f"{p} {e}", method=label)
                motion.append(
                    {
                        "person": p,
                        "expression": e,
                        "method": method + (" + colour" if neutral_scan is not None else ""),
                        "fit_s": sum(r.timings_ms.values()) / 1e3,
                        "median": float(np.median(err)),
                        "p95": float(np.percentile(err, 95)),
                        "moving_median": float(np.median(err[moving])) if moving.any() else None,
                        "true_motion_median": float(
                            np.median(mm * np.linalg.norm(true, axis=1)[m])
                        ),
                    }
                )
    print(
        json.dumps(
            {
                "recipe": name,
                "folder": str(folder),
                "rows": rows,
                "motion": motion,
                "checks": checks,
            }
        )
    )


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "out_of_span")
