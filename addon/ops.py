"""The add-on's operators. Each computes everything first, then writes to Blender in one step, so a
failure leaves the scene exactly as it was; errors reach the user through self.report."""

import json
from pathlib import Path

import bpy
import numpy as np
from bpy_extras import view3d_utils
from bpy_extras.io_utils import ExportHelper, ImportHelper

from . import blender_mesh, landmark_objects, shape_keys
from .operators import Landmarks, Mesh, read_landmarks, read_mesh, write_landmarks
from .operators.database import person_and_expression
from .operators.errors import InputError, expected_errors
from .operators.fit import DEFAULT_METHOD, METHODS, FitOptions, fit
from .operators.landmarks import choose_frame
from .operators.quality import error_colours, measure
from .operators.registration import register
from .operators.report import fit_report
from .operators.template import DEFAULT_TEMPLATE, head_corner_uv, load_template
from .operators.verdict import judge
from .placement import PlacementSession
from .progress import WindowProgress

#: Landmarks farther than this fraction of the scan's size from it mean the file does not belong
#: to the mesh (or to any axis convention of it).
_LANDMARKS_OFF_SCAN = 0.05
_BLEND_FILE = Path(__file__).resolve().parent / "blend_files" / "generic_head.blend"
_ERRORS = expected_errors()


def _template(context):
    return load_template(context.scene.mimic.template or DEFAULT_TEMPLATE)


def landmarks_in_mesh_frame(lm: Landmarks, vertices: np.ndarray, axes: str):
    """The landmarks in the mesh's local frame, and the convention used ("AS_IS" or "Y_UP")."""
    frames = {"AS_IS": np.eye(4), "Y_UP": blender_mesh.Y_UP_TO_Z_UP}
    if axes != "AUTO":
        frames = {axes: frames[axes]}
    name, dist = choose_frame(lm, vertices, frames)
    size = float(np.linalg.norm(vertices.max(axis=0) - vertices.min(axis=0)))
    if dist > _LANDMARKS_OFF_SCAN * size:
        raise InputError(
            f"the landmarks do not lie on this mesh (median {dist:.3g} units away, "
            f"{100 * dist / size:.0f}% of its size); is it the right file"
            + (" and axis convention?" if axes != "AUTO" else "?")
        )
    return lm.transformed(frames[name]), name


def _scan_landmarks(settings, scan, vertices):
    """(landmarks in scan-mesh coordinates, where from) for the fit."""
    source = settings.landmark_source
    if source == "AUTO":
        source = "OBJECTS" if landmark_objects.landmark_empties(scan) else "FILE"
    if source == "OBJECTS":
        return landmark_objects.landmarks_of(scan), "empties"
    if not settings.landmarks_path:
        raise InputError("choose the scan's landmark file first (or place landmarks on it)")
    lm = read_landmarks(bpy.path.abspath(settings.landmarks_path))
    return landmarks_in_mesh_frame(lm, vertices, settings.landmark_axes)


#: The fitting methods as an artist reads them.
METHOD_LABELS = {
    "model": "Morphable model",
    "nicp": "Non-rigid ICP",
    "thesis": "Thesis (2015)",
}
#: The error map's full scale: red at this distance from the scan and beyond.
ERROR_FULL_SCALE_MM = 2.0


def method_items():
    return [(m.name, METHOD_LABELS.get(m.name, m.name), m.description) for m in METHODS.values()]


def landmark_set_items(template_name: str) -> list:
    """(name, label, description) of each landmark set of a template, for an enum."""
    try:
        sets = load_template(template_name or DEFAULT_TEMPLATE).landmark_sets
    except _ERRORS:
        sets = {}
    return [
        (name, f"{name} ({len(names)})", f"The {len(names)} landmarks of {name}")
        for name, names in sets.items()
    ]


_set_items = []  # Blender needs the enum's strings to outlive the callback


def _fit_landmark_set_items(self, context):
    _set_items[:] = [("ALL", "All in the file", "Every landmark the template knows")]
    _set_items.extend(landmark_set_items(context.scene.mimic.template))
    return _set_items


#: Events a modal fit lets through: looking around, not editing.
_NAVIGATION = {
    "MIDDLEMOUSE",
    "WHEELUPMOUSE",
    "WHEELDOWNMOUSE",
    "TRACKPADPAN",
    "TRACKPADZOOM",
    "MOUSEMOVE",
    "INBETWEEN_MOUSEMOVE",
    "NDOF_MOTION",
}


