#!/usr/bin/env python3
"""Rebuilds the default template, data/templates/ict_skin, from the ICT-FaceKit data copied into
data/source/ict (MIT licence, USC Institute for Creative Technologies).

    python3 blend_files/build_template.py          (after ./setup.sh: it uses the built module)

The template is the ICT skin: vertices 0-11247 in ICT order, in millimetres (ICT is in cm), +Y up,
face toward +Z. Faces that touch any other part of the ICT head (mouth socket, eyes, teeth) are
dropped. The mesh keeps ICT's quads and its UV layout (two UDIM tiles: the face, then the back of
the head and the neck); Mimic triangulates on loading. Landmarks: the 68 iBUG points by vertex id
(ibug68_00..ibug68_67, as in the shared scans' landmark files) and 60 more feature points
(template_anatomy.py); landmark sets ibug68, registration13 and full128; regions; and the
left/right mirror map. build_model.py writes its morphable model (model.npz); then
build_generic_head.py makes the .blend from it.
"""

import json
import lzma
import os
import shutil
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, os.environ.get("MIMIC_BUILD_DIR", str(ROOT / "build")))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from template_anatomy import REGISTRATION13, Anatomy  # noqa: E402

from mimic.operators.mesh_io import triangulate  # noqa: E402

SOURCE = ROOT / "data" / "source" / "ict"
OUT = ROOT / "data" / "templates" / "ict_skin"
N_SKIN = 11248  # face + head and neck
N_FACE = 9409  # ICT's face area

# What each iBUG-68 point marks (Multi-PIE numbering, 0-based; "right" is the subject's right).
IBUG68_ANATOMY = (
    ["jaw contour, right, at the ear"]
    + [f"jaw contour, right, {k} of 7 toward the chin" for k in range(1, 8)]
    + ["chin (menton)"]
    + [f"jaw contour, left, {k} of 7 from the chin" for k in range(7, 0, -1)]
    + ["jaw contour, left, at the ear"]
    + [
        "right eyebrow, outer end",
        "right eyebrow",
        "right eyebrow, peak",
        "right eyebrow",
        "right eyebrow, inner end",
        "left eyebrow, inner end",
        "left eyebrow",
        "left eyebrow, peak",
        "left eyebrow",
        "left eyebrow, outer end",
    ]
    + ["nose bridge, top (nasion)", "nose bridge", "nose bridge", "nose tip (pronasale)"]
    + [
        "right nostril, outer edge",
        "right nostril",
        "base of the nose (subnasale)",
        "left nostril",
        "left nostril, outer edge",
    ]
    + [
        "right eye, outer corner",
        "right eye, upper lid, outer",
        "right eye, upper lid, inner",
        "right eye, inner corner",
        "right eye, lower lid, inner",
        "right eye, lower lid, outer",
        "left eye, inner corner",
        "left eye, upper lid, inner",
        "left eye, upper lid, outer",
        "left eye, outer corner",
        "left eye, lower lid, outer",
        "left eye, lower lid, inner",
    ]
    + [
        "mouth, right corner",
        "upper lip, outer, right",
        "upper lip, outer, right of centre",
        "upper lip, outer, centre",
        "upper lip, outer, left of centre",
        "upper lip, outer, left",
        "mouth, left corner",
        "lower lip, outer, left",
        "lower lip, outer, left of centre",
        "lower lip, outer, centre",
        "lower lip, outer, right of centre",
        "lower lip, outer, right",
        "mouth, right inner corner",
        "upper lip, inner, right",
        "upper lip, inner, centre",
        "upper lip, inner, left",
        "mouth, left inner corner",
        "lower lip, inner, left",
        "lower lip, inner, centre",
        "lower lip, inner, right",
    ]
)
assert len(IBUG68_ANATOMY) == 68


def read_obj(path: Path):
    """(vertices, faces, texture coordinates, each face's texture coordinate ids)."""
    verts, faces, texcoords, face_uvs = [], [], [], []
    for line in lzma.decompress(path.read_bytes()).decode().splitlines():
        if line.startswith("v "):
            verts.append([float(x) for x in line.split()[1:4]])
        elif line.startswith("vt "):
            texcoords.append([float(x) for x in line.split()[1:3]])
        elif line.startswith("f "):
            faces.append([int(t.split("/")[0]) - 1 for t in line.split()[1:]])
            face_uvs.append([int(t.split("/")[1]) - 1 for t in line.split()[1:]])
    return np.array(verts), faces, np.array(texcoords), face_uvs


