"""The "Fit template to scan" operator in Blender, against the pipeline it wraps."""

import json

import bpy
import numpy as np
import pytest
from conftest import SCANS, landmarks_path, mesh_vertices, scan_object, scene_state
from mathutils import Matrix


def test_addon_registers_its_operator_panel_and_settings():
    assert hasattr(bpy.types, "MIMIC_OT_fit_template")
    assert hasattr(bpy.types, "VIEW3D_PT_mimic_fit")
    assert bpy.context.scene.mimic.method == "model"
    assert bpy.context.scene.mimic.subdivisions == 0


def test_fit_creates_the_head_over_the_scan(mimic_addon):
    matrix = (
        Matrix.Translation((0.3, -0.2, 1.0)) @ Matrix.Rotation(0.4, 4, "Z") @ Matrix.Scale(0.001, 4)
    )
    scan = scan_object("S2_neutral", matrix=matrix)
    bpy.context.scene.mimic.landmarks_path = landmarks_path("S2_neutral")
    assert bpy.ops.mimic.fit_template() == {"FINISHED"}
    fitted = bpy.data.objects["S2_neutral fitted"]
    assert bpy.context.view_layer.objects.active == fitted and fitted.select_get()
    assert len(fitted.data.vertices) == 11248
    assert all(len(p.vertices) == 3 for p in fitted.data.polygons[:100])
    assert np.allclose(np.array(fitted.matrix_world), np.array(scan.matrix_world))
    assert fitted.users_collection[0] == scan.users_collection[0]
    # The same numbers as the pipeline (float32 in Blender).
    ops = mimic_addon.operators
    mesh = ops.read_mesh(SCANS / "S2_neutral.ply.xz")
    expected = ops.fit(mesh, ops.read_landmarks(landmarks_path("S2_neutral"))).vertices_in("scan")
    assert np.abs(mesh_vertices(fitted) - expected).max() < 1e-4
    # The template's UV layout, its two UDIM tiles packed side by side.
    from mimic.blender_mesh import corner_uv

    uv = corner_uv(fitted)
    t = ops.load_template()
    assert np.abs(uv * [2, 1] - t.corner_uv).max() < 1e-6
    assert tuple(fitted["mimic_uv_tiles"]) == (2, 1)
    info = json.loads(fitted["mimic_fit"])
    assert info["landmark_axes"] == "AS_IS" and info["outliers"] == []
    assert info["quality"]["flipped_triangles"] == 0
    # The command line's verdict, from the same report.
    assert info["verdict"]["ok"] and info["verdict"]["summary"].startswith("fitted well")
    assert info["verdict"]["figures"]["landmark_median_mm"] < 1.5
    # The model method, with what it found: a neutral face, so no expression near full (the
    # strongest is eyeWide at 0.27).
    assert info["method"] == "model" and info["model"]["name"] == "ICT-FaceKit light"
    assert max(info["model"]["expressions"].values(), default=0.0) < 0.6


def test_fit_error_is_a_colour_attribute(mimic_addon):
    scan_object("S1_neutral")
    bpy.context.scene.mimic.landmarks_path = landmarks_path("S1_neutral")
    assert bpy.ops.mimic.fit_template() == {"FINISHED"}
    me = bpy.data.objects["S1_neutral fitted"].data
    colours = me.color_attributes["fit_error"]
    assert colours.domain == "POINT" and colours.data_type == "FLOAT_COLOR"
    assert me.color_attributes.active_color.name == "fit_error"
    rgba = np.empty(len(me.vertices) * 4, np.float32)
    colours.data.foreach_get("color", rgba)
    rgba = rgba.reshape(-1, 4)
    d = np.empty(len(me.vertices), np.float32)
    me.attributes["fit_error_distance"].data.foreach_get("value", d)
    # Most of the face lies on the scan (blue); the back of the head has no scan (grey, -1).
    on_scan = (d >= 0) & (d < 0.05)
    assert on_scan.sum() > 5000
    assert np.all(rgba[on_scan, 2] > rgba[on_scan, 0])
    assert np.all(np.isclose(rgba[d < 0, :3], 0.5))


def test_a_scan_converted_to_z_up_is_recognised(mimic_addon):
    scan_object("S3_small_smile", convert_y_up=True)
    bpy.context.scene.mimic.landmarks_path = landmarks_path("S3_small_smile")
    bpy.context.scene.mimic.subdivisions = 1
    assert bpy.ops.mimic.fit_template() == {"FINISHED"}
    fitted = bpy.data.objects["S3_small_smile fitted"]
    assert len(fitted.data.vertices) == 44786
    assert json.loads(fitted["mimic_fit"])["landmark_axes"] == "Y_UP"
    # The fitted face sits on the scan: the template's nose-tip vertex is near the picked nose tip
    # (Loop subdivision moves it slightly off the landmark it interpolated).
    from mimic.blender_mesh import y_up_to_z_up

    lm = mimic_addon.operators.read_landmarks(landmarks_path("S3_small_smile"))
    nose = y_up_to_z_up(lm.positions[[30]])[0]
    tip = mimic_addon.operators.load_template().landmark_corners[30, 0]
    assert np.linalg.norm(mesh_vertices(fitted)[tip] - nose) < 1.5