def _colour_bytes(obj):
    """The mesh's vertex colours as (N,3) uint8 sRGB, or None."""
    rgb = blender_mesh.vertex_colours(obj)
    return None if rgb is None else np.round(np.clip(rgb, 0, 1) * 255).astype(np.uint8)


class FitCancelled(Exception):
    """Esc during a fit: nothing was made."""


class _FitJob:
    """A fit's inputs, read from the scene in the main thread; `compute` needs no bpy and runs in
    a worker thread for the modal operator."""

    def __init__(self, context, method, subdivisions, landmark_set):
        settings = context.scene.mimic
        scan_obj = context.active_object
        if scan_obj is None or scan_obj.type != "MESH":
            raise InputError("select the scan mesh to fit")
        if scan_obj.get(shape_keys.TEMPLATE_PROPERTY):
            what = "the generic head" if not scan_obj.get("mimic_fit") else "a fitted head"
            raise InputError(
                f"{scan_obj.name!r} is {what}, not a scan: select the scan you imported (a head "
                "Mimic made is already on the template's mesh)"
            )
        self.scan_obj = scan_obj
        self.vertices, self.tris = blender_mesh.mesh_arrays(scan_obj)
        self.colours = _colour_bytes(scan_obj)
        self.lm, self.axes = _scan_landmarks(settings, scan_obj, self.vertices)
        self.template = _template(context)
        neutral_obj = settings.neutral_object
        if neutral_obj is not None and neutral_obj.name not in context.scene.objects:
            neutral_obj = None  # deleted since it was chosen
        if neutral_obj == scan_obj:
            raise InputError(
                f"{scan_obj.name} cannot be fitted from itself: choose the "
                'person\'s fitted neutral under "From neutral", or none'
            )
        self.neutral_obj = neutral_obj
        neutral = (
            None
            if neutral_obj is None
            else shape_keys.world_vertices_in(
                scan_obj, neutral_obj, shape_keys.neutral_vertices(neutral_obj)
            )
        )
        # Where the neutral's scan (named by its fit) and this one both have colour, the fit
        # from the neutral follows the skin by it.
        self.neutral_scan_obj, neutral_scan = None, None
        if neutral_obj is not None and self.colours is not None:
            self.neutral_scan_obj = shape_keys.fitted_scan(context, neutral_obj)
            colours = (
                _colour_bytes(self.neutral_scan_obj) if self.neutral_scan_obj is not None else None
            )
            if colours is not None:
                v, f = blender_mesh.mesh_arrays(self.neutral_scan_obj)
                v = shape_keys.world_vertices_in(scan_obj, self.neutral_scan_obj, v)
                neutral_scan = Mesh(v, f, colours=colours)
            else:
                self.neutral_scan_obj = None
        names = [n for n in self.lm.names if n in self.template.landmark_names]
        if self.lm.names and not names:
            shown = ", ".join(repr(n) for n in self.lm.names[:3])
            raise InputError(
                f"none of the {len(self.lm.names)} landmark names of the file ({shown}, ...) is "
                f"one the template {self.template.name} knows (ibug68_00 ... ibug68_67 and its "
                "other points): see docs/landmarks.md, or place the landmarks in Blender"
            )
        if landmark_set != "ALL":
            wanted = set(self.template.landmark_sets.get(landmark_set, ()))
            names = [n for n in names if n in wanted]
        self.options = FitOptions(
            method=method,
            subdivisions=subdivisions,
            landmarks_used=names,
            neutral=neutral,
            neutral_scan=neutral_scan,
        )
        self.progress = (0.0, "starting")
        self.cancel = False
        self.outcome = None  # (result, quality, verdict) or the exception

    def report_progress(self, stage, fraction):
        self.progress = (fraction, stage)
        if self.cancel:
            raise FitCancelled()

    def compute(self):
        scan = Mesh(self.vertices, self.tris, colours=self.colours)
        result = fit(scan, self.lm, self.template, self.options, self.report_progress)
        quality = measure(result) if result.scan_surface is not None else None
        # The verdict the command line gives (exit 3), from the same report.
        verdict = (
            judge(fit_report(result, frame="scan", scan=scan, quality=quality))
            if quality is not None
            else None
        )
        return result, quality, verdict

    def run_in_thread(self):
        try:
            self.outcome = self.compute()
        except BaseException as e:  # noqa: BLE001 - handed to the main thread
            self.outcome = e


