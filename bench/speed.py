"""Speed of the whole fit at the thesis's scale, and of its projection stage beside Blender's
Shrinkwrap. Prints JSON for bench/run.

The scan is S1dense_neutral (about 410k vertices, 810k triangles) from the team's shared data; the
template is refined twice (178,726 vertices)."""

import gzip
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
from common import BUILD, ROOT, SHARED, median_ms

from mimic import _core
from mimic.operators import (
    FitOptions,
    Mesh,
    fit,
    load_template,
    read_landmarks,
    read_mesh,
    write_mesh,
)
from mimic.operators.background import run_blender

SCAN = SHARED / "scans" / "S1dense_neutral.ply"
RUNS = 15  # of each projection, ours
LANDMARKS = SHARED / "scans" / "S1dense_neutral_landmarks.json"


def whole_process(tmp, report: bool, runs=5):
    walls, stages = [], []
    for _ in range(runs):
        cmd = [
            sys.executable,
            str(ROOT / "mimic"),
            "fit",
            str(SCAN),
            "-l",
            str(LANDMARKS),
            "-s",
            "2",
            "-o",
            os.path.join(tmp, "fit.ply"),
            "-q",
        ]
        if report:
            cmd += ["-r", os.path.join(tmp, "r.json")]
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        walls.append((time.perf_counter() - t0) * 1e3)
        if report:
            stages.append(json.load(open(os.path.join(tmp, "r.json")))["timings_ms"])
    return statistics.median(walls), runs, stages


def search_peers(tmp, scan, head, runs=RUNS):
    """The core's own closest-point BVH and boundary finder beside Embree's point query and a
    plain sort of the edges, on the scan and the refined head's vertices (bench/native)."""
    files = [os.path.join(tmp, n) for n in ("v.f64", "f.i32", "q.f64")]
    np.ascontiguousarray(scan.vertices, np.float64).tofile(files[0])
    np.ascontiguousarray(scan.faces, np.int32).tofile(files[1])
    np.ascontiguousarray(head, np.float64).tofile(files[2])
    exe = BUILD / "bench" / "native" / "mimic_bench_peers"
    return json.loads(subprocess.check_output([str(exe), *files, str(runs)]))


def file_formats(tmp, head, runs=5):
    """Reading the scan through plyfile (mapped from the file, and from a temporary copy of a
    compressed one), and writing a refined head: Mimic's one-buffer writer beside plyfile's."""
    from mimic.operators.mesh_io import _plyfile

    plyfile = _plyfile()
    packed = os.path.join(tmp, "scan.ply.gz")
    with open(packed, "wb") as f:
        f.write(gzip.compress(SCAN.read_bytes(), compresslevel=1))
    out = {
        "read_ms": median_ms(lambda: read_mesh(SCAN), runs, 1)[0],
        "read_gz_ms": median_ms(lambda: read_mesh(packed), runs, 1)[0],
        "gunzip_ms": median_ms(lambda: gzip.decompress(open(packed, "rb").read()), runs, 1)[0],
        "write_ms": median_ms(lambda: write_mesh(os.path.join(tmp, "h.ply"), head), runs, 1)[0],
        "runs": runs,
    }
    vert = np.zeros(head.num_vertices, [("x", "<f8"), ("y", "<f8"), ("z", "<f8")])
    vert["x"], vert["y"], vert["z"] = head.vertices.T
    face = np.zeros(head.num_faces, [("vertex_indices", "<i4", (3,))])
    face["vertex_indices"] = head.faces

    def peer():
        elements = [
            plyfile.PlyElement.describe(vert, "vertex"),
            plyfile.PlyElement.describe(face, "face", len_types={"vertex_indices": "u1"}),
        ]
        plyfile.PlyData(elements).write(os.path.join(tmp, "p.ply"))

    out["plyfile_write_ms"] = median_ms(peer, runs, 1)[0]
    return out


