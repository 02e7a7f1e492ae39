"""Settings of the add-on, kept on the scene (bpy.types.Scene.mimic)."""
import bpy

from .operators.fit import DEFAULT_METHOD, METHODS


class MimicSettings(bpy.types.PropertyGroup):
    landmarks_path: bpy.props.StringProperty(
        name="Landmarks", subtype="FILE_PATH",
        description="Landmark JSON file of the active scan")
    method: bpy.props.EnumProperty(
        name="Method", items=[(m.name, m.name, m.description) for m in METHODS.values()],
        default=DEFAULT_METHOD, description="Fitting method")
    subdivisions: bpy.props.IntProperty(
        name="Subdivisions", min=0, max=3, default=0,
        description="Loop subdivision level of the fitted head (0 keeps the template's vertices)")
    landmark_axes: bpy.props.EnumProperty(
        name="Landmark axes",
        items=[("AUTO", "Auto", "Use whichever of the two conventions puts the landmarks on the scan"),
               ("AS_IS", "As in the mesh", "The file's coordinates are the mesh's own"),
               ("Y_UP", "Y up", "The file is Y-up and the mesh was converted to Blender's Z-up on import")],
        default="AUTO", description="How the landmark file's axes relate to the scan mesh")
