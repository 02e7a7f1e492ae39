"""The add-on's panels, in the 3D view's sidebar under "Mimic"."""

import bpy

from . import landmark_objects, shape_keys
from .guide import draw_help


class _MimicPanel:
    """Where every Mimic panel sits: the 3D view's sidebar, tab "Mimic"."""

    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Mimic"


def _is_scan(obj) -> bool:
    return obj is not None and obj.type == "MESH" and not obj.get(shape_keys.TEMPLATE_PROPERTY)


class VIEW3D_PT_mimic_landmarks(_MimicPanel, bpy.types.Panel):
    bl_label = "1 Scan and Landmarks"

    def draw_header_preset(self, context):
        draw_help(self.layout, "scan")

    def draw(self, context):
        layout = self.layout
        settings = context.scene.mimic
        obj = context.active_object
        if _is_scan(obj):
            count = len(landmark_objects.landmark_empties(obj))
            layout.label(text=obj.name, icon="MESH_DATA")
            layout.label(text=f"{count} landmarks placed on it")
        else:
            layout.label(text="Select the scan mesh", icon="INFO")
        row = layout.row(align=True)
        row.operator("mimic.import_landmarks", text="Import", icon="IMPORT")
        row.operator("mimic.export_landmarks", text="Export", icon="EXPORT")
        col = layout.column()
        col.label(text="Place the set:")
        col.prop(settings, "placement_set", text="")
        col.prop(settings, "placement_mirror", text="Mirror Left and Right")
        col.operator("mimic.place_landmarks", text="Place Landmarks", icon="PIVOT_CURSOR")
        col = layout.column(align=True)
        col.operator("mimic.add_generic_head", text="Add Generic Head", icon="USER")
        col.operator("mimic.import_head", text="Import Fitted Heads", icon="IMPORT")


def error_legend(full_scale_mm: float):
    """What each colour of fit_error means (operators.quality.error_colours's stops)."""
    return (
        ("blue: on the scan", "COLORSET_04_VEC"),
        (
            f"green {full_scale_mm / 3:.1f}, yellow {2 * full_scale_mm / 3:.1f} mm",
            "COLORSET_03_VEC",
        ),
        (f"red: {full_scale_mm:g} mm or more", "COLORSET_01_VEC"),
        ("grey: no scan there", "COLORSET_13_VEC"),
    )


class VIEW3D_PT_mimic_fit(_MimicPanel, bpy.types.Panel):
    bl_label = "2 Fit"

    def draw_header_preset(self, context):
        from .presets import MIMIC_PT_fit_presets

        MIMIC_PT_fit_presets.draw_panel_header(self.layout)
        draw_help(self.layout, "fit")

    def draw(self, context):
        import json

        layout = self.layout
        settings = context.scene.mimic
        obj = context.active_object
        col = layout.column()
        col.label(text="Template:")
        col.prop(settings, "template_choice", text="")
        if settings.template_choice == "CUSTOM":
            col.prop(settings, "template", text="")
        col.label(text="Landmarks from:")
        col.prop(settings, "landmark_source", text="")
        if settings.landmark_source != "OBJECTS":
            col.prop(settings, "landmarks_path", text="")
            col.label(text="Axes of the file:")
            col.prop(settings, "landmark_axes", text="")
        col.prop(settings, "method", text="")
        col.prop(settings, "subdivisions")
        col.label(text="Expression from neutral:")
        col.prop(settings, "neutral_object", text="")
        layout.operator("mimic.fit_template", text="Fit to Scan", icon="MOD_SHRINKWRAP")
        layout.operator("mimic.bake_scan_colour", icon="TEXTURE")
        try:
            info = json.loads(obj.get("mimic_fit", "")) if obj is not None else None
        except (TypeError, ValueError):
            info = None
        if not info:
            return
        box = layout.box().column(align=True)
        verdict = info.get("verdict") or {}
        good = verdict.get("ok", True)
        box.label(
            text="Fitted well" if good else "Fitted badly", icon="CHECKMARK" if good else "ERROR"
        )
        figures = verdict.get("figures", {})
        if "scan_to_fit_median_mm" in figures:
            box.label(text=f"scan to head: {figures['scan_to_fit_median_mm']:.2f} mm")
        if "fit_to_scan_median_mm" in figures:
            box.label(text=f"head to scan: {figures['fit_to_scan_median_mm']:.2f} mm")
        if "landmark_median_mm" in figures:
            used, median = figures.get("landmarks", 0), figures["landmark_median_mm"]
            box.label(text=f"{used} landmarks: {median:.2f} mm")
        for problem in verdict.get("problems", [])[:3]:
            for line in wrap_text(problem, _box_width(context)):
                box.label(text=line)
        if info.get("outliers"):
            box.label(text=f"left out: {', '.join(info['outliers'])}")
        if "fit_error" in obj.data.color_attributes:
            legend = layout.box().column(align=True)
            legend.label(text="Distance to the scan:")
            for text, icon in error_legend(info.get("error_full_scale_mm", 2.0)):
                legend.label(text=text, icon=icon)
            legend.label(text="Red at the scan's edge is")
            legend.label(text="the edge, not a bad fit.")
            row = layout.row(align=True)
            row.operator(
                "mimic.fit_error_shading", text="Error", icon="SHADING_RENDERED"
            ).show = True
            row.operator("mimic.fit_error_shading", text="Plain", icon="SHADING_SOLID").show = False