def _expect_failure(message):
    before = scene_state()
    with pytest.raises(RuntimeError, match=message):
        bpy.ops.mimic.fit_template()
    assert scene_state() == before


def test_failures_leave_the_scene_as_it_was(tmp_path):
    scan_object("S1_big_smile")
    _expect_failure("choose the scan's landmark file first")
    bpy.context.scene.mimic.landmarks_path = str(tmp_path / "missing.json")
    _expect_failure("no landmark file")
    doc = json.loads(open(landmarks_path("S1_big_smile")).read())
    for p in doc["landmarks"]:
        p["position"] = [x / 1000 for x in p["position"]]
    (tmp_path / "metres.json").write_text(json.dumps(doc))
    bpy.context.scene.mimic.landmarks_path = str(tmp_path / "metres.json")
    _expect_failure("the landmarks do not lie on this mesh")
    doc = json.loads(open(landmarks_path("S1_big_smile")).read())
    doc["landmarks"] = doc["landmarks"][30:32]
    (tmp_path / "two.json").write_text(json.dumps(doc))
    bpy.context.scene.mimic.landmarks_path = str(tmp_path / "two.json")
    _expect_failure("registration needs at least 4 landmarks that are not all in one plane, got 2")
    assert "S1_big_smile fitted" not in bpy.data.objects


def test_the_operator_needs_a_mesh():
    empty = bpy.data.objects.new("Empty", None)
    bpy.context.scene.collection.objects.link(empty)
    bpy.context.view_layer.objects.active = empty
    assert not bpy.ops.mimic.fit_template.poll()


def test_a_head_mimic_made_is_refused_as_a_scan():
    scan_object("S1_neutral")
    bpy.context.scene.mimic.landmarks_path = landmarks_path("S1_neutral")
    assert bpy.ops.mimic.fit_template() == {"FINISHED"}
    fitted = bpy.data.objects["S1_neutral fitted"]
    _expect_failure(
        "'S1_neutral fitted' is a fitted head, not a scan: select the scan you imported"
    )
    fitted.pop("mimic_fit")  # the generic head carries its template, but no fit
    _expect_failure("'S1_neutral fitted' is the generic head, not a scan")


def test_the_fit_s_settings_are_the_operator_s_own_for_redo():
    scan_object("S2_small_smile")
    bpy.context.scene.mimic.landmarks_path = landmarks_path("S2_small_smile")
    assert bpy.ops.mimic.fit_template(method="nicp", landmark_set="ibug68") == {"FINISHED"}
    info = json.loads(bpy.data.objects["S2_small_smile fitted"]["mimic_fit"])
    assert info["method"] == "nicp" and len(info["landmarks_used"]) == 68
    # Unset, they come from the panel's settings, as a script expects.
    scan_object("S1_neutral")
    bpy.context.scene.mimic.landmarks_path = landmarks_path("S1_neutral")
    bpy.context.scene.mimic.method = "thesis"
    assert bpy.ops.mimic.fit_template() == {"FINISHED"}
    assert json.loads(bpy.data.objects["S1_neutral fitted"]["mimic_fit"])["method"] == "thesis"


def test_the_fit_error_is_shown_in_the_viewport_and_can_be_turned_off():
    scan_object("S3_neutral")
    bpy.context.scene.mimic.landmarks_path = landmarks_path("S3_neutral")
    assert bpy.ops.mimic.fit_template() == {"FINISHED"}
    shadings = [
        a.spaces.active.shading
        for screen in bpy.data.screens
        for a in screen.areas
        if a.type == "VIEW_3D"
    ]
    assert shadings and all(s.color_type == "VERTEX" for s in shadings)
    fitted = bpy.data.objects["S3_neutral fitted"]
    assert fitted.data.color_attributes.active_color.name == "fit_error"
    assert json.loads(fitted["mimic_fit"])["error_full_scale_mm"] == 2.0
    assert bpy.ops.mimic.fit_error_shading(show=False) == {"FINISHED"}
    assert all(s.color_type == "MATERIAL" for s in shadings)
    bpy.context.view_layer.objects.active = bpy.data.objects["S3_neutral"]
    assert not bpy.ops.mimic.fit_error_shading.poll()  # the scan has no fit error


def test_landmark_names_the_template_does_not_know_are_named(tmp_path):
    scan_object("S1_neutral")
    doc = json.loads(open(landmarks_path("S1_neutral")).read())
    for k, p in enumerate(doc["landmarks"]):
        p["name"] = f"p{k}"
    (tmp_path / "renamed.json").write_text(json.dumps(doc))
    bpy.context.scene.mimic.landmarks_path = str(tmp_path / "renamed.json")
    _expect_failure(r"none of the 68 landmark names of the file \('p0', 'p1', 'p2', ...\) is one")


def test_the_template_is_chosen_from_the_installed_ones():
    import mimic

    settings = bpy.context.scene.mimic
    items = [i[0] for i in mimic.properties._template_choices(settings, bpy.context)]
    assert items == [*mimic.operators.template.available_templates(), "CUSTOM"]
    assert settings.template_choice == "ict_skin" == settings.template
    settings.template_choice = "mediapipe_face"
    assert settings.template == "mediapipe_face"
    settings.template_choice = "CUSTOM"  # the folder field, as it was
    assert settings.template == "mediapipe_face"