class MIMIC_OT_fit_template(bpy.types.Operator):
    """Fit the generic head to the active scan, guided by its landmarks (Esc stops a fit)"""

    bl_idname = "mimic.fit_template"
    bl_label = "Fit Template to Scan"
    bl_options = {"REGISTER", "UNDO"}

    method: bpy.props.EnumProperty(name="Method", items=method_items(), default=DEFAULT_METHOD)
    subdivisions: bpy.props.IntProperty(
        name="Level", min=0, max=3, default=0, description="Loop subdivision level of the head"
    )
    landmark_set: bpy.props.EnumProperty(
        name="Landmarks",
        items=_fit_landmark_set_items,
        description="The landmarks that drive the fit",
    )

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        if obj is None or obj.type != "MESH":
            cls.poll_message_set("Select the scan mesh to fit")
            return False
        return True

    def _settings_from_panel(self, context):
        settings = context.scene.mimic
        self.method = settings.method
        self.subdivisions = settings.subdivisions

    def execute(self, context):
        # A script's call takes what it does not set from the panel's settings; a redo, from
        # the Adjust Last Operation panel, its own.
        settings = context.scene.mimic
        if not self.properties.is_property_set("method"):
            self.method = settings.method
        if not self.properties.is_property_set("subdivisions"):
            self.subdivisions = settings.subdivisions
        try:
            job = _FitJob(context, self.method, self.subdivisions, self.landmark_set or "ALL")
            with WindowProgress(context) as progress:
                job.report_progress = progress
                outcome = job.compute()
            return self._apply(context, job, outcome)
        except _ERRORS as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}

    def invoke(self, context, event):
        self._settings_from_panel(context)
        if bpy.app.background or context.window is None:
            return self.execute(context)
        try:
            self._job = _FitJob(context, self.method, self.subdivisions, self.landmark_set or "ALL")
        except _ERRORS as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        import threading

        self._thread = threading.Thread(target=self._job.run_in_thread, daemon=True)
        self._thread.start()
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.1, window=context.window)
        wm.progress_begin(0, 100)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def _status(self, context, text):
        if context.area is not None:
            context.area.header_text_set(text)
        if context.workspace is not None:
            context.workspace.status_text_set(text)

    def modal(self, context, event):
        if event.type == "ESC":
            self._job.cancel = True
            self._status(context, "Mimic: stopping the fit...")
        if event.type != "TIMER":
            # The view can be turned while the head is fitted; the scene cannot be edited.
            return {"PASS_THROUGH"} if event.type in _NAVIGATION else {"RUNNING_MODAL"}
        fraction, stage = self._job.progress
        context.window_manager.progress_update(int(round(100 * fraction)))
        if self._thread.is_alive():
            self._status(
                context,
                f"Fitting {self._job.scan_obj.name}: {stage} {100 * fraction:.0f}%; Esc stops",
            )
            return {"RUNNING_MODAL"}
        wm = context.window_manager
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        self._status(context, None)
        outcome = self._job.outcome
        if isinstance(outcome, FitCancelled):
            self.report({"INFO"}, "Fit stopped; the scene is as it was")
            return {"CANCELLED"}
        if isinstance(outcome, _ERRORS):
            self.report({"ERROR"}, str(outcome))
            return {"CANCELLED"}
        if isinstance(outcome, BaseException):
            raise outcome
        try:
            return self._apply(context, self._job, outcome)
        except _ERRORS as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}

    def _apply(self, context, job, outcome):
        result, quality, verdict = outcome
        scan_obj = job.scan_obj
        fitted = result.vertices_in("scan")
        collection = (
            scan_obj.users_collection[0] if scan_obj.users_collection else context.scene.collection
        )
        obj = blender_mesh.new_mesh_object(
            f"{scan_obj.name} fitted",
            fitted,
            result.faces,
            collection,
            scan_obj.matrix_world.copy(),
            head_corner_uv(result.template, result.faces),
        )
        if quality is not None:
            try:
                # Distances in the scan's units, like the mesh itself.
                error = quality.fit_to_scan / result.registration.scale
                blender_mesh.set_point_floats(
                    obj.data, "fit_error_distance", np.where(np.isfinite(error), error, -1.0)
                )
                blender_mesh.set_point_colours(
                    obj.data, "fit_error", error_colours(quality.fit_to_scan, ERROR_FULL_SCALE_MM)
                )
            except Exception:
                blender_mesh.remove_object(obj)
                raise
        reg = result.registration
        outliers = result.landmark_check.inconsistent if result.landmark_check else []
        neutral_obj = job.neutral_obj
        info = {
            "scan": scan_obj.name,
            "method": result.method.name,
            "subdivisions": result.level,
            "mm_per_unit": result.pose_in("scan")[1],
            "template": result.template.name,
            "landmark_axes": job.axes,
            "landmarks_used": list(result.scan_landmarks.names),
            "scale_mm_per_unit": reg.scale,
            "outliers": outliers,
            "from_neutral": neutral_obj.name if neutral_obj is not None else None,
            "colour_from": job.neutral_scan_obj.name if job.neutral_scan_obj else None,
            "error_full_scale_mm": ERROR_FULL_SCALE_MM,
        }
        if result.tracks is not None:
            info["tracks"] = result.tracks.as_dict()
        if result.rest_share is not None:
            info["rest_share"] = result.rest_share.as_dict()
        if quality is not None:
            info["quality"] = quality.as_dict()
        if verdict is not None:
            info["verdict"] = verdict.as_dict()
        found = {}
        if result.model_fit is not None:
            model = result.model_fit.as_dict()
            found = model["expressions"]
            info["model"] = {
                "name": model["model"],
                "expressions": found,
                "pose_correction": model["pose_correction"],
            }
        obj["mimic_fit"] = json.dumps(info)
        obj[shape_keys.TEMPLATE_PROPERTY] = result.template.name
        # Who and what: the neutral's person, and what the scan's name says it shows.
        scanned = shape_keys.expression_of(scan_obj)
        if neutral_obj is not None:
            obj[shape_keys.PERSON_PROPERTY] = shape_keys.person_name(neutral_obj)
            obj[shape_keys.EXPRESSION_PROPERTY] = (
                scanned if scanned != shape_keys.NEUTRAL else "expression"
            )
        else:
            obj[shape_keys.PERSON_PROPERTY] = shape_keys.person_name(scan_obj)
            obj[shape_keys.EXPRESSION_PROPERTY] = scanned
        blender_mesh.select_only(context, obj)
        if quality is not None:
            show_fit_error(context, obj)
        msg = (
            f"Fitted {obj.name}: {len(fitted)} vertices from {len(result.scan_landmarks)} "
            f"landmarks, scale {reg.scale:.4g} mm per unit"
        )
        if outliers:
            msg += f"; left out mis-placed landmarks {', '.join(outliers)}"
        if result.tracks is not None:
            msg += (
                f"; followed the skin by its colour from {job.neutral_scan_obj.name} at "
                f"{len(result.tracks.vertices):,} vertices"
            )
        strong = [f"{name} {weight:.2f}" for name, weight in found.items() if weight >= 0.2][:4]
        if strong:
            msg += f"; expressions found: {', '.join(strong)}"
        if verdict is not None:
            msg += f"; {verdict.summary}"
        poor = verdict is not None and not verdict.ok
        self.report({"WARNING"} if outliers or reg.warnings or poor else {"INFO"}, msg)
        return {"FINISHED"}


