"""The panels' help (their steps of the README's guide) and the Fit panel's presets."""

from pathlib import Path

import bpy
import pytest
from conftest import ROOT


def test_every_panel_has_its_steps_of_the_guide_with_their_pictures():
    import re

    from mimic import guide

    for panel in guide.PANEL_STEPS:
        steps = guide.panel_steps(panel)
        assert len(steps) == len(guide.PANEL_STEPS[panel]), panel
        for heading, paras in steps:
            assert paras and all("**" not in p and "`" not in p for p in paras), heading
    # The guide the add-on ships is the README, and every picture it shows is in the repository.
    assert guide.GUIDE.read_text() == (ROOT / "README.md").read_text()
    pictures = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", (ROOT / "README.md").read_text())
    assert len([p for p in pictures if p.startswith("docs/guide/")]) >= 10
    assert all((ROOT / p).is_file() for p in pictures)


def test_the_shipped_presets_are_installed_and_set_the_fit():
    from mimic import presets

    folder = Path(bpy.utils.user_resource("SCRIPTS", path=f"presets/{presets.SUBDIR}"))
    names = sorted(p.name for p in folder.glob("*.py"))
    assert {"Scan_detailed.py", "Scan_quick_look.py", "Stylised_character.py"} <= set(names)
    settings = bpy.context.scene.mimic
    assert bpy.ops.script.execute_preset(
        filepath=str(folder / "Stylised_character.py"), menu_idname="MIMIC_PT_fit_presets"
    ) == {"FINISHED"}
    assert (settings.method, settings.subdivisions) == ("nicp", 1)
    bpy.ops.script.execute_preset(
        filepath=str(folder / "Scan_detailed.py"), menu_idname="MIMIC_PT_fit_presets"
    )
    assert (settings.method, settings.subdivisions) == ("model", 2)


@pytest.mark.parametrize(
    "panel_class, panel",
    [
        ("VIEW3D_PT_mimic_landmarks", "scan"),
        ("VIEW3D_PT_mimic_fit", "fit"),
        ("VIEW3D_PT_mimic_expressions", "expressions"),
        ("VIEW3D_PT_mimic_analysis", "analysis"),
        ("VIEW3D_PT_mimic_database", "database"),
    ],
)
def test_each_panel_header_offers_its_help(panel_class, panel):
    from types import SimpleNamespace

    from mimic import ui

    class Layout:
        emboss = None

        def __init__(self):
            self.items = []

        def operator(self, idname, **kw):
            props = SimpleNamespace()
            self.items.append((idname, props))
            return props

        def popover(self, panel, **kw):
            self.items.append(("popover", panel))

    layout = Layout()
    getattr(ui, panel_class).draw_header_preset(SimpleNamespace(layout=layout), bpy.context)
    helps = [props.panel for idname, props in layout.items if idname == "mimic.help"]
    assert helps == [panel]
    if panel == "fit":
        assert ("popover", "MIMIC_PT_fit_presets") in layout.items
