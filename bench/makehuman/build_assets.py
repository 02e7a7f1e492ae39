"""Cuts the MakeHuman head and the targets the benchmarks use out of MakeHuman's repository
(makehumancommunity/makehuman, assets CC0: LICENSE.md here), into makehuman_head.npz:

    python3 bench/makehuman/build_assets.py MAKEHUMAN_GIT_DIR

The head: the base mesh's body vertices above the shoulders (y > 5.7 dm), its quads there
triangulated, in millimetres (MakeHuman is in decimetres), Y up, face toward +Z. Each target
is kept as its offsets of those vertices (mm). Identity targets come in bipolar pairs
(decrease, increase) and one-sided shapes; the smile's units are MakeHuman's expression units
(the caucasian set).
"""

import subprocess
import sys
from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parent / "makehuman_head.npz"
DM_TO_MM = 100.0
NECK_Y_DM = 5.7
T = "makehuman/data/targets/"
#: (decrease, increase) pairs: a person's weight w in [-1, 1] takes |w| of one of them.
PAIRS = {
    "head_width": ("head/head-scale-horiz-decr", "head/head-scale-horiz-incr"),
    "head_height": ("head/head-scale-vert-decr", "head/head-scale-vert-incr"),
    "head_depth": ("head/head-scale-depth-decr", "head/head-scale-depth-incr"),
    "head_fat": ("head/head-fat-decr", "head/head-fat-incr"),
    "head_age": ("head/head-age-decr", "head/head-age-incr"),
    "nose_width": ("nose/nose-scale-horiz-decr", "nose/nose-scale-horiz-incr"),
    "nose_length": ("nose/nose-scale-vert-decr", "nose/nose-scale-vert-incr"),
    "nose_depth": ("nose/nose-scale-depth-decr", "nose/nose-scale-depth-incr"),
    "nose_hump": ("nose/nose-hump-decr", "nose/nose-hump-incr"),
    "nose_point": ("nose/nose-point-width-decr", "nose/nose-point-width-incr"),
    "nostrils": ("nose/nose-nostrils-width-decr", "nose/nose-nostrils-width-incr"),
    "chin_prominent": ("chin/chin-prominent-decr", "chin/chin-prominent-incr"),
    "chin_width": ("chin/chin-width-decr", "chin/chin-width-incr"),
    "chin_height": ("chin/chin-height-decr", "chin/chin-height-incr"),
    "jaw_forward": ("chin/chin-prognathism-decr", "chin/chin-prognathism-incr"),
    "mouth_width": ("mouth/mouth-scale-horiz-decr", "mouth/mouth-scale-horiz-incr"),
    "mouth_height": ("mouth/mouth-scale-vert-decr", "mouth/mouth-scale-vert-incr"),
    "upper_lip": ("mouth/mouth-upperlip-volume-decr", "mouth/mouth-upperlip-volume-incr"),
    "lower_lip": ("mouth/mouth-lowerlip-volume-decr", "mouth/mouth-lowerlip-volume-incr"),
    "mouth_forward": ("mouth/mouth-trans-backward", "mouth/mouth-trans-forward"),
    "forehead_height": ("forehead/forehead-scale-vert-decr", "forehead/forehead-scale-vert-incr"),
    "forehead_slope": ("forehead/forehead-trans-backward", "forehead/forehead-trans-forward"),
    "brows_height": ("eyebrows/eyebrows-trans-down", "eyebrows/eyebrows-trans-up"),
    "eyes_l_size": ("eyes/l-eye-scale-decr", "eyes/l-eye-scale-incr"),
    "eyes_r_size": ("eyes/r-eye-scale-decr", "eyes/r-eye-scale-incr"),
    "cheeks_l": ("cheek/l-cheek-bones-decr", "cheek/l-cheek-bones-incr"),
    "cheeks_r": ("cheek/r-cheek-bones-decr", "cheek/r-cheek-bones-incr"),
}
#: One-sided shapes, weights in [0, 1].
SHAPES = ["head/head-oval", "head/head-round", "head/head-square", "head/head-triangular"]
#: The smile's expression units.
UNITS = [
    "expression/units/caucasian/mouth-corner-puller",
    "expression/units/caucasian/mouth-upward-retraction",
    "expression/units/caucasian/mouth-open",
    "expression/units/caucasian/eye-left-slit",
    "expression/units/caucasian/eye-right-slit",
]


def git_show(repo: Path, path: str) -> str:
    return subprocess.run(
        ["git", "--git-dir", str(repo), "show", f"HEAD:{path}"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout


def read_base(repo: Path):
    vertices, quads, group = [], [], None
    for line in git_show(repo, "makehuman/data/3dobjs/base.obj").splitlines():
        if line.startswith("v "):
            vertices.append([float(x) for x in line.split()[1:4]])
        elif line.startswith("g "):
            group = line.split()[1]
        elif line.startswith("f ") and group == "body":
            quads.append([int(t.split("/")[0]) - 1 for t in line.split()[1:]])
    return np.asarray(vertices), np.asarray(quads)


def read_target(repo: Path, name: str, n: int) -> np.ndarray:
    offsets = np.zeros((n, 3))
    for line in git_show(repo, T + name + ".target").splitlines():
        if line.strip() and not line.startswith("#"):
            i, x, y, z = line.split()
            offsets[int(i)] = [float(x), float(y), float(z)]
    return offsets


def main(repo: Path):
    vertices, quads = read_base(repo)
    body = np.unique(quads)
    keep = np.zeros(len(vertices), bool)
    keep[body[vertices[body, 1] > NECK_Y_DM]] = True
    quads = quads[keep[quads].all(axis=1)]
    ids = np.flatnonzero(keep)
    remap = -np.ones(len(vertices), np.int64)
    remap[ids] = np.arange(len(ids))
    q = remap[quads]
    faces = np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])
    out = {
        "vertices": (vertices[ids] * DM_TO_MM).astype(np.float32),
        "faces": faces.astype(np.int32),
        "makehuman_ids": ids.astype(np.int32),
    }
    names = [n for pair in PAIRS.values() for n in pair] + SHAPES + UNITS
    for name in names:
        out["target:" + name] = (read_target(repo, name, len(vertices))[ids] * DM_TO_MM).astype(
            np.float32
        )
    out["pairs"] = np.array([f"{k}={a}|{b}" for k, (a, b) in PAIRS.items()])
    out["shapes"] = np.array(SHAPES)
    out["units"] = np.array(UNITS)
    np.savez_compressed(OUT, **out)
    print(f"{OUT}: {len(ids)} vertices, {len(faces)} triangles, {len(names)} targets")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
