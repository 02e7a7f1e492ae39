"""Renders meshes side by side with Workbench, for the docs and for looking at results.

    blender -b --factory-startup --python tools/render_views.py -- OUT.png SPEC.json

SPEC.json: {"panels": [{"mesh": "a.ply", "title": "scan", "colours": "c.npy" ((N,4) RGBA, or
            "colour": [r, g, b, a]), "points": [[x, y, z], ...], "labels": ["..."]}, ...],
            "view": "front" | "side" | "three_quarter", "views": [per panel, optional],
            "width": 1600, "height": 900, "caption": "text under the panels" (optional),
            "rows": [[0, 1], [2, 3]] (optional grid of panel indices; default one row)}
Meshes are in template axes (+Y up, face toward +Z). Panels share one scale, set by the first.
"""

import json
import math
import os
import sys

import bpy
import numpy as np
from mathutils import Matrix, Vector

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.environ.get("MIMIC_BUILD_DIR", os.path.join(HERE, "..", "build")))
from mimic.blender_scene import front_camera, mesh_object, workbench_scene  # noqa: E402
from mimic.operators import read_mesh  # noqa: E402

YAW = {"front": 0.0, "three_quarter": -35.0, "side": -90.0}


def to_blender(p):
    p = np.asarray(p, np.float64).reshape(-1, 3)
    return np.stack([p[:, 0], -p[:, 2], p[:, 1]], axis=1)


def text_object(body, size, location, colour=(0.1, 0.1, 0.1, 1.0), align="CENTER"):
    curve = bpy.data.curves.new("t", "FONT")
    curve.body = body
    curve.size = size
    curve.align_x = align
    ob = bpy.data.objects.new("t", curve)
    ob.location = location
    ob.rotation_euler = (math.radians(90), 0, 0)
    ob.color = colour
    bpy.context.scene.collection.objects.link(ob)
    return ob


def main():
    out, spec_path = sys.argv[sys.argv.index("--") + 1 :][:2]
    spec = json.load(open(spec_path))
    scene = workbench_scene((0.82, 0.83, 0.85))
    shading = scene.display.shading
    scene.render.resolution_x = spec.get("width", 1600)
    scene.render.resolution_y = spec.get("height", 900)
    panels = spec["panels"]
    rows = spec.get("rows", [list(range(len(panels)))])
    views = spec.get("views", [spec.get("view", "front")] * len(panels))
    yaws = [np.array(Matrix.Rotation(math.radians(YAW[v]), 3, "Z")) for v in views]
    meshes = [read_mesh(p["mesh"]) for p in panels]
    first = to_blender(meshes[0].vertices) @ yaws[0].T
    lo, hi = first.min(axis=0), first.max(axis=0)
    size = hi - lo
    centre = (lo + hi) / 2
    cell_w, cell_h = size[0] * 1.15, size[2] * 1.25
    ncols = max(len(r) for r in rows)
    points_2d = []  # (panel, index, world position): written beside the image for labelling
    for r, row in enumerate(rows):
        for c, k in enumerate(row):
            panel, mesh, yaw = panels[k], meshes[k], yaws[k]
            v = to_blender(mesh.vertices) @ yaw.T
            at = np.array(
                [(c - (ncols - 1) / 2) * cell_w, 0.0, -(r - (len(rows) - 1) / 2) * cell_h]
            )
            v = v - centre + at
            rgba = (
                np.load(panel["colours"])
                if panel.get("colours")
                else np.tile(panel.get("colour", [0.8, 0.76, 0.72, 1.0]), (len(v), 1))
            )
            mesh_object(panel.get("title", "m"), v, mesh.faces, rgba)
            radius = panel.get("point_radius", 0.006) * size[2]
            for i, p in enumerate(panel.get("points", [])):
                q = to_blender(p) @ yaw.T - centre + at
                bpy.ops.mesh.primitive_uv_sphere_add(
                    radius=radius, location=Vector(q[0]) - Vector((0, 2 * radius, 0))
                )
                bpy.context.active_object.color = (0.85, 0.1, 0.1, 1.0)
                points_2d.append((k, i, Vector(q[0])))
            if panel.get("title"):
                text_object(
                    panel["title"],
                    0.045 * size[2],
                    Vector((at[0], -size[1], at[2] + size[2] * 0.53)),
                )
    if spec.get("caption"):
        text_object(
            spec["caption"],
            0.025 * size[2],
            Vector((0, -size[1], -(len(rows) / 2) * cell_h + 0.06 * size[2])),
        )
        bpy.context.scene.objects[-1].data.size = spec.get("caption_size", 0.02) * size[2]
    shading.color_type = "VERTEX"
    if any(p.get("points") for p in panels):
        shading.color_type = "OBJECT"  # spheres and labels use object colours ...
        for ob in scene.objects:
            if ob.type == "MESH" and ob.data.color_attributes:
                ob.color = (0.8, 0.76, 0.72, 1.0)  # ... so meshes with points show plain
    aspect = scene.render.resolution_x / scene.render.resolution_y
    # The orthographic scale spans the longer side of the image.
    need_w, need_h = (
        ncols * cell_w,
        len(rows) * cell_h + (0.08 * size[2] if spec.get("caption") else 0),
    )
    cam = front_camera(
        scene,
        max(need_w, need_h * aspect) if aspect >= 1 else max(need_w / aspect, need_h),
        max(size),
    )
    if spec.get("crop_to_face"):
        cam.data.ortho_scale *= 0.62  # the face, not the neck and crown
        cam.data.shift_y = 0.08
    scene.render.filepath = os.path.abspath(out)
    scene.render.image_settings.color_mode = "RGB"
    scene.render.image_settings.compression = 100
    bpy.ops.render.render(write_still=True)
    from bpy_extras.object_utils import world_to_camera_view

    if points_2d:  # where the points landed, for labels drawn over the image
        where = [
            {"panel": k, "index": i, "xy": list(world_to_camera_view(scene, cam, p))[:2]}
            for k, i, p in points_2d
        ]
        json.dump({"points": where}, open(os.path.abspath(out) + ".json", "w"))
    print("rendered", out)


main()
