"""The add-on's operators. Each computes everything first, then writes to Blender in one step, so a
failure leaves the scene exactly as it was; errors reach the user through self.report."""
import json

import bpy
import numpy as np

from . import blender_mesh
from .operators import Landmarks, Mesh, read_landmarks
from .operators.fit import FitOptions, fit
from .operators.landmarks import choose_frame
from .operators.quality import error_colours, measure
from .operators.template import load_template

#: Landmarks farther than this fraction of the scan's size from it mean the file does not belong
#: to the mesh (or to any axis convention of it).
_LANDMARKS_OFF_SCAN = 0.05


class _Progress:
    """Maps the pipeline's progress(stage, fraction) onto the window manager's progress bar."""

    def __init__(self, context):
        self.wm = context.window_manager

    def __enter__(self):
        self.wm.progress_begin(0, 100)
        return self

    def __call__(self, stage, fraction):
        self.wm.progress_update(int(round(100 * fraction)))

    def __exit__(self, *exc):
        self.wm.progress_end()
        return False


def landmarks_in_mesh_frame(lm: Landmarks, vertices: np.ndarray, axes: str):
    """The landmarks in the mesh's local frame, and the convention used ("AS_IS" or "Y_UP")."""
    frames = {"AS_IS": np.eye(4), "Y_UP": blender_mesh.Y_UP_TO_Z_UP}
    if axes != "AUTO":
        frames = {axes: frames[axes]}
    name, dist = choose_frame(lm, vertices, frames)
    size = float(np.linalg.norm(vertices.max(axis=0) - vertices.min(axis=0)))
    if dist > _LANDMARKS_OFF_SCAN * size:
        raise ValueError(f"the landmarks do not lie on this mesh (median {dist:.3g} units away, "
                         f"{100 * dist / size:.0f}% of its size); is it the right file"
                         + (" and axis convention?" if axes != "AUTO" else "?"))
    return lm.transformed(frames[name]), name


class MIMIC_OT_fit_template(bpy.types.Operator):
    """Fit the generic head to the active scan, guided by its landmark file"""

    bl_idname = "mimic.fit_template"
    bl_label = "Fit Template to Scan"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        return obj is not None and obj.type == "MESH"

    def execute(self, context):
        settings = context.scene.mimic
        scan_obj = context.active_object
        try:
            if not settings.landmarks_path:
                raise ValueError("choose the scan's landmark file first")
            vertices, tris = blender_mesh.mesh_arrays(scan_obj)
            lm = read_landmarks(bpy.path.abspath(settings.landmarks_path))
            lm, axes = landmarks_in_mesh_frame(lm, vertices, settings.landmark_axes)
            options = FitOptions(method=settings.method, subdivisions=settings.subdivisions)
            with _Progress(context) as progress:
                result = fit(Mesh(vertices, tris), lm, load_template(), options, progress)
            fitted = result.vertices_in("scan")
            quality = measure(result) if result.scan_surface is not None else None
            collection = scan_obj.users_collection[0] if scan_obj.users_collection else \
                context.scene.collection
            obj = blender_mesh.new_mesh_object(f"{scan_obj.name} fitted", fitted, result.faces,
                                               collection, scan_obj.matrix_world.copy())
            if quality is not None:
                try:
                    # Distances in the scan's units, like the mesh itself.
                    error = quality.fit_to_scan / result.registration.scale
                    blender_mesh.set_point_floats(obj.data, "fit_error_distance", np.where(
                        np.isfinite(error), error, -1.0))
                    blender_mesh.set_point_colours(obj.data, "fit_error",
                                                   error_colours(quality.fit_to_scan))
                except Exception:
                    me = obj.data
                    bpy.data.objects.remove(obj)
                    bpy.data.meshes.remove(me)
                    raise
        except (ValueError, FileNotFoundError, RuntimeError) as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        reg = result.registration
        outliers = result.landmark_check.inconsistent if result.landmark_check else []
        info = {"scan": scan_obj.name, "method": result.method.name, "subdivisions": result.level,
                "template": result.template.name, "landmark_axes": axes,
                "scale_mm_per_unit": reg.scale, "outliers": outliers}
        if quality is not None:
            info["quality"] = quality.as_dict()
        obj["mimic_fit"] = json.dumps(info)
        for o in context.selected_objects:
            o.select_set(False)
        obj.select_set(True)
        context.view_layer.objects.active = obj
        msg = f"Fitted {obj.name}: {len(fitted)} vertices, scale {reg.scale:.4g} mm per unit"
        if outliers:
            msg += f"; left out mis-placed landmarks {', '.join(outliers)}"
        self.report({"WARNING"} if outliers or reg.warnings else {"INFO"}, msg)
        return {"FINISHED"}
