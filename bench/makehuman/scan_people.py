"""(Blender) MakeHuman people, scanned by the team's simulator's scanner: people of another
family than the ICT model's, on MakeHuman's topology.

    blender -b --factory-startup --python bench/makehuman/scan_people.py -- RECIPE OUT_DIR

Each person is MakeHuman's base head (makehuman_head.npz) with its identity targets at random
weights (bipolar pairs from a normal of the recipe's sigma, clipped to [-1, 1], and one of the
head shapes up to 0.6); each expression adds MakeHuman's expression units at the recipe's
weights. Every scan gets the pose the recipe gives, the scanner of the recipe (the simulator's
`scan`: rays from a cylinder, drop-outs, noise, the skin's colour belonging to the base head's
surface, so that it slides with the skin), and landmarks: the 68 fixed MakeHuman vertices of
landmarks.json, with picking noise, snapped to the scan. Written per scan:

    OUT/<person>_<expression>.ply               the scan (mm, +Y up)
    OUT/<person>_<expression>_landmarks.json    its landmarks
    OUT/<person>_<expression>_truth.npz         vertices: the MakeHuman head as scanned (N,3),
                                                faces (F,3), scan_from_model (4,4)
"""

import importlib.util
import json
import os
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
SHARED = Path(os.environ.get("MIMIC_SHARED_DATA", HERE.parents[2] / "shared" / "data"))
SIMULATOR = SHARED.parent / "tools" / "simulate_scan.py"


def simulator():
    spec = importlib.util.spec_from_file_location("simulate_scan", SIMULATOR)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def identity(assets, rng, sigma):
    v = assets["vertices"].astype(np.float64).copy()
    for pair in assets["pairs"]:
        _, targets = str(pair).split("=")
        decr, incr = targets.split("|")
        w = float(np.clip(rng.normal(0.0, sigma), -1.0, 1.0))
        v += abs(w) * assets["target:" + (incr if w > 0 else decr)]
    shapes = [str(s) for s in assets["shapes"]]
    v += rng.uniform(0.0, 0.6) * assets["target:" + shapes[rng.integers(len(shapes))]]
    return v


def expression(assets, weights: dict):
    d = np.zeros_like(assets["vertices"], dtype=np.float64)
    units = {str(u).rsplit("/", 1)[1]: str(u) for u in assets["units"]}
    for unit, w in weights.items():
        d += float(w) * assets["target:" + units[unit]]
    return d


def main():
    argv = sys.argv[sys.argv.index("--") + 1 :]
    recipe, out = json.loads(Path(argv[0]).read_text()), Path(argv[1])
    out.mkdir(parents=True, exist_ok=True)
    sim = simulator()
    from mathutils.bvhtree import BVHTree

    assets = np.load(HERE / "makehuman_head.npz")
    landmark_ids = json.loads((HERE / "landmarks.json").read_text())
    faces = assets["faces"].astype(np.int64)
    base = assets["vertices"].astype(np.float64)
    no_eyes = np.zeros(len(faces), bool)  # the base mesh's eyes are holes, not eyeballs
    for person in recipe["people"]:
        rng = np.random.default_rng(person["seed"])
        neutral = identity(assets, rng, person.get("identity_sigma", 0.5))
        for ename, weights in person["expressions"].items():
            v = neutral + expression(assets, weights)
            pose = person["poses"][ename]
            r = sim.rotation(*pose["yaw_pitch_roll_deg"])
            centre = (v.min(axis=0) + v.max(axis=0)) / 2
            t = np.asarray(pose["offset_mm"], np.float64) - r @ centre
            posed = v @ r.T + t
            cfg = dict(recipe["scanner"])
            sv, sf, *colour = sim.scan(posed, faces, no_eyes, cfg, rng, base, person["seed"])
            stem = out / f"{person['name']}_{ename}"
            sim.write_ply(str(stem) + ".ply", sv, sf, "mm, +Y up", colour[0] if colour else None)
            bvh = BVHTree.FromPolygons(sv.tolist(), sf.tolist())
            sigma = recipe.get("landmark_noise_mm", 1.0)
            picks = [
                sim.snap(bvh, posed[i] + rng.normal(0, sigma, 3)) for i in landmark_ids.values()
            ]
            m = np.eye(4)
            m[:3, :3], m[:3, 3] = r, t
            np.savez_compressed(
                str(stem) + "_truth.npz",
                vertices=posed.astype(np.float32),
                faces=faces.astype(np.int32),
                scan_from_model=m,
            )
            doc = {
                "units": "mm",
                "up": "+Y",
                "source": stem.name + ".ply",
                "landmarks": [
                    {"name": n, "position": [round(float(x), 4) for x in p]}
                    for n, p in zip(landmark_ids, picks)
                ],
            }
            (Path(str(stem) + "_landmarks.json")).write_text(json.dumps(doc, indent=1))
            print(f"{stem}: {len(sv)} vertices, {len(sf)} triangles", flush=True)


if __name__ == "__main__":
    main()
