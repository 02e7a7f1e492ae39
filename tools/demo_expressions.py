"""blender -b --python tools/demo_expressions.py -- HEADS_DIR OUT.blend

Imports the fitted heads of the shipped people (HEADS_DIR/<person>_<expression>.ply, from
`mimic fit`), adds each person's smiles to their neutral as shape keys, exchanges every smile
between every two people, animates the first person's big smile, and saves the scene."""

import os
import sys

import addon_utils
import bpy

heads_dir, out_path = (os.path.abspath(p) for p in sys.argv[sys.argv.index("--") + 1 :][:2])
if addon_utils.enable("mimic", default_set=True) is None:
    sys.exit("demo: the Mimic add-on did not enable")
bpy.ops.wm.read_homefile(use_empty=True)
files = sorted(f for f in os.listdir(heads_dir) if f.endswith(".ply"))
if bpy.ops.mimic.import_head(directory=heads_dir, files=[{"name": f} for f in files]) != {
    "FINISHED"
}:
    sys.exit("demo: importing the heads failed")
from mimic.blender_mesh import select_only  # noqa: E402 (the add-on, enabled above)

objects = {o.name: o for o in bpy.data.objects}
people = sorted({n.split("_")[0] for n in objects})


for k, p in enumerate(people):
    neutral = objects[f"{p}_neutral"]
    neutral.location.x = 0.3 * (k - (len(people) - 1) / 2) * 1000  # side by side (mm)
    for name, obj in objects.items():
        if name.startswith(p + "_") and obj is not neutral:
            select_only(bpy.context, neutral, obj)
            if bpy.ops.mimic.add_expression_key() != {"FINISHED"}:
                sys.exit(f"demo: adding {name} failed")
            obj.hide_set(True)
            obj.hide_render = True
select_only(bpy.context, *(objects[f"{p}_neutral"] for p in people))
if bpy.ops.mimic.exchange_expressions() != {"FINISHED"}:
    sys.exit("demo: exchanging the expressions failed")
# The first person smiles and stops, twice a second.
key = objects[f"{people[0]}_neutral"].data.shape_keys.key_blocks["big_smile"]
for frame, value in ((1, 0.0), (12, 1.0), (24, 0.0)):
    key.value = value
    key.keyframe_insert("value", frame=frame)
bpy.context.scene.frame_end = 24
bpy.context.preferences.filepaths.save_version = 0  # no .blend1 backup beside it
bpy.ops.wm.save_as_mainfile(filepath=out_path)
keys = {p: len(objects[f"{p}_neutral"].data.shape_keys.key_blocks) - 1 for p in people}
print(f"demo: saved {out_path}: shape keys per neutral {keys}")
