"""Peer for Loop subdivision: Blender's Subdivision Surface modifier on the same triangulated
template, levels 1 and 2, timed as a re-evaluation after the base mesh changes.

    blender -b --factory-startup --python bench/blender_subsurf.py -- OUT.json
"""
import json
import statistics
import sys
import time

import bpy
import numpy as np

sys.path.insert(0, sys.argv[sys.argv.index("--") + 2])
from mimic.operators import load_template  # noqa: E402

out = sys.argv[sys.argv.index("--") + 1]
t = load_template()
bpy.ops.wm.read_homefile(use_empty=True)
me = bpy.data.meshes.new("template")
me.from_pydata(t.vertices.tolist(), [], t.faces.tolist())
obj = bpy.data.objects.new("template", me)
bpy.context.scene.collection.objects.link(obj)
mod = obj.modifiers.new("subsurf", "SUBSURF")
co = np.empty(len(me.vertices) * 3, np.float32)
me.vertices.foreach_get("co", co)
rows = []
for level in (1, 2):
    mod.levels = level
    dg = bpy.context.evaluated_depsgraph_get()
    times = []
    for k in range(17):
        co[0] += 1e-3  # a changed shape forces the modifier to run again
        me.vertices.foreach_set("co", co)
        me.update()
        t0 = time.perf_counter()
        dg.update()
        n = len(obj.evaluated_get(dg).data.vertices)
        times.append((time.perf_counter() - t0) * 1e3)
    rows.append((level, statistics.median(times[2:]), len(times) - 2, n))
json.dump(rows, open(out, "w"))
