"""Fidelity on people of another family: MakeHuman heads and smiles (bench/makehuman/), scanned
by the team's simulator's scanner, on MakeHuman's topology. There is no ICT truth for them, so
the figures are MakeHuman's own correspondence (all mm):

- consistency across people: template vertex i, fitted on person P, lies at some point of P's
  MakeHuman surface (a triangle and barycentric coordinates); on person Q it should lie at the
  same MakeHuman point. The error is the distance from where Q's fit put vertex i to that point,
  over the face vertices that both fits put on the skin (within 1.5 mm of it);
- motion: each smile fitted from its person's fitted neutral; the true motion of vertex i is the
  motion of its MakeHuman point from the neutral to the smile (into the neutral scan's frame);
- chapter 4: each fitted smile's analysis against the analysis of that true motion, by the
  same region checks as the out-of-span ICT people (common.region_checks);
- landmarks: how far the final head's landmark vertices lie from the picks.

    bench/makehuman_fidelity.py       prints JSON for bench/run
"""

import json
import sys
from itertools import permutations

import numpy as np
from common import ROOT, region_checks
from make_people import people

from mimic.operators import FitOptions, fit, load_template, read_landmarks, read_mesh
from mimic.operators._native import core
from mimic.operators.analysis import analyse_heads, analyse_motion_of
from mimic.operators.expression import motion_vectors
from mimic.operators.fit import DEFAULT_METHOD, METHODS

HERE = ROOT / "bench" / "makehuman"
METHODS_IN_ORDER = [DEFAULT_METHOD] + [m for m in METHODS if m != DEFAULT_METHOD]
ON_SKIN_MM = 1.5
MOVING_MM = 3.0


def surface_points(vertices, faces, points):
    """(triangle, barycentric, distance) of each point's nearest point on the surface."""
    hits = core.TriangleBvh(vertices, faces).closest_points(points)
    return np.asarray(hits.triangle), np.asarray(hits.barycentric), np.asarray(hits.distance)


def at(vertices, faces, triangle, barycentric):
    return np.einsum("nk,nkd->nd", barycentric, vertices[faces[triangle]])


def landmark_error(result, lm, template):
    names = [n for n in lm.names if n in template.landmark_names]
    got = template.landmark_positions(names, result.vertices_in("scan"))
    want = lm.subset(names).positions
    return float(np.median(np.linalg.norm(got - want, axis=1)))


def main():
    recipe = HERE / "makehuman.json"
    folder = people(
        recipe,
        HERE / "scan_people.py",
        [HERE / "makehuman_head.npz", HERE / "landmarks.json"],
    )
    doc = json.loads(recipe.read_text())
    t = load_template()
    face = t.regions["face"]
    data = {}
    for person in doc["people"]:
        for e in person["expressions"]:
            stem = folder / f"{person['name']}_{e}"
            truth = np.load(f"{stem}_truth.npz")
            data[person["name"], e] = (
                read_mesh(f"{stem}.ply"),
                read_landmarks(f"{stem}_landmarks.json"),
                truth["vertices"].astype(np.float64),
                truth["faces"].astype(np.int64),
                truth["scan_from_model"],
            )
    names = [p["name"] for p in doc["people"]]
    consistency, motion, landmarks, checks = [], [], [], []
    for method in METHODS_IN_ORDER:
        neutrals, metas, where = {}, {}, {}
        for p in names:
            scan, lm, mh, mh_faces, _ = data[p, "neutral"]
            r = fit(scan, lm, t, FitOptions(method=method))
            neutrals[p] = r.vertices_in("scan")
            metas[p] = r.mesh("scan").meta
            where[p] = surface_points(mh, mh_faces, neutrals[p])
            landmarks.append(
                {"method": method, "scan": f"{p}_neutral", "median": landmark_error(r, lm, t)}
            )
        errors = []
        for p, q in permutations(names, 2):
            tri, bary, dist_p = where[p]
            _, _, dist_q = where[q]
            mh_q, faces_q = data[q, "neutral"][2], data[q, "neutral"][3]
            on = face & (dist_p < ON_SKIN_MM) & (dist_q < ON_SKIN_MM)
            target = at(mh_q, faces_q, tri[on], bary[on])
            errors.append(np.linalg.norm(neutrals[q][on] - target, axis=1))
        errors = np.concatenate(errors)
        consistency.append(
            {
                "method": method,
                "median": float(np.median(errors)),
                "p95": float(np.percentile(errors, 95)),
                "pairs": len(names) * (len(names) - 1),
            }
        )
        for p in names:
            scan_n, _, mh_n, faces_n, m_n = data[p, "neutral"]
            scan_s, lm_s, mh_s, _, m_s = data[p, "smile"]
            tri, bary, dist = where[p]
            # The smile's MakeHuman surface in the neutral scan's frame.
            to_neutral = m_n @ np.linalg.inv(m_s)
            mh_s_in_n = mh_s @ to_neutral[:3, :3].T + to_neutral[:3, 3]
            true = at(mh_s_in_n, faces_n, tri, bary) - at(mh_n, faces_n, tri, bary)
            on = face & (dist < ON_SKIN_MM)
            moving = on & (np.linalg.norm(true, axis=1) > MOVING_MM)
            # Every vertex's truth is the motion of the MakeHuman point nearest to where the
            # neutral's fit put it. (The analysis reads the part of each region a scan sees.)
            want = analyse_motion_of(neutrals[p], true, t, neutral_meta=metas[p])
            runs = [(method, None)]
            if method != "thesis" and scan_s.colours is not None and scan_n.colours is not None:
                runs.append((method + " + colour", scan_n))
            for label, neutral_scan in runs:
                options = FitOptions(method=method, neutral=neutrals[p], neutral_scan=neutral_scan)
                r = fit(scan_s, lm_s, t, options)
                mv = motion_vectors(neutrals[p], r.vertices_in("scan"), t).vectors
                err = np.linalg.norm(mv - true, axis=1)
                got = analyse_heads(neutrals[p], r.vertices_in("scan"), t, neutral_meta=metas[p])
                checks += region_checks(got, want, smile=f"{p} smile", method=label)
                motion.append(
                    {
                        "method": label,
                        "smile": f"{p}_smile",
                        "median": float(np.median(err[on])),
                        "moving_median": float(np.median(err[moving])),
                        "moving_vertices": int(moving.sum()),
                        "true_moving_median": float(
                            np.median(np.linalg.norm(true[moving], axis=1))
                        ),
                        "fitted_moving_median": float(
                            np.median(np.linalg.norm(mv[moving], axis=1))
                        ),
                    }
                )
                landmarks.append(
                    {"method": label, "scan": f"{p}_smile", "median": landmark_error(r, lm_s, t)}
                )
    print(
        json.dumps(
            {
                "folder": str(folder),
                "consistency": consistency,
                "motion": motion,
                "landmarks": landmarks,
                "checks": checks,
            }
        )
    )


if __name__ == "__main__":
    main(*sys.argv[1:])
