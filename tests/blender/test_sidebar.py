"""Every text of Mimic's sidebar panels fits the width its row gets at the sidebar's default
width: each panel's draw() runs on a layout that records what it is asked to draw, and each
label, button text and field label is measured with the UI font (blf, at the current ui_scale)
against its share of the row.

The layout rules the panels keep, and the test holds them to: a text field, a menu or an
object field shows no label beside it (the label goes on its own line above), a row shares its
width equally among its items, a box takes its padding off both sides."""

import json

import blf
import bpy
import pytest
from conftest import landmarks_path, scan_object

#: What the sidebar takes off its width before the panels' content: the tab column, the panel's
#: margins and the scroll bar (read off a screenshot at ui_scale 1).
SIDEBAR_CHROME = 56
#: The sidebar's default width at ui_scale 1, as a new 3D view opens it.
DEFAULT_WIDTH = 229
ICON = 20  # a UI unit
BUTTON_PADDING = 12  # the text margins inside a button, both sides
LABEL_PADDING = 4
BOX_PADDING = 12
CHECKBOX = 20


def _font(scale):
    size = bpy.context.preferences.ui_styles[0].widget.points * scale
    try:
        blf.size(0, size)
    except TypeError:  # Blender 3.4 wants the dpi
        blf.size(0, size, 72)


def text_width(text: str, scale: float) -> float:
    _font(scale)
    return blf.dimensions(0, text)[0]


class Recorder:
    """A stand-in for bpy.types.UILayout that records each text with the width it gets."""

    def __init__(self, width, found, scale, row=None):
        self.width, self.found, self.scale, self._row = width, found, scale, row
        self.enabled = self.active = True
        self.alert = False
        self.use_property_split = self.use_property_decorate = False

    # containers
    def column(self, **_):
        return Recorder(self.width, self.found, self.scale)

    def row(self, **_):
        row = []
        self.found.append(("row", row))
        return Recorder(self.width, self.found, self.scale, row)

    def box(self):
        return Recorder(self.width - BOX_PADDING * self.scale, self.found, self.scale)

    def split(self, factor=0.5, **_):
        return self.row()

    def separator(self, **_):
        pass

    # items
    def _item(self, kind, text, icon, padding):
        need = (
            text_width(text, self.scale)
            + (ICON * self.scale if icon and icon != "NONE" else 0)
            + padding * self.scale
        )
        entry = {"kind": kind, "text": text, "need": need, "width": self.width}
        if self._row is not None:
            self._row.append(entry)
        else:
            self.found.append(("item", entry))

    def label(self, text="", icon="NONE", **_):
        self._item("label", text, icon, LABEL_PADDING)

    def operator(self, idname, text=None, icon="NONE", **_):
        if text is None:
            category, name = idname.split(".")
            text = getattr(getattr(bpy.ops, category), name).get_rna_type().name
        self._item("button", text, icon, BUTTON_PADDING)

        class Properties:  # the panel may set the operator's properties
            pass

        return Properties()

    def prop(self, data, name, text=None, icon="NONE", expand=False, **_):
        rna = data.bl_rna.properties[name]
        label = rna.name if text is None else text
        if rna.type in ("STRING", "ENUM", "POINTER") and label and not expand:
            self._item("inline label", label, "NONE", 0)
            self.found.append(("rule", f"{name!r} shows its label {label!r} beside the field"))
        if rna.type == "ENUM":
            items = [i.name for i in rna.enum_items] or [str(getattr(data, name))]
            if expand:
                row = self.row()
                for item in items:
                    row._item("button", item, "NONE", BUTTON_PADDING)
            else:  # the menu shows the chosen item: any of them must fit
                self._item(
                    "menu",
                    max(items, key=lambda t: text_width(t, 1.0)),
                    icon,
                    BUTTON_PADDING + ICON,
                )
        elif rna.type in ("INT", "FLOAT"):
            self._item("slider", f"{label} {getattr(data, name)}", icon, BUTTON_PADDING)
        elif rna.type == "BOOLEAN":
            self._item("checkbox", label, icon, LABEL_PADDING + CHECKBOX)


def overflows(found):
    """The texts that do not fit, and the broken rules, as readable lines."""
    bad = []
    for kind, what in found:
        if kind == "rule":
            bad.append(what)
            continue
        items = what if kind == "row" else [what]
        for item in items:
            share = item["width"] / max(len(items), 1)
            if item["need"] > share + 0.5:
                bad.append(
                    f"{item['kind']} {item['text']!r} needs {item['need']:.0f} px of {share:.0f}"
                )
    return bad


def mimic_panels():
    return [
        cls
        for cls in bpy.types.Panel.__subclasses__()
        if getattr(cls, "bl_category", "") == "Mimic"
    ]


