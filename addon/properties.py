"""Settings of the add-on, kept on the scene (bpy.types.Scene.mimic)."""

import bpy

from .analysis_ops import map_property, plane_property, region_property
from .expression_ops import intensity_property, method_property
from .operators.fit import DEFAULT_METHOD
from .operators.template import DEFAULT_TEMPLATE
from .ops import landmark_set_items, method_items

AXES = [
    ("AUTO", "Auto", "Use whichever of the two conventions puts the landmarks on the scan"),
    ("AS_IS", "As in the mesh", "The file's coordinates are the mesh's own"),
    ("Y_UP", "Y up", "The file is Y-up and the mesh was converted to Blender's Z-up on import"),
]


def _is_mesh(self, obj):
    return obj.type == "MESH"


_set_items = []  # Blender needs the enum's strings to outlive the callback


def _landmark_set_items(self, context):
    items = landmark_set_items(self.template)
    _set_items[:] = items or [("NONE", "none", "The template has no landmark sets")]
    return _set_items


_template_items = []  # Blender needs the enum's strings to outlive the callback


def _template_choices(self, context):
    from .operators.template import available_templates

    _template_items[:] = [
        (name, name, f"The shipped template {name}") for name in available_templates()
    ] + [("CUSTOM", "A template of my own", "A folder with a template.json (docs/templates.md)")]
    return _template_items


def _choose_template(self, context):
    if self.template_choice != "CUSTOM":
        self.template = self.template_choice


class MimicSettings(bpy.types.PropertyGroup):
    template_choice: bpy.props.EnumProperty(
        name="Template",
        items=_template_choices,
        update=_choose_template,
        description="The generic head to fit: a shipped template, or one of your own",
    )
    database_path: bpy.props.StringProperty(
        name="Database",
        subtype="DIR_PATH",
        description="A folder of PERSON/EXPRESSION.ply or PERSON_EXPRESSION.ply scans with "
        "their landmark files, or one holding a database.csv manifest",
    )
    database_out: bpy.props.StringProperty(
        name="Output",
        subtype="DIR_PATH",
        description="The folder the batch writes into; run again, it redoes only what changed",
    )
    database_jobs: bpy.props.IntProperty(
        name="Jobs", min=1, max=64, default=1, description="Items run at once on this machine"
    )
    database_scheduler: bpy.props.StringProperty(
        name="Cluster",
        description="A Dask scheduler's address (tcp://HOST:PORT) to run on; empty: this machine",
    )
    database_subdivisions: bpy.props.IntProperty(
        name="Subdivisions",
        min=0,
        max=3,
        default=0,
        description="Loop subdivision level of every head",
    )
    database_figures: bpy.props.BoolProperty(
        name="Figures", default=True, description="Plot the comparison's figures"
    )
    template: bpy.props.StringProperty(
        name="Template",
        default=DEFAULT_TEMPLATE,
        description="A shipped template by name (ict_skin, mediapipe_face) or the folder of one",
    )
    landmarks_path: bpy.props.StringProperty(
        name="Landmarks", subtype="FILE_PATH", description="Landmark JSON file of the active scan"
    )
    landmark_source: bpy.props.EnumProperty(
        name="Landmarks from",
        items=[
            ("AUTO", "Auto", "The scan's landmark empties if it has any, else the file"),
            ("OBJECTS", "Scan's empties", "The landmark empties parented to the scan"),
            ("FILE", "File", "The landmark file"),
        ],
        default="AUTO",
    )
    method: bpy.props.EnumProperty(
        name="Method",
        items=method_items(),
        default=DEFAULT_METHOD,
        description="Fitting method",
    )
    subdivisions: bpy.props.IntProperty(
        name="Level",
        min=0,
        max=3,
        default=0,
        description="Loop subdivision level of the fitted head (0 keeps the template's vertices)",
    )
    landmark_axes: bpy.props.EnumProperty(
        name="Landmark axes",
        items=AXES,
        default="AUTO",
        description="How the landmark file's axes relate to the scan mesh",
    )
    placement_set: bpy.props.EnumProperty(
        name="Set", items=_landmark_set_items, description="The landmarks to place, in order"
    )
    placement_mirror: bpy.props.BoolProperty(
        name="Mirror",
        default=False,
        description="Each pick also places its partner across the face's midline (snapped to "
        "the scan), once the picks fix the midline; M toggles it while placing. Faces are not "
        "quite symmetric: check the mirrored points",
    )
    neutral_object: bpy.props.PointerProperty(
        name="From neutral",
        type=bpy.types.Object,
        poll=_is_mesh,
        description="For an expression scan: the person's fitted neutral head to fit it from, so "
        "that what does not move keeps its place (empty: fit the generic head)",
    )
    clone_method: method_property()
    clone_intensity: intensity_property()
    analysis_show: map_property()
    analysis_plane: plane_property()
    analysis_region: region_property("analysis")
