"""Core stages on the template and a shipped scan: Procrustes, RBF fit and apply, Loop levels 1
and 2. Run by bench/run; prints JSON rows for it."""

import json

from common import ROOT, median_ms

from mimic import _core
from mimic.operators import load_template, read_landmarks
from mimic.operators.registration import register


def main():
    t = load_template()
    lm = read_landmarks(ROOT / "data/scans/S1_neutral_landmarks.json")
    src, dst = lm.positions, t.landmark_positions(lm.names)
    rows = []
    rows.append(("procrustes, 68 landmarks", *median_ms(lambda: _core.procrustes(src, dst), 200)))
    rows.append(
        (
            "robust procrustes, 68 landmarks",
            *median_ms(lambda: _core.robust_procrustes(src, dst), 200),
        )
    )
    reg = register(lm, t)
    goal = reg.to_template(src)
    rows.append(
        (
            "rbf fit, 68 centres (biharmonic)",
            *median_ms(lambda: _core.RbfWarp(dst, goal - dst, "biharmonic"), 100),
        )
    )
    warp = _core.RbfWarp(dst, goal - dst, "biharmonic")
    rows.append(
        ("rbf apply, 11,248 template vertices", *median_ms(lambda: warp.apply(t.vertices), 30))
    )
    for level in (1, 2):
        rows.append(
            (
                f"loop level {level} set-up (topology + stencils)",
                *median_ms(lambda: _core.LoopSubdivision(t.num_vertices, t.faces, level), 5, 1),
            )
        )
        loop = _core.LoopSubdivision(t.num_vertices, t.faces, level)
        rows.append(
            (
                f"loop level {level} refine ({loop.num_refined_vertices:,} vertices)",
                *median_ms(lambda: loop.refine(t.vertices), 30),
            )
        )
    print(json.dumps(rows))


if __name__ == "__main__":
    main()