def _view3d_shadings(context):
    """The shading of every 3D view of every workspace's screen."""
    for screen in bpy.data.screens:
        for area in screen.areas:
            if area.type == "VIEW_3D":
                yield area.spaces.active.shading


def show_fit_error(context, obj) -> None:
    """The viewport shows `obj`'s fit_error colours in solid mode (Blender 3.4 and 4.x)."""
    attrs = obj.data.color_attributes
    if "fit_error" in attrs:
        attrs.active_color = attrs["fit_error"]
    for shading in _view3d_shadings(context):
        shading.type = "SOLID"
        shading.color_type = "VERTEX"


class MIMIC_OT_fit_error_shading(bpy.types.Operator):
    """Show the fitted head's distance to the scan in the viewport, or go back to plain shading"""

    bl_idname = "mimic.fit_error_shading"
    bl_label = "Show Fit Error"
    bl_options = {"REGISTER"}

    show: bpy.props.BoolProperty(name="Show", default=True)

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        if obj is None or obj.type != "MESH" or "fit_error" not in obj.data.color_attributes:
            cls.poll_message_set("Select a head fitted in Blender (it holds the fit's error)")
            return False
        return True

    def execute(self, context):
        if self.show:
            show_fit_error(context, context.active_object)
        else:
            for shading in _view3d_shadings(context):
                shading.color_type = "MATERIAL"
        return {"FINISHED"}


