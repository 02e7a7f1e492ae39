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
        layout.label(
            text=f"Scan: {obj.name}" if obj and obj.type == "MESH" else "Select a scan mesh",
            icon="MESH_DATA",
        )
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
            layout.label(
                text=f"{shape_keys.person_name(obj)}: {len(own)} expression"
                f"{'s' if len(own) != 1 else ''} of their own",
                icon="SHAPEKEY_DATA",
            )
        else:
            layout.label(text="Select fitted heads")
        col = layout.column(align=True)
        col.operator("mimic.add_expression_key", icon="ADD")
        col.label(text="Active: the neutral; selected: the expression")
        layout.prop(settings, "clone_method")
        layout.prop(settings, "clone_intensity")
        for idname, icon in (
            ("mimic.clone_expression", "DUPLICATE"),
            ("mimic.exchange_expressions", "FILE_REFRESH"),
        ):
            op = layout.operator(idname, icon=icon)
            op.method = settings.clone_method
            op.intensity = settings.clone_intensity
        if len(heads) == 2 and shape_keys.active_key_name(heads[1]) is None:
            layout.label(text="Clone takes the selected head's active shape key", icon="INFO")


class VIEW3D_PT_mimic_analysis(_MimicPanel, bpy.types.Panel):
    bl_label = "Analysis"

    def draw(self, context):
        import json

        from .analysis_ops import ANALYSIS_PROPERTY

        layout = self.layout
        settings = context.scene.mimic
        col = layout.column()
        col.prop(settings, "analysis_show")
        col.prop(settings, "analysis_plane", expand=True)
        col.prop(settings, "analysis_region")
        op = layout.operator("mimic.analyse_expression", icon="ORIENTATION_VIEW")
        op.show, op.plane, op.region = (
            settings.analysis_show,
            settings.analysis_plane,
            settings.analysis_region,
        )
        arrows = layout.operator("mimic.motion_arrows", icon="FORWARD")
        arrows.region = settings.analysis_region
        col = layout.column(align=True)
        col.label(text="Active: the neutral", icon="INFO")
        col.label(text="Selected: its expression")
        obj = context.active_object
        try:
            record = json.loads(obj.get(ANALYSIS_PROPERTY, "")) if obj is not None else None
        except (TypeError, ValueError):
            record = None
        if not record:
            return
        box = layout.box().column(align=True)
        box.label(text=record["expression"].replace("_", " "))
        box.label(text=record["region"].replace("_", " "))
        shown = record["shown"]
        if "quadrants" in shown:
            box.label(text="Q1 blue, Q2 red")
            box.label(text="Q3 green, Q4 black")
            box.label(text=f"grey: still (< {record['min_motion_mm']:g} mm)")
        elif "orientation" in shown:
            box.label(text="red: sideways")
            box.label(text="yellow: up or down")
        else:
            box.label(text="yellow: 0 mm")
            box.label(text=f"red: {record['length_scale_mm']:.1f} mm")
        for plane, figures in record["planes"].items():
            q = figures["quadrants"]
            box.separator()
            box.label(text=f"{'front' if plane == 'xy' else 'side'}: Q1 {q[0]:.2f}, Q2 {q[1]:.2f}")
            box.label(text=f"Q3 {q[2]:.2f}, Q4 {q[3]:.2f}")
            box.label(text=f"still {q[4]:.2f}, {figures['mean_mm']:.1f} mm")
        if record.get("symmetry") is not None:
            box.separator()
            box.label(text=f"symmetry {record['symmetry']:.2f}")


class VIEW3D_PT_mimic_database(_MimicPanel, bpy.types.Panel):
    bl_label = "Database"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        settings = context.scene.mimic
        col = layout.column()
        col.label(text="Scans and landmarks:")
        col.prop(settings, "database_path", text="")
        col.label(text="Write into:")
        col.prop(settings, "database_out", text="")
        row = layout.row(align=True)
        row.prop(settings, "database_jobs")
        row.prop(settings, "database_subdivisions", text="Level")
        layout.prop(settings, "database_scheduler")
        layout.prop(settings, "database_figures")
        layout.operator("mimic.run_batch", icon="COMMUNITY")
