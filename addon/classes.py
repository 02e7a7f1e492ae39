"""Registers the add-on's classes and its scene settings."""

import bpy

from . import (
    analysis_ops,
    bake_ops,
    database_ops,
    expression_ops,
    guide,
    ops,
    presets,
    properties,
    ui,
)

classes = (
    properties.MimicSettings,
    ops.MIMIC_OT_fit_template,
    ops.MIMIC_OT_fit_error_shading,
    ops.MIMIC_OT_add_generic_head,
    ops.MIMIC_OT_import_landmarks,
    ops.MIMIC_OT_export_landmarks,
    ops.MIMIC_OT_place_landmarks,
    ops.MIMIC_OT_import_head,
    bake_ops.MIMIC_OT_bake_scan_colour,
    expression_ops.MIMIC_OT_add_expression_key,
    expression_ops.MIMIC_OT_clone_expression,
    expression_ops.MIMIC_OT_exchange_expressions,
    expression_ops.MIMIC_OT_add_arkit_keys,
    expression_ops.MIMIC_OT_transfer_to_character,
    analysis_ops.MIMIC_OT_analyse_expression,
    analysis_ops.MIMIC_OT_motion_arrows,
    database_ops.MIMIC_OT_run_batch,
    guide.MIMIC_OT_help,
    presets.MIMIC_PT_fit_presets,
    presets.MIMIC_OT_fit_preset_add,
    ui.VIEW3D_PT_mimic_landmarks,
    ui.VIEW3D_PT_mimic_fit,
    ui.VIEW3D_PT_mimic_expressions,
    ui.VIEW3D_PT_mimic_analysis,
    ui.VIEW3D_PT_mimic_database,
)


def register():
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.Scene.mimic = bpy.props.PointerProperty(type=properties.MimicSettings)
    presets.install_shipped()
    # Who a head is and what it shows, stored in the object's "mimic_person" and
    # "mimic_expression" properties (set from the file or the fit, editable in the panel).
    bpy.types.Object.mimic_person = bpy.props.StringProperty(
        name="Person", description="Whose head this is; keys and clones are named by it"
    )
    bpy.types.Object.mimic_expression = bpy.props.StringProperty(
        name="Expression", description="What this head shows: neutral, big_smile, ..."
    )


def unregister():
    del bpy.types.Object.mimic_expression
    del bpy.types.Object.mimic_person
    del bpy.types.Scene.mimic
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