class MIMIC_OT_import_head(bpy.types.Operator, ImportHelper):
    """Import heads fitted on the command line (PLY or OBJ, compressed or not), keeping their
    vertex order and the template they were fitted to"""

    bl_idname = "mimic.import_head"
    bl_label = "Import Fitted Heads"
    bl_options = {"REGISTER", "UNDO"}
    filter_glob: bpy.props.StringProperty(default="*.ply;*.obj;*.gz;*.xz", options={"HIDDEN"})
    files: bpy.props.CollectionProperty(
        type=bpy.types.OperatorFileListElement, options={"HIDDEN", "SKIP_SAVE"}
    )
    directory: bpy.props.StringProperty(subtype="DIR_PATH", options={"HIDDEN", "SKIP_SAVE"})
    axes: bpy.props.EnumProperty(
        name="Axes",
        default="Y_UP",
        items=[
            (
                "Y_UP",
                "Y up",
                "The file is +Y up (Mimic's template frame and the shared "
                "scans): turn it to Blender's +Z up",
            ),
            ("AS_IS", "As in the file", "Keep the file's coordinates"),
        ],
    )

    def execute(self, context):
        paths = [Path(self.directory) / f.name for f in self.files if f.name] or [
            Path(self.filepath)
        ]
        collection = context.collection or context.scene.collection
        try:
            # Read every file before making anything.
            heads = []
            for path in paths:
                mesh = read_mesh(path)
                name = path.name.split(".")[0]
                # Who and what: as the file records it (./mimic fit writes both), else its name.
                person, expression = person_and_expression(
                    path, mesh.meta.get("person"), mesh.meta.get("expression")
                )
                if len(path.parent.name) and path.parent.name == mesh.meta.get("person"):
                    name = f"{path.parent.name}_{name}"  # a batch's heads/PERSON/EXPRESSION.ply
                person, expression = person or name, expression or shape_keys.NEUTRAL
                v, matrix, placed = self._placement(context, mesh, person, expression, name)
                heads.append((name, v, mesh, person, expression, matrix, placed))
        except _ERRORS as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        # People side by side, after any already in the scene; a person's heads on one spot, so
        # that their expressions compare with their neutral through the world.
        spots = _person_spots(context)
        made = []
        try:
            for name, v, mesh, person, expression, matrix, placed in heads:
                template = mesh.meta.get("template")
                obj = blender_mesh.new_mesh_object(
                    name,
                    v,
                    mesh.faces,
                    collection,
                    matrix,
                    corner_uv=head_corner_uv(template, mesh.faces),
                )
                made.append(obj)
                if not placed:
                    if person not in spots:
                        spots[person] = _next_spot(context, v)
                    obj.matrix_world = spots[person]
                elif person not in spots:
                    spots[person] = obj.matrix_world.copy()
                obj[shape_keys.PERSON_PROPERTY] = person
                obj[shape_keys.EXPRESSION_PROPERTY] = expression
                if template:
                    obj[shape_keys.TEMPLATE_PROPERTY] = template
                if mesh.meta.get("mm_per_unit"):
                    obj["mimic_mm_per_unit"] = float(mesh.meta["mm_per_unit"])
        except _ERRORS as e:
            for obj in made:
                blender_mesh.remove_object(obj)
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        blender_mesh.select_only(context, made[-1], *made[:-1])
        on_scans = [h[0] for h in heads if h[6]]
        self.report(
            {"INFO"},
            f"Imported {len(made)} head{'s' if len(made) != 1 else ''}: "
            + ", ".join(o.name for o in made)
            + (
                f" ({', '.join(on_scans)} over {'its' if len(on_scans) == 1 else 'their'} scan)"
                if on_scans
                else ""
            ),
        )
        return {"FINISHED"}

    def _placement(self, context, mesh, person, expression, name):
        """(vertices, matrix_world, on its scan): a head written over its scan (frame "scan")
        lies over that scan when the scene has it (by the scan's name), in whichever of the two
        axis conventions puts it there; otherwise it is turned Y up to Z up as asked."""
        as_asked = (
            blender_mesh.y_up_to_z_up(mesh.vertices) if self.axes == "Y_UP" else mesh.vertices
        )
        scan = None
        if mesh.meta.get("frame") == "scan":
            for candidate in (f"{person}_{expression}", name):
                obj = context.scene.objects.get(candidate)
                if (
                    obj is not None
                    and obj.type == "MESH"
                    and not obj.get(shape_keys.TEMPLATE_PROPERTY)
                ):
                    scan = obj
                    break
        if scan is None:
            return as_asked, None, False
        scan_v = blender_mesh.coordinates(scan.data.vertices)
        centre = (scan_v.min(axis=0) + scan_v.max(axis=0)) / 2
        size = float(np.linalg.norm(np.ptp(scan_v, axis=0))) or 1.0

        def miss(v):
            return float(np.linalg.norm((v.min(axis=0) + v.max(axis=0)) / 2 - centre)) / size

        options = [mesh.vertices, blender_mesh.y_up_to_z_up(mesh.vertices)]
        best = min(options, key=miss)
        if miss(best) > 0.25:
            return as_asked, None, False  # not this scan's head, whatever its name
        return best, scan.matrix_world.copy(), True