def ranges(mask: np.ndarray) -> list[list[int]]:
    """Half-open index ranges covering the True entries (compact for JSON)."""
    idx = np.flatnonzero(mask)
    if len(idx) == 0:
        return []
    breaks = np.flatnonzero(np.diff(idx) > 1)
    starts = np.concatenate([[idx[0]], idx[breaks + 1]])
    ends = np.concatenate([idx[breaks], [idx[-1]]]) + 1
    return [[int(a), int(b)] for a, b in zip(starts, ends)]


def main():
    verts, faces, texcoords, face_uvs = read_obj(SOURCE / "generic_neutral_mesh.obj.xz")
    skin = verts[:N_SKIN] * 10.0
    kept_uvs = [u for f, u in zip(faces, face_uvs) if max(f) < N_SKIN]
    kept = [f for f in faces if max(f) < N_SKIN]
    # ICT's UV layout, renumbered to the texture coordinates the skin's faces use.
    used_uv = sorted({i for u in kept_uvs for i in u})
    uv_id = {old: new for new, old in enumerate(used_uv)}
    used = np.zeros(N_SKIN, bool)
    for f in kept:
        used[f] = True
    assert used.all(), "every skin vertex belongs to a skin face"
    ids = json.loads((SOURCE / "vertex_indices.json").read_text())["idx_to_landmark_verts"]
    tris = triangulate(kept, skin)
    anatomy = Anatomy(skin, np.asarray(tris, np.int32), ids, N_FACE)
    mirror = anatomy.mirror_map()
    assert np.array_equal(mirror[mirror], np.arange(N_SKIN)), "the mirror map is an involution"
    extra = anatomy.feature_points()
    landmarks = [
        {"name": "ibug68_%02d" % k, "vertex": int(v), "anatomy": IBUG68_ANATOMY[k]}
        for k, v in enumerate(ids)
    ]
    landmarks += [{"name": name, "vertex": v, "anatomy": what} for name, v, what in extra]
    names = [lm["name"] for lm in landmarks]
    assert len(names) == len(set(names)) == 128, len(names)
    vertex_of = [lm["vertex"] for lm in landmarks]
    assert len(set(vertex_of)) == len(vertex_of), "two landmarks on one vertex"
    regions = anatomy.regions(mirror)

    OUT.mkdir(parents=True, exist_ok=True)
    lines = [
        "# Mimic template: ICT-FaceKit skin (vertices 0-11247 in ICT order), mm, +Y up, face +Z",
        "# Derived from ICT-FaceKit, Copyright (c) 2020 USC Institute for Creative Technologies, "
        "MIT",
    ]
    lines += ["v %.5f %.5f %.5f" % tuple(p) for p in skin]
    lines += ["vt %.6f %.6f" % tuple(texcoords[i]) for i in used_uv]
    lines += [
        "f " + " ".join(f"{i + 1}/{uv_id[j] + 1}" for i, j in zip(f, u))
        for f, u in zip(kept, kept_uvs)
    ]
    (OUT / "head.obj").write_text("\n".join(lines) + "\n")
    doc = {
        "format": "mimic-template",
        "version": 1,
        "name": "ict_skin",
        "description": "The ICT-FaceKit generic neutral head, skin only: face, head and neck.",
        "units": "mm",
        "up": "+Y",
        "front": "+Z",
        "mesh": "head.obj",
        "model": "model.npz",  # written by build_model.py
        "landmarks": landmarks,
        "landmark_sets": {
            "ibug68": ["ibug68_%02d" % k for k in range(68)],
            "registration13": REGISTRATION13,
            "full128": names,
        },
        "regions": {
            name: {"ranges": ranges(mask), "description": what}
            for name, (mask, what) in regions.items()
        },
        "mirror": mirror.tolist(),
        "attribution": "ICT-FaceKit, Copyright (c) 2020 USC Institute for Creative Technologies, "
        "MIT licence (LICENSE.txt)",
    }
    (OUT / "template.json").write_text(json.dumps(doc, indent=1) + "\n")
    shutil.copyfile(SOURCE / "LICENSE.txt", OUT / "LICENSE.txt")
    print(
        f"{OUT}: {len(skin)} vertices, {len(kept)} faces, {len(landmarks)} landmarks, "
        f"{len(regions)} regions: "
        + ", ".join(f"{k} {int(m.sum())}" for k, (m, _) in regions.items())
    )


if __name__ == "__main__":
    main()
