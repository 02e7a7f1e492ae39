"""The add-on's panels, in the 3D view's sidebar under "Mimic"."""
import bpy

from . import landmark_objects


class VIEW3D_PT_mimic_fit(bpy.types.Panel):
    bl_label = "Fit Template"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Mimic"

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
        layout.operator("mimic.fit_template", icon="MOD_SHRINKWRAP")
        layout.operator("mimic.add_generic_head", icon="USER")


class VIEW3D_PT_mimic_landmarks(bpy.types.Panel):
    bl_label = "Landmarks"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Mimic"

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