#: People laid out side by side: the gap between two, in head widths.
_PEOPLE_GAP = 0.3


def _person_spots(context) -> dict:
    """Where each person's heads already stand in the scene: person -> matrix_world."""
    spots = {}
    for obj in context.scene.objects:
        if (
            obj.type == "MESH"
            and obj.get(shape_keys.TEMPLATE_PROPERTY)
            and obj.get(shape_keys.PERSON_PROPERTY)
        ):
            spots.setdefault(obj[shape_keys.PERSON_PROPERTY], obj.matrix_world.copy())
    return spots


def _next_spot(context, vertices: np.ndarray):
    """A placement (a translation) that sets a head of these `vertices` to the right of every
    head in the scene, a gap of a third of its width between."""
    from mathutils import Matrix, Vector

    context.view_layer.update()  # the bounds of heads made a moment ago
    right = None
    for obj in context.scene.objects:
        if obj.type == "MESH" and obj.get(shape_keys.TEMPLATE_PROPERTY):
            x = max((obj.matrix_world @ Vector(c)).x for c in obj.bound_box)
            right = x if right is None else max(right, x)
    if right is None:
        return Matrix.Identity(4)
    width = float(np.ptp(vertices[:, 0])) or 1.0
    return Matrix.Translation((right + _PEOPLE_GAP * width - float(vertices[:, 0].min()), 0, 0))


#: The generic head is stored in Blender's metres: the template's millimetres times this.
_GENERIC_HEAD_SCALE = 0.001
#: Beside the scan: the gap between the two, in head widths.
_BESIDE = 1.3


def _beside_the_scan(context, scan):
    """(the generic head's matrix_world, a note): the template posed and sized as the scan's
    person by the scan's landmarks (registration), moved one head width aside; without
    landmarks, sized to the scan's bounding box and set beside it."""
    from mathutils import Matrix

    vertices = blender_mesh.coordinates(scan.data.vertices)
    template = _template(context)
    to_blend = Matrix(blender_mesh.Y_UP_TO_Z_UP.tolist())
    try:
        lm, _ = _scan_landmarks(context.scene.mimic, scan, vertices)
        reg = register(lm, template)
    except _ERRORS:
        reg = None
    if reg is not None:
        # Head-local (Z up, metres) -> template (Y up, mm) -> scan local -> world.
        to_template = Matrix(np.linalg.inv(reg.matrix).tolist())
        local = to_template @ to_blend.inverted() @ Matrix.Scale(1 / _GENERIC_HEAD_SCALE, 4)
        width = float(np.ptp(template.vertices[:, 0])) / reg.scale
        aside = Matrix.Translation((_BESIDE * width, 0.0, 0.0))
        return (
            scan.matrix_world @ aside @ local,
            f", posed and sized as {scan.name} by its landmarks",
        )
    size = float(np.linalg.norm(np.ptp(vertices, axis=0)))
    ours = float(np.linalg.norm(np.ptp(template.vertices, axis=0))) * _GENERIC_HEAD_SCALE
    centre = (vertices.min(axis=0) + vertices.max(axis=0)) / 2
    aside = Matrix.Translation(
        (centre[0] + _BESIDE * float(np.ptp(vertices[:, 0])), centre[1], centre[2])
    )
    return (
        scan.matrix_world @ aside @ Matrix.Scale(size / ours, 4),
        f", sized as {scan.name} and set beside it (no landmarks to pose it by)",
    )


