"""The add-on's panels, in the 3D view's sidebar under "Mimic"."""
import bpy

from . import landmark_objects, shape_keys


class _MimicPanel:
    """Where every Mimic panel sits: the 3D view's sidebar, tab "Mimic"."""

    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Mimic"


class VIEW3D_PT_mimic_fit(_MimicPanel, bpy.types.Panel):
    bl_label = "Fit Template"

    def draw(self, context):
        layout = self.layout
        settings = context.scene.mimic
        obj = context.active_object
        layout.label(text=f"Scan: {obj.name}" if obj and obj.type == "MESH" else "Select a scan mesh",
                     icon="MESH_DATA")
        layout.prop(settings, "template")
        layout.prop(settings, "landmark_source")
        layout.prop(settings, "landmarks_path")
        layout.prop(settings, "landmark_axes")
        layout.prop(settings, "method")
        layout.prop(settings, "subdivisions")
        layout.prop(settings, "neutral_object")
        layout.operator("mimic.fit_template", icon="MOD_SHRINKWRAP")
        row = layout.row(align=True)
        row.operator("mimic.add_generic_head", icon="USER")
        row.operator("mimic.import_head", icon="IMPORT")


class VIEW3D_PT_mimic_landmarks(_MimicPanel, bpy.types.Panel):
    bl_label = "Landmarks"

    def draw(self, context):
        layout = self.layout
        settings = context.scene.mimic
        obj = context.active_object
        count = len(landmark_objects.landmark_empties(obj)) if obj else 0
        layout.label(text=f"{count} landmarks on {obj.name}" if obj else "No active object")
        row = layout.row(align=True)
        row.operator("mimic.import_landmarks", icon="IMPORT")
        row.operator("mimic.export_landmarks", icon="EXPORT")
        layout.prop(settings, "placement_set")
        layout.operator("mimic.place_landmarks", icon="PIVOT_CURSOR")


class VIEW3D_PT_mimic_expressions(_MimicPanel, bpy.types.Panel):
    bl_label = "Expressions"

    def draw(self, context):
        layout = self.layout
        settings = context.scene.mimic
        heads = shape_keys.head_objects(context)
        obj = context.active_object
        if obj is not None and obj.type == "MESH":
            own = shape_keys.own_expressions(obj)
            layout.label(text=f"{shape_keys.person_name(obj)}: {len(own)} expression"
                              f"{'s' if len(own) != 1 else ''} of their own", icon="SHAPEKEY_DATA")
        else:
            layout.label(text="Select fitted heads")
        col = layout.column(align=True)
        col.operator("mimic.add_expression_key", icon="ADD")
        col.label(text="Active: the neutral; selected: the expression")
        layout.prop(settings, "clone_method")
        layout.prop(settings, "clone_intensity")
        for idname, icon in (("mimic.clone_expression", "DUPLICATE"),
                             ("mimic.exchange_expressions", "FILE_REFRESH")):
            op = layout.operator(idname, icon=icon)
            op.method = settings.clone_method
            op.intensity = settings.clone_intensity
        if len(heads) == 2 and shape_keys.active_key_name(heads[1]) is None:
            layout.label(text="Clone takes the selected head's active shape key", icon="INFO")

