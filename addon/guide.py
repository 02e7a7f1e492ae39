"""Help in the panels: each panel's header has a ? that shows its steps of the README's guide
("Using Mimic in Blender", shipped inside the add-on) in a popup, with a button that opens the
whole guide."""

import re
from functools import lru_cache
from pathlib import Path

import bpy

GUIDE = Path(__file__).resolve().parent / "README.md"
GUIDE_TITLE = "Using Mimic in Blender"
#: Each panel's steps of the guide, by the start of their headings.
PANEL_STEPS = {
    "scan": ("1.", "2."),
    "fit": ("3.", "4."),
    "expressions": ("5.", "6.", "7.", "8."),
    "analysis": ("9.",),
    "database": ("10.",),
}


def _plain(text: str) -> str:
    """Markdown's marks taken off a paragraph: emphasis, code, links."""
    text = re.sub(r"!\[([^\]]*)\]\([^)]*\)", "", text)
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text)
    return text.replace("**", "").replace("`", "").strip()


@lru_cache(maxsize=1)
def guide_steps(path: Path = GUIDE) -> dict:
    """heading -> its paragraphs (list items each a paragraph), from the guide's section."""
    steps, heading, para, inside = {}, None, [], False

    def flush():
        if heading is not None and para:
            text = _plain(" ".join(para))
            if text:
                steps[heading].append(text)
        para.clear()

    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("## "):
            flush()
            inside, heading = line[3:].strip() == GUIDE_TITLE, None
        elif inside and line.startswith("### "):
            flush()
            heading = line[4:].strip()
            steps[heading] = []
        elif inside and heading is not None:
            if not line.strip() or re.match(r"\s*(?:[-*]|\d+\.)\s", line):
                flush()
            if line.strip():
                para.append(re.sub(r"^\s*(?:[-*]|\d+\.)\s+", "- ", line).strip())
    flush()
    return steps


def panel_steps(panel: str) -> list:
    """[(heading, paragraphs)] of a panel's steps."""
    steps = guide_steps()
    return [
        (heading, paras)
        for start in PANEL_STEPS[panel]
        for heading, paras in steps.items()
        if heading.startswith(start)
    ]


class MIMIC_OT_help(bpy.types.Operator):
    """Show this panel's steps of the guide"""

    bl_idname = "mimic.help"
    bl_label = "Mimic Help"
    bl_options = {"INTERNAL"}

    panel: bpy.props.EnumProperty(
        name="Panel", items=[(k, k.title(), "") for k in PANEL_STEPS], options={"HIDDEN"}
    )
    #: the popup's width at ui_scale 1
    WIDTH = 460

    def invoke(self, context, event):
        return context.window_manager.invoke_popup(self, width=self.WIDTH)

    def execute(self, context):
        return {"FINISHED"}

    def draw(self, context):
        from .ui import wrap_text

        layout = self.layout
        width = (self.WIDTH - 30) * context.preferences.view.ui_scale
        for heading, paras in panel_steps(self.panel):
            col = layout.column(align=True)
            col.label(text=heading, icon="INFO")
            for para in paras:
                for line in wrap_text(para, width):
                    col.label(text=line)
                col.separator()
        layout.operator("wm.path_open", text="Open the Whole Guide", icon="HELP").filepath = str(
            GUIDE
        )


def draw_help(layout, panel: str) -> None:
    """The ? of a panel's header."""
    layout.operator("mimic.help", text="", icon="QUESTION", emboss=False).panel = panel