class MIMIC_OT_add_generic_head(bpy.types.Operator):
    """Add the generic head: the template mesh with its regions as vertex groups and its
    landmarks as empties"""

    bl_idname = "mimic.add_generic_head"
    bl_label = "Add Generic Head"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        if not _BLEND_FILE.is_file():
            self.report({"ERROR"}, f"the generic head is missing from the add-on ({_BLEND_FILE})")
            return {"CANCELLED"}
        with bpy.data.libraries.load(str(_BLEND_FILE), link=False) as (src, dst):
            dst.objects = list(src.objects)
        objects = [o for o in dst.objects if o is not None]
        collection = bpy.data.collections.new("Generic head")
        context.scene.collection.children.link(collection)
        for o in objects:
            collection.objects.link(o)
        head = next((o for o in objects if o.type == "MESH"), None)
        placed = ""
        scan = context.active_object
        if (
            head is not None
            and scan is not None
            and scan.type == "MESH"
            and not scan.get(shape_keys.TEMPLATE_PROPERTY)
        ):
            try:
                head.matrix_world, placed = _beside_the_scan(context, scan)
            except _ERRORS as e:
                placed = f"; not placed on {scan.name} ({e})"
        if head is not None:
            blender_mesh.select_only(context, head)
        self.report(
            {"INFO"},
            f"Added {head.name if head else 'the generic head'} with "
            f"{len(objects) - 1} landmarks{placed}",
        )
        return {"FINISHED"}


class MIMIC_OT_import_landmarks(bpy.types.Operator, ImportHelper):
    """Import a landmark file as empties parented to the active scan"""

    bl_idname = "mimic.import_landmarks"
    bl_label = "Import Landmarks"
    bl_options = {"REGISTER", "UNDO"}
    filename_ext = ".json"
    filter_glob: bpy.props.StringProperty(default="*.json", options={"HIDDEN"})

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        if obj is None or obj.type != "MESH":
            cls.poll_message_set("Select the scan mesh the landmarks belong to")
            return False
        return True

    def execute(self, context):
        scan = context.active_object
        try:
            vertices, _ = blender_mesh.mesh_arrays(scan)
            lm = read_landmarks(self.filepath)
            local, axes = landmarks_in_mesh_frame(lm, vertices, context.scene.mimic.landmark_axes)
            try:
                info = _template(context).landmark_info
            except _ERRORS:
                info = {}
            landmark_objects.replace_landmarks(
                scan, local, {n: i.get("anatomy", "") for n, i in info.items()}
            )
            scan[landmark_objects.AXES_PROPERTY] = axes
        except _ERRORS as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        context.scene.mimic.landmarks_path = self.filepath
        self.report({"INFO"}, f"Imported {len(local)} landmarks onto {scan.name} ({axes})")
        return {"FINISHED"}


class MIMIC_OT_export_landmarks(bpy.types.Operator, ExportHelper):
    """Export the active scan's landmark empties as a landmark file"""

    bl_idname = "mimic.export_landmarks"
    bl_label = "Export Landmarks"
    filename_ext = ".json"
    filter_glob: bpy.props.StringProperty(default="*.json", options={"HIDDEN"})

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        if obj is None or not landmark_objects.landmark_empties(obj):
            cls.poll_message_set("Select a scan with landmarks (import or place them first)")
            return False
        return True

    def execute(self, context):
        scan = context.active_object
        try:
            lm = landmark_objects.landmarks_of(scan)
            # Back into the file's convention, as it was imported.
            if scan.get(landmark_objects.AXES_PROPERTY) == "Y_UP":
                lm = lm.transformed(np.linalg.inv(blender_mesh.Y_UP_TO_Z_UP))
            lm.meta["source"] = scan.name
            write_landmarks(self.filepath, lm)
        except _ERRORS as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        self.report({"INFO"}, f"Wrote {len(lm)} landmarks to {self.filepath}")
        return {"FINISHED"}


