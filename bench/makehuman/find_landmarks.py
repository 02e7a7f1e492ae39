"""Chooses the MakeHuman head's landmark vertices once (landmarks.json): the 68 iBUG points as
fixed vertices of the MakeHuman base mesh, as a person would pick them on every MakeHuman
person.

    python3 bench/makehuman/find_landmarks.py

Eleven anchors are found on the base head by its anatomy (the nose tip, the nasion, the lips
and the chin on the midline profile; the eye corners either side of MakeHuman's eye joints;
the mouth corners beside the lips). The ICT template is fitted to the base head through them
without the morphable model (nicp), and each of its 68 landmarks takes the MakeHuman vertex
nearest to where the fit put it.
"""

import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
import common  # noqa: E402,F401  (the built module on the path)

from mimic.operators import FitOptions, Landmarks, Mesh, fit, load_template  # noqa: E402
from mimic.operators._native import core  # noqa: E402

#: MakeHuman's eye joints (base mesh groups joint-l-eye, joint-r-eye), mm.
EYES = {"L": np.array([30.8, 728.4, 124.5]), "R": np.array([-30.8, 728.4, 124.5])}


def anchors(v: np.ndarray) -> dict:
    mid = v[np.abs(v[:, 0]) < 1.5]
    tip = mid[np.argmax(mid[:, 2])]
    bridge = mid[(mid[:, 1] > tip[1] + 10) & (mid[:, 1] < tip[1] + 60) & (mid[:, 2] > 100)]
    nasion = bridge[np.argmin(bridge[:, 2])]
    front = mid[(mid[:, 1] < tip[1] - 60) & (mid[:, 2] > 90)]
    chin = front[np.argmin(front[:, 1])]
    tree = core.KdTree(v)

    def surface(p):
        idx, _ = tree.nearest(np.asarray([p], np.float64))
        return v[int(np.asarray(idx)[0])]

    def most_forward(lo, hi):
        band = mid[(mid[:, 1] > tip[1] + lo) & (mid[:, 1] < tip[1] + hi)]
        return band[np.argmax(band[:, 2])]

    upper_lip, lower_lip = most_forward(-30, -15), most_forward(-55, -38)
    slit_y = (upper_lip[1] + lower_lip[1]) / 2
    points = {
        "ibug68_30": tip,
        "ibug68_27": nasion,
        "ibug68_08": chin,
        "ibug68_51": upper_lip,
        "ibug68_57": lower_lip,
    }
    for side, outer, inner in (("R", "ibug68_36", "ibug68_39"), ("L", "ibug68_45", "ibug68_42")):
        c, out = EYES[side], np.sign(EYES[side][0])
        points[outer] = surface(c + [14.0 * out, 0.0, 8.0])
        points[inner] = surface(c + [-14.0 * out, 0.0, 12.0])
    for name, sign in (("ibug68_48", -1.0), ("ibug68_54", 1.0)):
        points[name] = surface([23.0 * sign, slit_y, tip[2] - 30.0])
    return points


def main():
    d = np.load(HERE / "makehuman_head.npz")
    v = d["vertices"].astype(np.float64)
    t = load_template()
    picks = anchors(v)
    lm = Landmarks(list(picks), np.array(list(picks.values())), units="mm")
    r = fit(Mesh(v, d["faces"]), lm, t, FitOptions(method="nicp"))
    names = t.landmark_sets["ibug68"]
    where = t.landmark_positions(names, r.vertices_in("scan"))
    idx, dist = core.KdTree(v).nearest(where)
    out = {n: int(i) for n, i in zip(names, np.asarray(idx))}
    (HERE / "landmarks.json").write_text(json.dumps(out, indent=1) + "\n")
    anchor_err = [np.linalg.norm(v[out[n]] - p) for n, p in picks.items()]
    print(
        f"landmarks.json: 68 MakeHuman vertices, {np.median(np.asarray(dist)):.2f} mm (median) "
        f"from the fit's landmarks; the anchors' vertices {np.median(anchor_err):.1f} mm from the "
        f"anchors (max {max(anchor_err):.1f})"
    )


if __name__ == "__main__":
    main()
