"""Takes the screenshots of the README's "Using Mimic in Blender", by doing each step in a real
Blender window at the sidebar's default width, the way an artist would (Blender's own PLY
importer, the panels' operators, the placement mode driven by clicks):

    tools/guide_screenshots docs/guide          (runs Blender under Xvfb)

S1's big smile goes onto O1 (a person outside the morphable model, with the skin's colour),
then O1's scan colour is baked onto their head. Each step waits for Blender to redraw before it
is shot.
"""

import lzma
import math
import os
import sys
import tempfile
from pathlib import Path

import bpy
from bpy_extras import view3d_utils
from mathutils import Vector

ROOT = Path(__file__).resolve().parents[1]
OUT = Path(sys.argv[sys.argv.index("--") + 1]).resolve()
SCANS, PEOPLE = ROOT / "data" / "scans", ROOT / "data" / "people"
TMP = Path(tempfile.mkdtemp(prefix="mimic-guide-"))


def log(*args):
    print("guide:", *args, flush=True)


def window_area(kind="VIEW_3D"):
    win = bpy.context.window_manager.windows[0]
    area = next(a for a in win.screen.areas if a.type == kind)
    region = next(r for r in area.regions if r.type == "WINDOW")
    return win, area, region


def override(kind="VIEW_3D", region_type="WINDOW"):
    win, area, _ = window_area(kind)
    region = next(r for r in area.regions if r.type == region_type)
    return bpy.context.temp_override(window=win, area=area, region=region)


def import_scan(path, name):
    """The scan as an artist brings it in: File > Import > Stanford PLY, then turned upright
    (the shared scans are Y up) and scaled from millimetres to Blender's metres."""
    ply = TMP / f"{name}.ply"
    ply.write_bytes(lzma.decompress(path.read_bytes()))
    for o in bpy.context.selected_objects:
        o.select_set(False)
    bpy.ops.import_mesh.ply(filepath=str(ply))
    scan = bpy.context.active_object
    scan.name = name
    scan.rotation_euler = (math.radians(90), 0.0, 0.0)
    scan.scale = (0.001, 0.001, 0.001)
    bpy.context.view_layer.update()
    return scan


def select(active, *others, show=True):
    for o in bpy.context.selected_objects:
        o.select_set(False)
    for o in (active, *others):
        if show:
            o.hide_set(False)
        o.select_set(True)
    bpy.context.view_layer.objects.active = active


def only_show(*objects):
    keep = set(objects)
    for o in bpy.context.view_layer.objects:
        if o.type == "MESH" or o.type == "EMPTY":
            o.hide_set(o not in keep and o.parent not in keep)


def frame(*objects, view="FRONT"):
    select(*objects)
    with override():
        bpy.ops.view3d.view_axis(type=view)
        bpy.ops.view3d.view_selected()


def sidebar(scroll_to=0):
    """The sidebar open on Mimic's tab, to be scrolled down `scroll_to` wheel steps once it has
    been drawn (scroll_sidebar, before the shot)."""
    win, area, _ = window_area()
    space = area.spaces.active
    space.show_region_ui = True
    space.clip_start, space.clip_end = 0.001, 1000.0
    ui = next(r for r in area.regions if r.type == "UI")
    if hasattr(ui, "active_panel_category"):  # Blender 4.x
        ui.active_panel_category = "Mimic"
    elif not STATE.get("tab"):
        # Blender 3.4: click the tab (Item, Tool, View, then Mimic, down the sidebar's edge).
        x, y = ui.x + ui.width - 10, ui.y + ui.height - 180
        win.event_simulate(type="LEFTMOUSE", value="PRESS", x=x, y=y)
        win.event_simulate(type="LEFTMOUSE", value="RELEASE", x=x, y=y)
        STATE["tab"] = True
    STATE["scroll"] = scroll_to


def scroll_sidebar():
    with override(region_type="UI"):
        for _ in range(60):
            bpy.ops.view2d.scroll_up()
        for _ in range(STATE.pop("scroll", 0)):
            bpy.ops.view2d.scroll_down()