class MIMIC_OT_place_landmarks(bpy.types.Operator):
    """Place the landmarks of a set on the active scan, one click each: the header names the next
    one, a picture in the view's corner shows where it is on a face, and it is selected on the
    generic head if that is in the scene"""

    bl_idname = "mimic.place_landmarks"
    bl_label = "Place Landmarks"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        if obj is None or obj.type != "MESH":
            cls.poll_message_set("Select the scan mesh to place landmarks on")
            return False
        if context.area is None or context.area.type != "VIEW_3D":
            cls.poll_message_set("Landmarks are placed in the 3D view")
            return False
        return True

    def invoke(self, context, event):
        settings = context.scene.mimic
        try:
            template = _template(context)
            if settings.placement_set not in template.landmark_sets:
                raise InputError(
                    f"template {template.name} has no landmark set " f"{settings.placement_set!r}"
                )
            names = template.landmark_sets[settings.placement_set]
            anatomy = {n: template.landmark_info.get(n, {}).get("anatomy", "") for n in names}
            self.session = PlacementSession(
                context.active_object, names, anatomy, template, settings.placement_mirror
            )
        except _ERRORS as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        from . import placement_picture

        self._picture = bpy.types.SpaceView3D.draw_handler_add(
            placement_picture.draw, (self.session,), "WINDOW", "POST_PIXEL"
        )
        self._show(context)
        context.window_manager.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def _show(self, context):
        context.area.header_text_set(self.session.prompt())
        context.area.tag_redraw()
        # Point at the next landmark on the generic head, when one is in the scene.
        name = self.session.current
        for o in context.scene.objects:
            if o.get(landmark_objects.PROPERTY) == name and o.parent is not self.session.scan:
                o.select_set(True)
            elif landmark_objects.PROPERTY in o:
                o.select_set(False)

    def modal(self, context, event):
        s = self.session
        if event.type == "LEFTMOUSE" and event.value == "PRESS":
            region, rv3d = context.region, context.region_data
            xy = (event.mouse_region_x, event.mouse_region_y)
            origin = view3d_utils.region_2d_to_origin_3d(region, rv3d, xy)
            direction = view3d_utils.region_2d_to_vector_3d(region, rv3d, xy)
            if not s.place(origin, direction):
                self.report({"WARNING"}, "the click missed the scan")
        elif event.type == "S" and event.value == "PRESS":
            s.skip()
        elif event.type == "M" and event.value == "PRESS":
            s.toggle_mirror()
            context.scene.mimic.placement_mirror = s.mirror
        elif event.type == "BACK_SPACE" and event.value == "PRESS":
            s.back()
        elif event.type in {"RET", "NUMPAD_ENTER", "RIGHTMOUSE"} and event.value == "PRESS":
            return self._finish(context, cancelled=False)
        elif event.type == "ESC" and event.value == "PRESS":
            return self._finish(context, cancelled=True)
        elif event.type in {
            "MIDDLEMOUSE",
            "WHEELUPMOUSE",
            "WHEELDOWNMOUSE",
        } or event.type.startswith("NUMPAD"):
            return {"PASS_THROUGH"}  # the view can still be turned and zoomed
        else:
            return {"RUNNING_MODAL"}
        self._show(context)
        return {"RUNNING_MODAL"}

    def _finish(self, context, cancelled):
        context.area.header_text_set(None)
        bpy.types.SpaceView3D.draw_handler_remove(self._picture, "WINDOW")
        context.area.tag_redraw()
        if cancelled:
            self.session.cancel()
            return {"CANCELLED"}
        mirrored = len(self.session.mirrored)
        self.report(
            {"INFO"},
            f"Placed {len(self.session.placed)} landmarks on {self.session.scan.name}"
            + (f" ({mirrored} of them by mirroring: check them)" if mirrored else ""),
        )
        return {"FINISHED"}
