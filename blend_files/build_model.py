#!/usr/bin/env python3
"""Writes the default template's morphable model, data/templates/ict_skin/model.npz, from the
ICT-FaceKit "Light" face model (MIT licence, USC Institute for Creative Technologies).

    python3 blend_files/build_model.py [path/to/ict_face_model.npz]

(default: the team's shared copy, ../shared/data/ict/ict_face_model.npz). The model is ICT's 100
identity modes (each about +1 sigma) and 57 ARKit-style expression shapes, as offsets from the
neutral, kept for the template's vertices (ICT 0-11247), in millimetres, rounded to 0.01 mm and
stored as int16, (vertex, axis, component): 4.6 MB instead of 22. Measured on 20 random people
(identity ~ N(0, 1), a fifth of the expressions on), the rounding moves a vertex by 0.044 mm
(median) and 0.15 mm at most, below the fits' own error (a median of about 0.2 mm). A quantum of
0.002 mm would take that to 0.009 and 0.035 mm for 6.1 MB.
"""

import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SOURCE = (
    Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT.parent / "shared/data/ict/ict_face_model.npz"
)
OUT = ROOT / "data" / "templates" / "ict_skin"
QUANTUM_MM = 0.01
CM_TO_MM = 10.0

template = json.loads((OUT / "template.json").read_text())
ict = np.load(SOURCE)
n_skin = sum(
    1 for line in (OUT / template["mesh"]).read_text().splitlines() if line.startswith("v ")
)
neutral = ict["neutral"][:n_skin].astype(np.float64) * CM_TO_MM


# (N, 3, K): what Mimic uses, so that loading is one conversion, no transpose.
offsets_cm = np.concatenate([ict["identities"], ict["expressions"]])[:, :n_skin].transpose(1, 2, 0)
offsets = np.round(offsets_cm.astype(np.float64) * CM_TO_MM / QUANTUM_MM)
if np.abs(offsets).max() > np.iinfo(np.int16).max:
    sys.exit("an offset does not fit int16 at 0.01 mm")


np.savez_compressed(
    OUT / "model.npz",
    format=np.array("mimic-morphable-model"),
    version=np.array(1),
    name=np.array("ICT-FaceKit light"),
    quantum_mm=np.array(QUANTUM_MM),
    # A check that the offsets belong to this template's shape: its vertices, to 0.01 mm.
    neutral=np.round(neutral / QUANTUM_MM).astype(np.int32),
    offsets=np.ascontiguousarray(offsets.astype(np.int16)),
    names=np.r_[ict["identity_names"], ict["expression_names"]],
    kinds=np.array(
        ["identity"] * len(ict["identities"]) + ["expression"] * len(ict["expressions"])
    ),
)
print(
    f"{OUT / 'model.npz'}: {n_skin} vertices, {len(ict['identities'])} identity modes, "
    f"{len(ict['expressions'])} expressions, {(OUT / 'model.npz').stat().st_size / 1e6:.1f} MB"
)
