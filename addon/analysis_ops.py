"""The analysis of chapter 4 in Blender: a fitted neutral and its expression (a second selected
head, or one of the neutral's shape keys) analysed into colour attributes on the neutral, shown in
the viewport, with the region's statistics kept on the object for the panel; and the motion drawn
as arrows that a render shows.

Both operators compute first and write in one step, so a failure leaves the scene as it was, and
undo takes the result back.
"""

import json

import bpy
import numpy as np

from . import blender_mesh, shape_keys
from .operators.analysis import (
    DEFAULT_MIN_MOTION_MM,
    FACE_REGION,
    MUSCLES,
    PLANES,
    QUADRANT_COLOURS,
    analyse_heads,
    length_scale,
    maps,
    region_colours,
)
from .operators.errors import InputError, expected_errors

_ERRORS = expected_errors()
#: The custom property that holds the last analysis's figures, for the panel.
ANALYSIS_PROPERTY = "mimic_analysis"
#: The maps written as colour attributes: mimic_<map>_<plane>.
MAP_ITEMS = [
    ("quadrants", "Quadrants", "Q1 blue, Q2 red, Q3 green, Q4 black, still grey (thesis fig. 4.5)"),
    ("orientation", "Orientation", "Red for sideways motion, yellow for up or down (fig. 4.6-4.7)"),
    ("length_absolute", "Absolute Length", "Yellow at 0 to red at the length scale (fig. 4.8)"),
    ("length_vertical", "Vertical Length", "|dy|, yellow at 0 to red at the scale (fig. 4.9)"),
    ("length_horizontal", "Horizontal Length", "|dx| or |dz|, yellow to red (fig. 4.10)"),
]
PLANE_ITEMS = [("xy", "Front", "The front plane (x, y)"), ("yz", "Side", "The side plane (z, y)")]
REGION_ITEMS = [(FACE_REGION, "Whole Face", "The face without the upper forehead")] + [
    (m, m.replace("_", " ").title(), f"The {m.replace('_', ' ')}, both sides") for m in MUSCLES
]


def attribute_name(kind: str, plane: str) -> str:
    return f"mimic_{kind}_{plane}"


def _expression_vertices(context, neutral_obj, key: str):
    """The expression in the neutral's local frame: the named (or active) shape key of the
    neutral, else the other selected head."""
    others = [o for o in shape_keys.head_objects(context) if o != neutral_obj]
    name = key or (shape_keys.active_key_name(neutral_obj) if not others else "")
    if name:
        shape, _ = shape_keys.key_vertices(neutral_obj, name)
        return shape, name
    if len(others) != 1:
        raise InputError(
            "select the fitted neutral (active) and its fitted expression, or make "
            "one of the neutral's shape keys active"
        )
    other = others[0]
    if len(other.data.vertices) != len(neutral_obj.data.vertices):
        raise InputError(
            f"{other.name} has {len(other.data.vertices)} vertices and "
            f"{neutral_obj.name} {len(neutral_obj.data.vertices)}: they are not heads "
            "of one template at one level"
        )
    if not _same_person(neutral_obj, other):
        raise InputError(
            f"{other.name} and {neutral_obj.name} are not the same person: analyse "
            "a person's expression against their own neutral"
        )
    return shape_keys.world_vertices_in(
        neutral_obj, other, shape_keys.neutral_vertices(other)
    ), shape_keys.expression_name(other, shape_keys.person_name(neutral_obj))


def _same_person(neutral_obj, other) -> bool:
    """Whether `other` is a head of the neutral's person (their recorded persons, else names)."""
    return shape_keys.person_name(other) == shape_keys.person_name(neutral_obj)


def _head_record(obj) -> dict:
    """The unit of the head's frame, from its fit or import record."""
    mm = shape_keys.mm_per_unit(obj)
    return {} if mm is None else {"mm_per_unit": mm}


