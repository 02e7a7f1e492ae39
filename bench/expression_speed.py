"""Speed of expressions at the thesis's scale: heads of the shipped people fitted at subdivision
level 2 (178,726 vertices), their motion vectors, and cloning by each method, beside Blender's
own peers (bench/blender_expressions.py: writing a shape key, the Smooth and Surface Deform
modifiers) measured in the same run. Prints JSON for bench/run."""

import json
import os
import tempfile
import time

import numpy as np
from common import BUILD, ROOT, median_ms

from mimic.operators import (
    Cloner,
    FitOptions,
    Mesh,
    fit,
    load_template,
    motion_vectors,
    read_landmarks,
    read_mesh,
    write_mesh,
)
from mimic.operators.background import run_blender

SCANS = ROOT / "data" / "scans"
LEVEL = 2


def _fit(name, neutral=None):
    return fit(
        read_mesh(SCANS / f"{name}.ply.xz"),
        read_landmarks(SCANS / f"{name}_landmarks.json"),
        load_template(),
        FitOptions(subdivisions=LEVEL, neutral=neutral),
    ).vertices_in("scan")


def main():
    t = load_template()
    s1 = _fit("S1_neutral")
    s1_smile = _fit("S1_big_smile", s1)
    s2 = _fit("S2_neutral")
    s3 = _fit("S3_neutral")
    out = {"vertices": len(s1)}
    out["motion_vectors_ms"] = median_ms(lambda: motion_vectors(s1, s1_smile, t), 9, 1)[0]
    # The default's set-up per target: a new target's system factorised. The first target also
    # builds what the template shares at this level (its topology, the falloff band).
    t0 = time.perf_counter()
    Cloner(s2, t).prepare()
    out["transfer_first_setup_ms"] = (time.perf_counter() - t0) * 1e3
    out["transfer_setup_ms"] = median_ms(lambda: Cloner(s3, t).prepare(), 5, 1)[0]
    cloner = Cloner(s2, t)
    cloner.prepare()
    for method in ("transfer", "thesis", "offsets"):
        # From the fitted heads (the expression stabilised again for each clone), and from its
        # motion vectors (taken once per expression, reused for every target).
        out[f"{method}_ms"] = median_ms(lambda: cloner.clone(s1, s1_smile, method=method), 9, 1)[0]
        mv = motion_vectors(s1, s1_smile, t, confine=method != "thesis").vectors
        out[f"{method}_from_motion_ms"] = median_ms(
            lambda: cloner.clone_motion(s1, mv, method=method), 9, 1
        )[0]
    with tempfile.TemporaryDirectory() as tmp:
        faces = np.asarray(t.at(LEVEL).subdivision.refined_faces)
        paths = {}
        for name, v in (
            ("target", s2),
            ("clone", cloner.clone(s1, s1_smile)),
            ("source", s1),
            ("source_smile", s1_smile),
        ):
            paths[name] = os.path.join(tmp, f"{name}.ply")
            write_mesh(paths[name], Mesh(v, faces))
        peer = os.path.join(tmp, "peer.json")
        run_blender(
            "--python",
            ROOT / "bench" / "blender_expressions.py",
            "--",
            peer,
            BUILD,
            paths["target"],
            paths["clone"],
            paths["source"],
            paths["source_smile"],
        )
        out["blender"] = json.load(open(peer))
    print(json.dumps(out))


if __name__ == "__main__":
    main()
