"""Blender's side of the expressions benchmark, on heads at subdivision level 2:
- writing one shape key: shape_key_add plus a float32 foreach_set, and the add-on's KeyWriter
  (which also records the key and checks it);
- peers: the Smooth modifier (factor 0.5, one pass, as the thesis's eq. 3.12) and the Surface
  Deform modifier (bind once, then follow a deforming source), re-evaluated after a change.

    blender -b --factory-startup --python bench/blender_expressions.py -- OUT.json BUILD \\
        TARGET.ply CLONE.ply SOURCE.ply SOURCE_SMILE.ply
"""

import json
import os
import statistics
import sys
import time

import bpy
import numpy as np

args = sys.argv[sys.argv.index("--") + 1 :]
out_path, build = args[0], args[1]
sys.path.insert(0, build)
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from blender_common import mesh_object, nudged, time_reevaluation  # noqa: E402

from mimic import shape_keys  # noqa: E402
from mimic.operators import read_mesh  # noqa: E402

target, clone, source, smile = (read_mesh(p) for p in args[2:6])
bpy.ops.wm.read_homefile(use_empty=True)


def median(times, skip=2):
    return statistics.median(times[skip:]), len(times) - skip


result = {"vertices": len(target.vertices)}
head = mesh_object("target", target)
head.shape_key_add(name="Basis", from_mix=False)
co = np.ascontiguousarray(clone.vertices, np.float32).ravel()
times = []
for k in range(17):
    t0 = time.perf_counter()
    block = head.shape_key_add(name=f"key {k}", from_mix=False)
    block.data.foreach_set("co", co)
    times.append((time.perf_counter() - t0) * 1e3)
    head.shape_key_remove(block)
result["shape_key_raw_ms"] = median(times)
times = []
for k in range(17):
    writer = shape_keys.KeyWriter()
    t0 = time.perf_counter()
    writer.add(head, f"mimic {k}", clone.vertices, {"kind": "clone"})
    writer.commit()
    times.append((time.perf_counter() - t0) * 1e3)
    head.shape_key_remove(head.data.shape_keys.key_blocks[f"mimic {k}"])
result["shape_key_writer_ms"] = median(times)
head.shape_key_clear()

# Smooth modifier: one pass of factor 0.5, re-evaluated after the shape changes.
smooth = mesh_object("smooth", target)
mod = smooth.modifiers.new("smooth", "SMOOTH")
mod.factor, mod.iterations = 0.5, 1
result["smooth_modifier_ms"] = time_reevaluation(smooth, smooth, nudged(target.vertices, 17), 17)[
    :2
]

# Surface Deform: the target bound to the source neutral, then following the source's smile.
src = mesh_object("source", source)
follower = mesh_object("follower", target)
sd = follower.modifiers.new("sd", "SURFACE_DEFORM")
sd.target = src
bpy.context.view_layer.objects.active = follower
t0 = time.perf_counter()
with bpy.context.temp_override(object=follower, active_object=follower):
    bpy.ops.object.surfacedeform_bind(modifier="sd")
dg = bpy.context.evaluated_depsgraph_get()
dg.update()
result["surface_deform_bind_ms"] = (time.perf_counter() - t0) * 1e3
shapes = [
    np.ascontiguousarray(source.vertices, np.float32).ravel(),
    np.ascontiguousarray(smile.vertices, np.float32).ravel(),
]
result["surface_deform_ms"] = time_reevaluation(src, follower, shapes, 13)[:2]
result["blender"] = bpy.app.version_string
json.dump(result, open(out_path, "w"))
