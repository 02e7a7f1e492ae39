"""Presets of the Fit panel (Blender's own preset menu: pick one, or add your own with +).

The add-on ships three, copied into the user's preset folder the first time it registers (never
over a file of the same name, which may be the user's edit):
- Scan quick look: the default method at the template's own level, to check a scan in seconds;
- Scan detailed: the same at subdivision level 2, for the final head;
- Stylised character: `nicp`, without the morphable model of real people, whose prior would
  pull a character's proportions toward a human's.
"""

import shutil
from pathlib import Path

import bpy
from bl_operators.presets import AddPresetBase
from bl_ui.utils import PresetPanel

SUBDIR = "mimic/fit"
SHIPPED = Path(__file__).resolve().parent / "presets" / "fit"


def install_shipped() -> None:
    """Copies the shipped presets into the user's preset folder where they are missing."""
    try:
        target = Path(bpy.utils.user_resource("SCRIPTS", path=f"presets/{SUBDIR}", create=True))
        for preset in SHIPPED.glob("*.py"):
            if not (target / preset.name).exists():
                shutil.copyfile(preset, target / preset.name)
    except OSError as e:  # a read-only profile: the menu still offers the user's own
        print(f"Mimic: the fit presets were not installed ({e})")


class MIMIC_PT_fit_presets(PresetPanel, bpy.types.Panel):
    bl_label = "Fit Presets"
    preset_subdir = SUBDIR
    preset_operator = "script.execute_preset"
    preset_add_operator = "mimic.fit_preset_add"


class MIMIC_OT_fit_preset_add(AddPresetBase, bpy.types.Operator):
    """Save the Fit panel's method and level as a preset, or remove the chosen one"""

    bl_idname = "mimic.fit_preset_add"
    bl_label = "Add Fit Preset"
    preset_menu = "MIMIC_PT_fit_presets"
    preset_defines = ["settings = bpy.context.scene.mimic"]
    preset_values = ["settings.method", "settings.subdivisions"]
    preset_subdir = SUBDIR