def draw_all(width, scale):
    """Every Mimic panel drawn on recorders; {panel label: what did not fit}."""
    out = {}
    for cls in mimic_panels():
        found = []

        class Fake:
            layout = Recorder(width, found, scale)

        cls.draw(Fake(), bpy.context)
        out[cls.bl_label] = overflows(found)
    return out


def sidebar_width():
    """The content width of the 3D view's sidebar at its default width and the current scale."""
    scale = bpy.context.preferences.view.ui_scale
    return DEFAULT_WIDTH * scale - SIDEBAR_CHROME * scale, scale


@pytest.fixture
def states(tmp_path):
    """The scene in the states the panels draw differently: nothing selected, a scan with its
    landmark file, and a fitted head with its verdict."""

    def empty():
        bpy.context.view_layer.objects.active = None

    def scan():
        scan_object("S1_neutral")
        bpy.context.scene.mimic.landmarks_path = landmarks_path("S1_neutral")

    def fitted():
        scan()
        assert bpy.ops.mimic.fit_template() == {"FINISHED"}
        head = bpy.context.active_object
        info = json.loads(head["mimic_fit"])
        info["verdict"]["ok"] = False
        info["verdict"]["problems"] = [
            "the fit is 6.9 mm off the scan: the 3 landmarks do not fix the head's pose; place "
            "at least 4, spread over the face"
        ]
        info["outliers"] = ["ibug68_30"]
        head["mimic_fit"] = json.dumps(info)
        planes = {"quadrants": [0.31, 0.27, 0.06, 0.05, 0.31], "mean_mm": 2.25, "p95_mm": 9.1}
        head["mimic_analysis"] = json.dumps(
            {
                "expression": "small_smile",
                "region": "depressor_anguli_oris_L",
                "shown": "mimic_length_horizontal_yz",
                "length_scale_mm": 11.7,
                "min_motion_mm": 0.5,
                "planes": {"xy": planes, "yz": planes},
            }
        )

    return {"nothing selected": empty, "a scan": scan, "a fitted head": fitted}


def test_no_text_of_the_sidebar_is_cut_at_its_default_width(states):
    width, scale = sidebar_width()
    problems = {}
    for state, make in states.items():
        make()
        for panel, bad in draw_all(width, scale).items():
            if bad:
                problems[f"{panel}, {state}"] = bad
    assert not problems, json.dumps(problems, indent=1)


def test_the_check_finds_a_label_made_too_long(states, monkeypatch):
    states["a scan"]()
    ui = bpy.types.VIEW3D_PT_mimic_landmarks
    draw = ui.draw

    def longer(self, context):
        draw(self, context)
        self.layout.label(text="Landmarks placed on the scan by hand, in millimetres")
        self.layout.prop(context.scene.mimic, "landmark_source")

    monkeypatch.setattr(ui, "draw", longer)
    width, scale = sidebar_width()
    bad = draw_all(width, scale)["1 Scan and Landmarks"]
    assert any(
        "label 'Landmarks placed on the scan by hand, in millimetres' needs" in b for b in bad
    )
    assert any(
        "'landmark_source' shows its label 'Landmarks from' beside the field" in b for b in bad
    )


@pytest.mark.window
def test_the_sidebar_opens_at_the_width_the_check_assumes():
    window = bpy.context.window_manager.windows[0]
    area = next(a for a in window.screen.areas if a.type == "VIEW_3D")
    area.spaces.active.show_region_ui = True
    bpy.ops.wm.redraw_timer(type="DRAW_WIN_SWAP", iterations=1)
    region = next(r for r in area.regions if r.type == "UI")
    scale = bpy.context.preferences.view.ui_scale
    assert abs(region.width - DEFAULT_WIDTH * scale) <= 2, region.width


def test_a_greyed_button_says_why():
    """Each Mimic operator that can be greyed out gives the reason (poll_message_set), which
    Blender shows in its tooltip."""
    bpy.context.view_layer.objects.active = None
    for name in (
        "fit_template",
        "add_expression_key",
        "clone_expression",
        "exchange_expressions",
        "analyse_expression",
        "export_landmarks",
        "import_landmarks",
        "fit_error_shading",
    ):
        op = getattr(bpy.ops.mimic, name)
        assert not op.poll(), name
        cls = getattr(bpy.types, op.idname())
        messages = []
        original = cls.poll_message_set
        try:
            cls.poll_message_set = classmethod(lambda c, m, *a, found=messages: found.append(m))
            cls.poll(bpy.context)
        finally:
            cls.poll_message_set = original
        assert messages and messages[0][0].isupper(), (name, messages)
