"""The add-on's panels, in the 3D view's sidebar under "Mimic"."""
import bpy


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
        layout.prop(settings, "landmarks_path")
        layout.prop(settings, "landmark_axes")
        layout.prop(settings, "method")
        layout.prop(settings, "subdivisions")
        layout.operator("mimic.fit_template", icon="MOD_SHRINKWRAP")
