"""Peer for Loop subdivision: Blender's Subdivision Surface modifier on the same triangulated
template, levels 1 and 2, timed as a re-evaluation after the base mesh changes.

    blender -b --factory-startup --python bench/blender_subsurf.py -- OUT.json
"""

import json
import os
import sys

import bpy

sys.path.insert(0, sys.argv[sys.argv.index("--") + 2])
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from blender_common import mesh_object, nudged, time_reevaluation  # noqa: E402

from mimic.operators import Mesh, load_template  # noqa: E402

out = sys.argv[sys.argv.index("--") + 1]
t = load_template()
bpy.ops.wm.read_homefile(use_empty=True)
obj = mesh_object("template", Mesh(t.vertices, t.faces))
mod = obj.modifiers.new("subsurf", "SUBSURF")
shapes = nudged(t.vertices, 17)  # a changed shape forces the modifier to run again
rows = []
for level in (1, 2):
    mod.levels = level
    rows.append((level, *time_reevaluation(obj, obj, shapes, 17)))
json.dump(rows, open(out, "w"))
