"""blender -b --python tools/demo_scene.py -- SCAN LANDMARKS OUT.blend

Brings the scan into Blender, runs the add-on's "Fit Template to Scan" on it, and saves the
scene: the scan and the fitted head on top of it."""

import os
import sys

import addon_utils
import bpy

scan_path, landmarks_path, out_path = (
    os.path.abspath(p) for p in sys.argv[sys.argv.index("--") + 1 :][:3]
)
if addon_utils.enable("mimic", default_set=True) is None:
    sys.exit("demo: the Mimic add-on did not enable")
import mimic  # noqa: E402  (the add-on, now enabled)
from mimic import blender_mesh  # noqa: E402

bpy.ops.wm.read_homefile(use_empty=True)
mesh = mimic.operators.read_mesh(scan_path)
name = os.path.basename(scan_path).split(".")[0]
scan = blender_mesh.new_mesh_object(name, mesh.vertices, mesh.faces, bpy.context.scene.collection)
scan.scale = (0.05,) * 3  # the scan's units (about 5 cm) shown at Blender's metre scale
bpy.context.view_layer.objects.active = scan
bpy.context.scene.mimic.landmarks_path = landmarks_path
bpy.context.scene.mimic.subdivisions = 1
if bpy.ops.mimic.fit_template() != {"FINISHED"}:
    sys.exit("demo: the fit failed")
bpy.context.preferences.filepaths.save_version = 0  # no .blend1 backup beside it
bpy.ops.wm.save_as_mainfile(filepath=out_path)
print(f"demo: saved {out_path}")