def _analyse(context, neutral_obj, key: str, min_motion_mm: float):
    """The neutral's vertices, the expression's name and its analysis."""
    neutral = shape_keys.neutral_vertices(neutral_obj)
    expression, name = _expression_vertices(context, neutral_obj, key)
    template = shape_keys_template(context, neutral_obj)
    return (
        neutral,
        name,
        analyse_heads(
            neutral,
            expression,
            template,
            neutral_meta=_head_record(neutral_obj),
            min_motion_mm=min_motion_mm,
        ),
    )


def map_property():
    return bpy.props.EnumProperty(
        name="Show", items=MAP_ITEMS, default="quadrants", description="The map the viewport shows"
    )


def plane_property():
    return bpy.props.EnumProperty(
        name="Plane", items=PLANE_ITEMS, default="xy", description="The plane the map is taken on"
    )


def region_property(default=FACE_REGION):
    return bpy.props.EnumProperty(
        name="Region",
        items=REGION_ITEMS,
        default=default,
        description="Show and count this region only; the rest grey",
    )


def still_property():
    """In-plane motion below this has no direction; the default is the core's."""
    return bpy.props.FloatProperty(
        name="Still Below (mm)",
        default=DEFAULT_MIN_MOTION_MM,
        min=0.0,
        soft_max=3.0,
        description='In-plane motion shorter than this has no direction ("still")',
    )


class MIMIC_OT_analyse_expression(bpy.types.Operator):
    """Analyse a fitted expression against its neutral (thesis chapter 4): colour the neutral by
    the motion's quadrants, orientation and lengths on the front and side planes"""

    bl_idname = "mimic.analyse_expression"
    bl_label = "Analyse Expression"
    bl_options = {"REGISTER", "UNDO"}

    key: bpy.props.StringProperty(
        name="Shape Key",
        description="The neutral's shape key to analyse (default: the selected "
        "expression head, else the active key)",
    )
    show: map_property()
    plane: plane_property()
    region: region_property()
    min_motion_mm: still_property()

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        if obj is None or obj.type != "MESH":
            cls.poll_message_set("Select the fitted neutral head")
            return False
        return True

    def execute(self, context):
        neutral_obj = context.active_object
        try:
            _, name, a = _analyse(context, neutral_obj, self.key, self.min_motion_mm)
            scale = length_scale([a])
            colours = maps(a, scale)
            mask = a.regions[self.region]
            attributes = {}
            for kind, _, _ in MAP_ITEMS:
                for plane in PLANES:
                    rgb = region_colours(colours[f"colour_{kind}_{plane}"], mask)
                    attributes[attribute_name(kind, plane)] = np.hstack(
                        [rgb, np.ones((len(rgb), 1))]
                    )
            stats = a.statistics[self.region]
            record = {
                "expression": name,
                "region": self.region,
                "length_scale_mm": scale,
                "min_motion_mm": a.min_motion_mm,
                "shown": attribute_name(self.show, self.plane),
                "symmetry": a.symmetry.get(self.region),
                "warnings": a.warnings,
                "planes": {
                    plane: {
                        "quadrants": list(getattr(stats, side).quadrants),
                        "mean_mm": getattr(stats, side).absolute.mean,
                        "p95_mm": getattr(stats, side).absolute.p95,
                    }
                    for plane, side in PLANES.items()
                },
                "motion_3d_median_mm": stats.motion_3d.median,
            }
        except _ERRORS as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        me = neutral_obj.data
        for attr_name, rgba in attributes.items():
            blender_mesh.set_point_colours(me, attr_name, rgba)
        show_attribute(context, neutral_obj, record["shown"])
        neutral_obj[ANALYSIS_PROPERTY] = json.dumps(record)
        q = record["planes"][self.plane]["quadrants"]
        msg = (
            f"Analysed {name} on {neutral_obj.name}, {self.region.replace('_', ' ')}: "
            f"Q1 {q[0]:.2f}, Q2 {q[1]:.2f}, Q3 {q[2]:.2f}, Q4 {q[3]:.2f}, still {q[4]:.2f} on the "
            f"{PLANES[self.plane]} plane; mean "
            f"{record['planes'][self.plane]['mean_mm']:.2f} mm; lengths red at {scale:.1f} mm"
        )
        self.report(
            {"WARNING"} if a.warnings else {"INFO"}, msg + "".join(f"; {w}" for w in a.warnings)
        )
        return {"FINISHED"}


