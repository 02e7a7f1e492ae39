"""Rebuilds blend_files/generic_head.blend from the default template (data/templates/ict_skin):
the head as a mesh (Blender's Z-up, the template's quads kept), its regions as vertex groups and
its landmarks as empties parented to it.

    blender -b --factory-startup --python blend_files/build_generic_head.py -- \
        [TEMPLATE] [OUT.blend]
"""

import json
import os
import sys
from pathlib import Path

import bpy
import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, os.environ.get("MIMIC_BUILD_DIR", str(HERE.parent / "build")))
from mimic.operators import load_template  # noqa: E402
from mimic.operators.mesh_io import _COMPRESSION  # noqa: E402

args = sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else []
template_path = Path(args[0]) if args else HERE.parent / "data" / "templates" / "ict_skin"
out = Path(args[1]) if len(args) > 1 else HERE / "generic_head.blend"
Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def obj_polygons(path: Path):
    """The polygons of an OBJ, as written (quads stay quads)."""
    data = path.read_bytes()
    if path.suffix in _COMPRESSION:
        data = _COMPRESSION[path.suffix](data)
    polys = []
    for line in data.decode().splitlines():
        if line.startswith("f "):
            polys.append([int(t.split("/")[0]) - 1 for t in line.split()[1:]])
    return polys


def main():
    t = load_template(template_path)
    doc = json.loads(t.path.read_text())
    mesh_file = t.path.parent / doc["mesh"]
    polys = obj_polygons(mesh_file) if ".obj" in mesh_file.suffixes else t.faces.tolist()
    bpy.ops.wm.read_homefile(use_empty=True)
    scale = 0.001  # template millimetres shown at Blender's metre scale
    v = t.vertices @ Y_UP_TO_Z_UP.T
    me = bpy.data.meshes.new(f"Generic head ({t.name})")
    me.from_pydata((v * scale).tolist(), [], polys)
    me.validate()
    head = bpy.data.objects.new(me.name, me)
    bpy.context.scene.collection.objects.link(head)
    head["mimic_template"] = t.name
    for name in sorted(t.regions):
        group = head.vertex_groups.new(name=name)
        group.add(np.flatnonzero(t.regions[name]).tolist(), 1.0, "REPLACE")
    positions = t.landmark_positions() @ Y_UP_TO_Z_UP.T * scale
    for name, p in zip(t.landmark_names, positions):
        e = bpy.data.objects.new(f"{t.name}:{name}", None)
        e.empty_display_type = "SPHERE"
        e.empty_display_size = 0.0015
        e.parent = head
        e.location = p
        e["mimic_landmark"] = name
        e["mimic_anatomy"] = t.landmark_info.get(name, {}).get("anatomy", "")
        bpy.context.scene.collection.objects.link(e)
    bpy.context.preferences.filepaths.save_version = 0  # no .blend1 backup beside it
    bpy.ops.wm.save_as_mainfile(filepath=str(out.resolve()), compress=True)
    print(
        f"{out}: {len(v)} vertices, {len(polys)} faces, {len(t.regions)} vertex groups, "
        f"{len(t.landmark_names)} landmarks"
    )


main()
