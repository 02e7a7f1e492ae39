"""Renders grids of coloured heads with Workbench: one scene, the heads built once, each sheet a
set of vertex colours rendered to its own PNG (titles, legends and captions are drawn around it
by operators/analysis_sheets.py, which runs this in a background Blender; it is a script, not a
module of the add-on):

    blender -b --factory-startup --python mimic/render_sheets.py -- SPEC.json

SPEC.json: {"meshes": [{"vertices": "v.npy", "faces": "f.npy"}, ...] (template axes, mm),
            "panels": [{"mesh": 0, "view": "front" | "left" | "right", "row": 0, "col": 0}, ...],
            "sheets": [{"out": "a.png", "colours": ["c0.npy", ...] (one (N,3) per panel)}, ...],
            "cell_width": pixels per column}
"""

import json
import math
import os
import sys

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from blender_scene import front_camera, mesh_object, workbench_scene  # noqa: E402

#: The camera looks along +Y at the image plane (x, z); a view turns the head about its up axis
#: so that the camera sees the person's front, left or right side.
YAW = {"front": 0.0, "left": -90.0, "right": 90.0}


def to_blender(p, yaw_deg):
    """Template axes (+Y up, face toward +Z) to Blender's (+Z up, face toward -Y), turned."""
    p = np.asarray(p, np.float64).reshape(-1, 3)
    v = np.stack([p[:, 0], -p[:, 2], p[:, 1]], axis=1)
    a = math.radians(yaw_deg)
    r = np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    return v @ r.T


def set_colours(ob, rgb):
    rgba = np.hstack([np.asarray(rgb, np.float32), np.ones((len(rgb), 1), np.float32)])
    ob.data.color_attributes["c"].data.foreach_set("color", rgba.ravel())
    ob.data.update()


def main():
    spec = json.load(open(sys.argv[sys.argv.index("--") + 1]))
    scene = workbench_scene((1.0, 1.0, 1.0))
    meshes = [(np.load(m["vertices"]), np.load(m["faces"])) for m in spec["meshes"]]
    panels = spec["panels"]
    rows = 1 + max(p["row"] for p in panels)
    cols = 1 + max(p["col"] for p in panels)
    first = to_blender(meshes[0][0], 0.0)
    size = first.max(axis=0) - first.min(axis=0)
    cell_w, cell_h = max(size[0], size[1]) * 1.08, size[2] * 1.08
    objects = []
    for k, p in enumerate(panels):
        v, f = meshes[p["mesh"]]
        w = to_blender(v, YAW[p["view"]])
        w -= (w.min(axis=0) + w.max(axis=0)) / 2
        at = np.array(
            [(p["col"] - (cols - 1) / 2) * cell_w, 0.0, -(p["row"] - (rows - 1) / 2) * cell_h]
        )
        objects.append(mesh_object(f"panel{k}", w + at, f))
    need_w, need_h = cols * cell_w, rows * cell_h
    # The image has the grid's own proportions, so that cell (row, col) is exactly the image's
    # (row, col) tile and labels can be placed around it.
    width_px = spec.get("cell_width", 260)
    scene.render.resolution_x = int(width_px * cols)
    scene.render.resolution_y = int(round(width_px * cols * need_h / need_w))
    # The orthographic scale spans the longer side of the image.
    front_camera(scene, max(need_w, need_h), max(size))
    scene.render.image_settings.color_mode = "RGB"
    for sheet in spec["sheets"]:
        for ob, path in zip(objects, sheet["colours"]):
            set_colours(ob, np.load(path))
        scene.render.filepath = os.path.abspath(sheet["out"])
        bpy.ops.render.render(write_still=True)
        print("rendered", sheet["out"])


main()