def shape_keys_template(context, obj):
    from .expression_ops import shared_template

    return shared_template(context, [obj])


def show_attribute(context, obj, name):
    """Makes `name` the mesh's active colour and every 3D view's solid shading show it."""
    me = obj.data
    if name in me.color_attributes:
        me.color_attributes.active_color = me.color_attributes[name]
        if hasattr(me.color_attributes, "render_color_index"):
            me.color_attributes.render_color_index = me.color_attributes.active_color_index
    screen = context.screen
    for area in screen.areas if screen else []:
        if area.type == "VIEW_3D":
            for space in area.spaces:
                if space.type == "VIEW_3D":
                    space.shading.color_type = "VERTEX"
    context.scene.display.shading.color_type = "VERTEX"  # what a Workbench render shows


class MIMIC_OT_motion_arrows(bpy.types.Operator):
    """Draw the expression's motion on the neutral as arrows (a curve object that renders), each
    with its front-plane quadrant's colour as its material (thesis fig. 4.4)"""

    bl_idname = "mimic.motion_arrows"
    bl_label = "Draw Motion Arrows"
    bl_options = {"REGISTER", "UNDO"}

    key: bpy.props.StringProperty(name="Shape Key", description="As for Analyse Expression")
    region: region_property()
    most: bpy.props.IntProperty(
        name="Arrows",
        default=1500,
        min=10,
        max=20000,
        description="At most this many arrows, spread over the region",
    )
    min_motion_mm: still_property()

    @classmethod
    def poll(cls, context):
        if context.active_object is None or context.active_object.type != "MESH":
            cls.poll_message_set("Select the fitted neutral head")
            return False
        return True

    def execute(self, context):
        neutral_obj = context.active_object
        try:
            neutral, name, a = _analyse(context, neutral_obj, self.key, self.min_motion_mm)
            # The arrows in the neutral's own frame: the template-axes motion turned back.
            mv = a.motion / a.pose.mm_per_unit @ a.pose.rotation
            moving = a.regions[self.region] & (
                np.asarray(a.per_vertex.length_3d) >= self.min_motion_mm
            )
            idx = np.flatnonzero(moving)
            if len(idx) == 0:
                raise InputError(
                    f"nothing in the {self.region.replace('_', ' ')} moves by "
                    f"{self.min_motion_mm:g} mm or more"
                )
            idx = idx[np.linspace(0, len(idx) - 1, min(self.most, len(idx))).astype(int)]
            quadrant = np.asarray(a.per_vertex.front.quadrant)[idx]
        except _ERRORS as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        size = float(np.linalg.norm(neutral.max(axis=0) - neutral.min(axis=0)))
        curve = bpy.data.curves.new(f"{neutral_obj.name} {name} motion", "CURVE")
        curve.dimensions = "3D"
        curve.bevel_depth = 0.0015 * size
        for q in range(1, 5):
            mat = bpy.data.materials.new(f"mimic quadrant Q{q}")
            mat.diffuse_color = (*QUADRANT_COLOURS[q], 1.0)
            curve.materials.append(mat)
        for i, q in zip(idx, quadrant):
            spline = curve.splines.new("POLY")
            spline.points.add(1)
            start, end = neutral[i], neutral[i] + mv[i]
            spline.points[0].co = (*start, 1.0)
            spline.points[1].co = (*end, 1.0)
            spline.points[1].radius = 0.2  # tapered toward the head of the arrow
            spline.material_index = max(0, int(q) - 1)
        obj = bpy.data.objects.new(curve.name, curve)
        obj.matrix_world = neutral_obj.matrix_world.copy()
        (
            neutral_obj.users_collection[0]
            if neutral_obj.users_collection
            else context.scene.collection
        ).objects.link(obj)
        self.report({"INFO"}, f"Drew {len(idx)} arrows of {name} on {neutral_obj.name}")
        return {"FINISHED"}
