"""The analysis of chapter 4: how the statistics of fitted smiles agree with those of the true
motion of the shipped people, and how fast the core analyses one expression at level 0 and at
level 2 (178,726 vertices), beside the same per-vertex quantities written with NumPy. Prints JSON
for bench/run."""

import json
import sys

import numpy as np
from common import ROOT, median_ms, region_checks

from mimic import _core
from mimic.operators import FitOptions, fit, load_template, read_landmarks, read_mesh
from mimic.operators.analysis import analyse_expression, analyse_heads

SCANS = ROOT / "data" / "scans"
TRUTH = np.load(SCANS / "expression_truth.npz")


def numpy_quantities(motion):
    out = []
    for h_axis in (0, 2):
        h, v = motion[:, h_axis], motion[:, 1]
        length = np.hypot(h, v)
        angle = np.mod(np.degrees(np.arctan2(v, h)), 360.0)
        exact = np.where(v >= 0, np.where(h >= 0, 1, 2), np.where(h < 0, 3, 4))
        out.append((length, np.abs(h), np.abs(v), np.where(length >= 0.5, angle, np.nan), exact))
    return out


def agreement(template):
    rows = []
    for person in ("S1", "S2", "S3"):
        fit_n = fit(
            read_mesh(SCANS / f"{person}_neutral.ply.xz"),
            read_landmarks(SCANS / f"{person}_neutral_landmarks.json"),
            template,
        )
        n = fit_n.vertices_in("scan")
        pose = np.load(SCANS / f"{person}_neutral_truth.npz")["scan_from_model"][:3, :3]
        for expression in ("small_smile", "big_smile"):
            e = fit(
                read_mesh(SCANS / f"{person}_{expression}.ply.xz"),
                read_landmarks(SCANS / f"{person}_{expression}_landmarks.json"),
                template,
                FitOptions(neutral=n),
            ).vertices_in("scan")
            got = analyse_heads(n, e, template, neutral_meta=fit_n.mesh("scan").meta)
            want = analyse_expression(
                TRUTH[f"{person}_{expression}_mv"].astype(float) @ pose, template
            )
            rows += region_checks(got, want, smile=f"{person} {expression}")
    return rows


def speed(template):
    out = {}
    motion0 = TRUTH["S1_big_smile_mv"].astype(float)
    loop = template.at(2).subdivision
    motion2 = np.asarray(loop.refine(motion0))
    for level, motion in ((0, motion0), (2, motion2)):
        ours = median_ms(lambda: _core.analyse_motion(motion), runs=15)[0]
        region = template.at(level).region("analysis")
        a = _core.analyse_motion(motion)
        stats = median_ms(lambda: _core.region_statistics(a, region), runs=15)[0]
        peer = median_ms(lambda: numpy_quantities(motion), runs=15)[0]
        whole = median_ms(lambda: analyse_expression(motion, template), runs=5, warmup=1)[0]
        out[level] = {
            "vertices": len(motion),
            "core_ms": ours,
            "face_statistics_ms": stats,
            "numpy_ms": peer,
            "every_region_ms": whole,
        }
    return out


def sheet_seconds(heads):
    """One figure sheet (3 people x 2 expressions x 3 views), the whole tool as a user runs it."""
    import subprocess
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        out = subprocess.run(
            [
                sys.executable,
                str(ROOT / "tools/figure_analysis.py"),
                "--heads",
                str(heads),
                "--out",
                tmp,
                "--only",
                "face_quadrants_xy",
            ],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
    return json.loads(out.strip().splitlines()[-1])["seconds"]


def write_heads(template, folder):
    from mimic.operators import write_mesh

    for person in ("S1", "S2", "S3"):
        n = fit(
            read_mesh(SCANS / f"{person}_neutral.ply.xz"),
            read_landmarks(SCANS / f"{person}_neutral_landmarks.json"),
            template,
        )
        write_mesh(folder / f"{person}_neutral.ply", n.mesh("scan"))
        for e in ("small_smile", "big_smile"):
            head = fit(
                read_mesh(SCANS / f"{person}_{e}.ply.xz"),
                read_landmarks(SCANS / f"{person}_{e}_landmarks.json"),
                template,
                FitOptions(neutral=n.vertices_in("scan")),
            )
            write_mesh(folder / f"{person}_{e}.ply", head.mesh("scan"))


def main():
    import tempfile
    from pathlib import Path

    template = load_template()
    with tempfile.TemporaryDirectory() as tmp:
        write_heads(template, Path(tmp))
        sheet = sheet_seconds(Path(tmp))
    json.dump(
        {"agreement": agreement(template), "speed": speed(template), "sheet": sheet}, sys.stdout
    )


if __name__ == "__main__":
    main()