def colour_tracking(runs=3):
    """An expression fitted from its person's fitted neutral at level 0, without colour and with
    the skin followed by it (the neutral's scan given): the shipped O1's big smile."""
    people = ROOT / "data" / "people"
    t = load_template()
    scans = {
        e: (read_mesh(people / f"O1_{e}.ply.xz"), read_landmarks(people / f"O1_{e}_landmarks.json"))
        for e in ("neutral", "big_smile")
    }
    neutral = fit(*scans["neutral"], t, FitOptions()).vertices_in("scan")
    out = {"runs": runs}
    for label, neutral_scan in (("plain", None), ("colour", scans["neutral"][0])):
        options = FitOptions(neutral=neutral, neutral_scan=neutral_scan)
        walls, tracking = [], []
        for _ in range(runs):
            t0 = time.perf_counter()
            r = fit(*scans["big_smile"], t, options)
            walls.append((time.perf_counter() - t0) * 1e3)
            tracking.append(r.timings_ms.get("track_skin", 0.0))
        out[f"{label}_ms"] = statistics.median(walls)
        out[f"{label}_track_skin_ms"] = statistics.median(tracking)
    return out


def main():
    if not SCAN.is_file():
        print(json.dumps({"skipped": f"{SCAN} not found (the team's shared data)"}))
        return
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        out["process_ms"], out["process_runs"], _ = whole_process(tmp, report=False)
        out["process_report_ms"], _, stages = whole_process(tmp, report=True)
        keys = stages[0].keys()
        out["stages_ms"] = {k: statistics.median(s[k] for s in stages) for k in keys}
        # The projection stage on its own, and Blender's Shrinkwrap on the same vertices: the
        # refined head as it comes to that stage (fitted at level 0, subdivided, not yet snapped).
        scan = read_mesh(SCAN)
        t = load_template()
        options = FitOptions(subdivisions=2, snap=False)
        unsnapped = fit(scan, read_landmarks(LANDMARKS), t, options)
        head = unsnapped.vertices_in("scan")
        faces = np.asarray(t.at(2).subdivision.refined_faces)
        topo = t.at(2).topology
        normals = np.asarray(_core.vertex_normals(head, faces))
        rejection = _core.NonrigidIcpOptions().rejection  # what a fit's snap refuses

        everyone = np.ones(len(head), bool)

        def nearest(bridging_passes=0):
            # What Shrinkwrap does, and the match checks: build, closest points, rejection, and
            # each matched vertex moved onto the scan. The snap stage of a fit then bridges the
            # holes (30 passes), which Shrinkwrap does not do: timed on its own row.
            bvh = _core.TriangleBvh(scan.vertices, scan.faces)
            bvh.prepare(closest_points=True)
            _core.snap_to_surface(head, topo, bvh, 1.0, rejection, everyone, bridging_passes)

        def along_normals():
            bvh = _core.TriangleBvh(scan.vertices, scan.faces)
            bvh.prepare(closest_points=False, rays=True)
            _core.normal_projection(bvh, head, normals, 10.0)

        # Enough runs that a second of the machine's noise does not move the median (with a
        # third as many it did).
        out["ours_nearest_ms"], out["ours_runs"] = median_ms(nearest, RUNS, 1)
        out["ours_snap_ms"] = median_ms(lambda: nearest(30), RUNS, 1)[0]
        out["ours_project_ms"] = median_ms(along_normals, RUNS, 1)[0]
        write_mesh(os.path.join(tmp, "head.ply"), Mesh(head, faces))
        peer = os.path.join(tmp, "peer.json")
        run_blender(
            "--python",
            ROOT / "bench" / "blender_shrinkwrap.py",
            "--",
            SCAN,
            os.path.join(tmp, "head.ply"),
            peer,
            BUILD,
        )
        out["shrinkwrap"] = json.load(open(peer))
        out["peers"] = search_peers(tmp, scan, head)
        out["io"] = file_formats(tmp, Mesh(head, faces))
        out["vertices"] = len(head)
        out["closest_point_lanes"] = _core.closest_point_lanes()
        out["scan_vertices"], out["scan_triangles"] = scan.num_vertices, scan.num_faces
    out["colour"] = colour_tracking()
    print(json.dumps(out))


if __name__ == "__main__":
    main()
