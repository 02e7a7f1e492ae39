"""Peer for the projection stage: Blender's Shrinkwrap modifier moving the same vertices onto the
same scan, from a cold start (a fresh copy of the scan each run, so its BVH is built inside the
timing). Modes NEAREST_SURFACEPOINT and PROJECT (along normals, both directions).

    blender -b --factory-startup --python bench/blender_shrinkwrap.py -- \
        SCAN.ply HEAD.ply OUT.json BUILD
"""

import json
import os
import statistics
import sys
import time

import bpy

scan_path, head_path, out, build = sys.argv[sys.argv.index("--") + 1 :][:4]
sys.path.insert(0, build)
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from blender_common import mesh_object  # noqa: E402

from mimic.operators import read_mesh  # noqa: E402

bpy.ops.wm.read_homefile(use_empty=True)
scan_mesh, head_mesh = read_mesh(scan_path), read_mesh(head_path)
head = mesh_object("head", head_mesh)
rows = {}
for mode in ("NEAREST_SURFACEPOINT", "PROJECT"):
    times = []
    for run in range(9):
        target = mesh_object(f"scan{mode}{run}", scan_mesh)  # cold: a new target, no BVH yet
        mod = head.modifiers.new("wrap", "SHRINKWRAP")
        mod.target = target
        mod.wrap_method = mode
        if mode == "PROJECT":
            mod.use_project_z = False
            mod.use_negative_direction = True
            mod.use_positive_direction = True
        dg = bpy.context.evaluated_depsgraph_get()
        dg.update()  # the target itself evaluated outside the timing
        t0 = time.perf_counter()
        head.data.update()
        dg.update()
        n = len(head.evaluated_get(dg).data.vertices)
        times.append((time.perf_counter() - t0) * 1e3)
        head.modifiers.remove(mod)
        me = target.data
        bpy.data.objects.remove(target)
        bpy.data.meshes.remove(me)
    rows[mode] = {"median_ms": statistics.median(times), "runs": len(times), "vertices": n}
json.dump(rows, open(out, "w"))