def shoot(name):
    path = OUT / f"{name}.png"
    bpy.ops.screen.screenshot(filepath=str(path))
    try:  # a UI has few colours: a palette of 256 keeps it sharp at a fraction of the size
        from PIL import Image

        Image.open(path).convert("RGB").quantize(256, dither=Image.Dither.NONE).save(
            path, optimize=True
        )
    except ImportError:
        pass
    log("shot", name)


def click_at(world_point):
    """A left click where `world_point` shows in the 3D view."""
    win, area, region = window_area()
    rv3d = area.spaces.active.region_3d
    xy = view3d_utils.location_3d_to_region_2d(region, rv3d, Vector(world_point))
    if xy is None:
        return
    x, y = int(region.x + xy[0]), int(region.y + xy[1])
    win.event_simulate(type="MOUSEMOVE", value="NOTHING", x=x, y=y)
    win.event_simulate(type="LEFTMOUSE", value="PRESS", x=x, y=y)
    win.event_simulate(type="LEFTMOUSE", value="RELEASE", x=x, y=y)


def press(key):
    win = bpy.context.window_manager.windows[0]
    win.event_simulate(type=key, value="PRESS", x=600, y=400)
    win.event_simulate(type=key, value="RELEASE", x=600, y=400)


def landmarks(name):
    from mimic.operators import read_landmarks

    return read_landmarks(SCANS / f"{name}_landmarks.json")


STATE = {}


def step_scan():
    for o in list(bpy.data.objects):
        bpy.data.objects.remove(o)
    bpy.context.view_layer.update()
    settings = bpy.context.scene.mimic
    settings.placement_set = "ibug68"
    scan = import_scan(SCANS / "S1_neutral.ply.xz", "S1_neutral")
    STATE["s1"] = scan
    frame(scan)
    sidebar()
    return "01_scan"


def step_place():
    scan = STATE["s1"]
    bpy.context.scene.mimic.placement_mirror = True
    with override():
        bpy.ops.mimic.place_landmarks("INVOKE_DEFAULT")
    lm = landmarks("S1_neutral")
    STATE["clicks"] = [scan.matrix_world @ Vector(p) for p in lm.positions[:9]]
    return None


def step_clicks():
    for p in STATE.pop("clicks", []):
        click_at(p)
    return "02_place"


def step_fit():
    press("ESC")  # the placement is undone: the file's landmarks are imported instead
    scan = STATE["s1"]
    select(scan)
    with override():
        bpy.ops.mimic.import_landmarks(filepath=str(SCANS / "S1_neutral_landmarks.json"))
        bpy.ops.mimic.fit_template("EXEC_DEFAULT")
    head = bpy.data.objects["S1_neutral fitted"]
    only_show(head)
    frame(head)
    return "03_fit"


def step_help():
    win, area, region = window_area()
    ui = next(r for r in area.regions if r.type == "UI")
    win.event_simulate(type="MOUSEMOVE", value="NOTHING", x=ui.x - 460, y=ui.y + ui.height - 40)
    with override(region_type="UI"):
        bpy.ops.mimic.help("INVOKE_DEFAULT", panel="fit")
    return "03_help"


def step_expression():
    press("ESC")
    smile = import_scan(SCANS / "S1_big_smile.ply.xz", "S1_big_smile")
    select(smile)
    settings = bpy.context.scene.mimic
    settings.neutral_object = bpy.data.objects["S1_neutral fitted"]
    with override():
        bpy.ops.mimic.import_landmarks(filepath=str(SCANS / "S1_big_smile_landmarks.json"))
        bpy.ops.mimic.fit_template("EXEC_DEFAULT")
    settings.neutral_object = None
    head = bpy.data.objects["S1_big_smile fitted"]
    only_show(head)
    frame(head)
    return "04_expression"


def step_key():
    neutral = bpy.data.objects["S1_neutral fitted"]
    smile = bpy.data.objects["S1_big_smile fitted"]
    select(neutral, smile)
    with override():
        bpy.ops.mimic.add_expression_key()
    neutral.data.shape_keys.key_blocks["big_smile"].value = 1.0
    only_show(neutral)
    frame(neutral)
    select(neutral)
    props = window_area("PROPERTIES")[1]
    props.spaces.active.context = "DATA"
    sidebar(scroll_to=20)
    return "05_shape_key"