#: What the sidebar and a box take off the region's width before a label (tabs, margins,
#: scroll bar, the box's padding), in pixels at ui_scale 1, and the sidebar's default width.
_CHROME = 68
_DEFAULT_SIDEBAR = 229


def _box_width(context) -> float:
    scale = context.preferences.view.ui_scale
    region = context.region
    width = region.width if region is not None and region.type == "UI" else _DEFAULT_SIDEBAR * scale
    return width - _CHROME * scale


def wrap_text(text: str, width_px: float) -> list:
    """`text` in lines that each fit `width_px` in the UI font."""
    import blf

    scale = bpy.context.preferences.view.ui_scale
    size = bpy.context.preferences.ui_styles[0].widget.points * scale
    try:
        blf.size(0, size)
    except TypeError:  # Blender 3.4 wants the dpi
        blf.size(0, size, 72)
    lines, line = [], ""
    for word in text.split():
        candidate = f"{line} {word}".strip()
        if line and blf.dimensions(0, candidate)[0] + 4 * scale > width_px:
            lines.append(line)
            line = word
        else:
            line = candidate
    return lines + [line] if line else lines or [""]


class VIEW3D_PT_mimic_expressions(_MimicPanel, bpy.types.Panel):
    bl_label = "3 Expressions"

    def draw_header_preset(self, context):
        draw_help(self.layout, "expressions")

    def draw(self, context):
        layout = self.layout
        settings = context.scene.mimic
        heads = shape_keys.head_objects(context)
        obj = context.active_object
        if obj is not None and obj.type == "MESH":
            own = shape_keys.own_expressions(obj)
            col = layout.column(align=True)
            col.label(text=obj.name, icon="SHAPEKEY_DATA")
            col.label(text=f"{len(own)} expression{'s' if len(own) != 1 else ''} of their own")
            col = layout.column(align=True)
            col.label(text="Person:")
            col.prop(obj, "mimic_person", text="")
            col.label(text="Shows:")
            col.prop(obj, "mimic_expression", text="")
        else:
            layout.label(text="Select fitted heads")
        col = layout.column(align=True)
        col.operator("mimic.add_expression_key", text="Add as Shape Key", icon="ADD")
        col.label(text="Active: the neutral")
        col.label(text="Selected: the expression")
        layout.label(text="Clone method:")
        layout.prop(settings, "clone_method", text="")
        layout.prop(settings, "clone_intensity")
        op = layout.operator("mimic.clone_expression", icon="DUPLICATE")
        op.method, op.intensity = settings.clone_method, settings.clone_intensity
        op = layout.operator("mimic.exchange_expressions", icon="FILE_REFRESH")
        op.method = settings.clone_method
        layout.operator("mimic.add_arkit_keys", icon="SHAPEKEY_DATA")
        col = layout.column(align=True)
        col.operator("mimic.transfer_to_character", icon="ARMATURE_DATA")
        col.label(text="Active: your character")
        col.label(text="Selected: its fit")
        if len(heads) == 2 and shape_keys.active_key_name(heads[1]) is None:
            layout.label(text="Clone takes the selected head's active shape key", icon="INFO")


class VIEW3D_PT_mimic_analysis(_MimicPanel, bpy.types.Panel):
    bl_label = "4 Analysis"

    def draw_header_preset(self, context):
        draw_help(self.layout, "analysis")

    def draw(self, context):
        import json

        from .analysis_ops import ANALYSIS_PROPERTY, REGION_ITEMS

        layout = self.layout
        settings = context.scene.mimic
        col = layout.column()
        col.label(text="Show:")
        col.prop(settings, "analysis_show", text="")
        col.prop(settings, "analysis_plane", expand=True)
        col.label(text="Region:")
        col.prop(settings, "analysis_region", text="")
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
        region_names = {ident: name for ident, name, _ in REGION_ITEMS}
        box.label(text=region_names.get(record["region"], record["region"].replace("_", " ")))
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
        box.label(text="pale grey: not analysed")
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
    bl_label = "5 Database"
    bl_options = {"DEFAULT_CLOSED"}

    def draw_header_preset(self, context):
        draw_help(self.layout, "database")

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
        layout.label(text="Dask cluster (optional):")
        layout.prop(settings, "database_scheduler", text="")
        layout.prop(settings, "database_figures")
        layout.operator("mimic.run_batch", icon="COMMUNITY")
