"""Peer for the projection stage: Blender's Shrinkwrap modifier moving the same vertices onto the
same scan, from a cold start (a fresh copy of the scan each run, so its BVH is built inside the
timing). Modes NEAREST_SURFACEPOINT and PROJECT (along normals, both directions).

    blender -b --factory-startup --python bench/blender_shrinkwrap.py -- SCAN.ply HEAD.ply OUT.json BUILD
"""
import json
import statistics
import sys
import time

import bpy
import numpy as np

scan_path, head_path, out, build = sys.argv[sys.argv.index("--") + 1:][:4]
sys.path.insert(0, build)
from mimic.operators import read_mesh  # noqa: E402


def mesh_object(name, mesh):
    me = bpy.data.meshes.new(name)
    me.vertices.add(mesh.num_vertices)
    me.vertices.foreach_set("co", mesh.vertices.astype(np.float32).ravel())
    f = mesh.faces
    me.loops.add(f.size)
    me.loops.foreach_set("vertex_index", f.ravel())
    me.polygons.add(len(f))
    me.polygons.foreach_set("loop_start", np.arange(0, f.size, 3, dtype=np.int32))
    me.polygons.foreach_set("loop_total", np.full(len(f), 3, np.int32))
    me.update(calc_edges=True)
    ob = bpy.data.objects.new(name, me)
    bpy.context.scene.collection.objects.link(ob)
    return ob


bpy.ops.wm.read_homefile(use_empty=True)
scan_mesh, head_mesh = read_mesh(scan_path), read_mesh(head_path)
head = mesh_object("head", head_mesh)
rows = {}
for mode in ("NEAREST_SURFACEPOINT", "PROJECT"):
    times = []
    for run in range(5):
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