def step_clone():
    o1 = import_scan(PEOPLE / "O1_neutral.ply.xz", "O1_neutral")
    select(o1)
    with override():
        bpy.ops.mimic.import_landmarks(filepath=str(PEOPLE / "O1_neutral_landmarks.json"))
        bpy.ops.mimic.fit_template("EXEC_DEFAULT")
    target = bpy.data.objects["O1_neutral fitted"]
    source = bpy.data.objects["S1_neutral fitted"]
    source.active_shape_key_index = source.data.shape_keys.key_blocks.find("big_smile")
    select(target, source)
    with override():
        bpy.ops.mimic.clone_expression()
    for shading in (window_area()[1].spaces.active.shading,):
        shading.color_type = "MATERIAL"
    only_show(target)
    frame(target)
    select(target)
    sidebar(scroll_to=20)
    return "06_clone"


def step_animate():
    target = bpy.data.objects["O1_neutral fitted"]
    key = target.data.shape_keys.key_blocks["big_smile from S1"]
    scene = bpy.context.scene
    for f, v in ((1, 0.0), (24, 1.0), (48, 0.0)):
        key.value = v
        key.keyframe_insert("value", frame=f)
    scene.frame_set(12)
    select(target)
    with override():
        bpy.ops.view3d.view_axis(type="FRONT")
        bpy.ops.view3d.view_orbit(angle=math.radians(30), type="ORBITRIGHT")
    return "07_animate"


def step_bake():
    target = bpy.data.objects["O1_neutral fitted"]
    scan = bpy.data.objects["O1_neutral"]
    select(target, scan)
    with override():
        bpy.ops.mimic.bake_scan_colour(size="1024")
    only_show(target)
    select(target)
    sidebar()
    return "08_bake"


def step_analysis():
    neutral = bpy.data.objects["S1_neutral fitted"]
    smile = bpy.data.objects["S1_big_smile fitted"]
    neutral.data.shape_keys.key_blocks["big_smile"].value = 0.0
    select(neutral, smile)
    with override():
        bpy.ops.mimic.analyse_expression()
    only_show(neutral)
    frame(neutral)
    select(neutral, smile, show=False)
    sidebar(scroll_to=32)
    return "09_analysis"


def step_database():
    settings = bpy.context.scene.mimic
    settings.database_path = str(SCANS) + os.sep
    settings.database_out = str(TMP / "database") + os.sep
    sidebar(scroll_to=60)
    return "10_database"


STEPS = [
    step_scan,
    step_place,
    step_clicks,
    step_fit,
    step_help,
    step_expression,
    step_key,
    step_clone,
    step_animate,
    step_bake,
    step_analysis,
    step_database,
]


def run():
    if not STEPS:
        log("done")
        os._exit(0)
    step = STEPS.pop(0)
    try:
        shot = step()
    except Exception as e:  # noqa: BLE001 - a tool: say what failed and stop
        import traceback

        traceback.print_exc()
        log("failed at", step.__name__, e)
        os._exit(1)
    if shot:
        bpy.app.timers.register(lambda: shoot_then_continue(shot), first_interval=1.5)
    else:
        bpy.app.timers.register(run, first_interval=1.0)
    return None


def shoot_then_continue(name):
    if "scroll" in STATE:
        scroll_sidebar()
        bpy.app.timers.register(lambda: shoot_then_continue(name), first_interval=0.7)
        return None
    shoot(name)
    bpy.app.timers.register(run, first_interval=0.5)
    return None


OUT.mkdir(parents=True, exist_ok=True)
# The Database panel starts closed; the last picture shows it open, as a click on it would.
_database = bpy.types.VIEW3D_PT_mimic_database
bpy.utils.unregister_class(_database)
_database.bl_options = set()
bpy.utils.register_class(_database)
bpy.app.timers.register(run, first_interval=2.0)
