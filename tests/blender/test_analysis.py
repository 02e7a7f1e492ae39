"""The Analysis panel's operators in Blender: a fitted smile analysed into colour attributes on
its neutral, as the command line computes them; a muscle shown alone; the motion as arrows; a
failure that leaves the scene as it was."""

import json

import bpy
import numpy as np
import pytest
from conftest import SCANS, landmarks_path, scene_state

MAPS = ("quadrants", "orientation", "length_absolute", "length_vertical", "length_horizontal")


@pytest.fixture(scope="module")
def head_files(tmp_path_factory):
    from mimic.operators.cli import main

    out = tmp_path_factory.mktemp("heads")
    for name in ("S1_neutral", "S1_big_smile"):
        args = [
            "fit",
            str(SCANS / f"{name}.ply.xz"),
            "-l",
            landmarks_path(name),
            "-o",
            str(out / f"{name}.ply"),
            "-q",
        ]
        if name != "S1_neutral":
            args += ["--neutral", str(out / "S1_neutral.ply")]
        assert main(args) == 0
    return out


def _heads(head_files):
    files = [{"name": "S1_neutral.ply"}, {"name": "S1_big_smile.ply"}]
    assert bpy.ops.mimic.import_head(directory=str(head_files), files=files) == {"FINISHED"}
    neutral, smile = bpy.data.objects["S1_neutral"], bpy.data.objects["S1_big_smile"]
    from mimic.blender_mesh import select_only

    select_only(bpy.context, neutral, smile)
    return neutral, smile


def _colours(obj, name):
    attr = obj.data.color_attributes[name]
    rgba = np.empty(len(obj.data.vertices) * 4, np.float32)
    attr.data.foreach_get("color", rgba)
    return rgba.reshape(-1, 4)


def test_an_analysis_colours_the_neutral_as_the_command_line_computes(head_files):
    neutral, smile = _heads(head_files)
    assert bpy.ops.mimic.analyse_expression(show="orientation", plane="yz") == {"FINISHED"}
    for kind in MAPS:
        for plane in ("xy", "yz"):
            attr = neutral.data.color_attributes[f"mimic_{kind}_{plane}"]
            assert attr.domain == "POINT" and attr.data_type == "FLOAT_COLOR"
    assert neutral.data.color_attributes.active_color.name == "mimic_orientation_yz"
    assert bpy.context.scene.display.shading.color_type == "VERTEX"
    # The same colours as the pipeline's maps, from the files (float32 in Blender).
    from mimic.operators import read_mesh
    from mimic.operators.analysis import analyse_heads, length_scale, maps

    n, s = read_mesh(head_files / "S1_neutral.ply"), read_mesh(head_files / "S1_big_smile.ply")
    a = analyse_heads(n.vertices, s.vertices, neutral_meta=n.meta)
    want = maps(a, length_scale([a]))
    face = a.regions["analysis"]
    for kind in ("quadrants", "length_absolute"):
        got = _colours(neutral, f"mimic_{kind}_xy")[face, :3]
        assert np.abs(got - want[f"colour_{kind}_xy"][face]).max() < 1e-3
    record = json.loads(neutral["mimic_analysis"])
    assert record["expression"] == "big_smile" and record["region"] == "analysis"
    q = record["planes"]["xy"]["quadrants"]
    assert q == pytest.approx(list(a.statistics["analysis"].front.quadrants), abs=1e-9)


def test_one_muscle_alone_and_its_symmetry(head_files):
    neutral, _ = _heads(head_files)
    assert bpy.ops.mimic.analyse_expression(region="zygomaticus_major") == {"FINISHED"}
    record = json.loads(neutral["mimic_analysis"])
    assert 0.5 < record["symmetry"] < 1.0
    # The left zygomaticus pulls up and out: Q1 on the front plane; everything outside grey,
    # and so is the muscle's part no scan sees.
    from mimic.operators import load_template

    t = load_template()
    rgba = _colours(neutral, "mimic_quadrants_xy")
    seen = t.regions["fitted"]
    outside = ~(t.regions["zygomaticus_major_L"] | t.regions["zygomaticus_major_R"]) | ~seen
    assert np.allclose(rgba[outside, :3], 0.78, atol=1e-3)
    left = t.regions["zygomaticus_major_L"] & seen
    blue = np.all(np.abs(rgba[left, :3] - [0.1, 0.25, 0.95]) < 1e-3, axis=1)
    assert blue.mean() > 0.8


def test_the_motion_as_arrows_that_render(head_files):
    neutral, _ = _heads(head_files)
    assert bpy.ops.mimic.motion_arrows(most=300) == {"FINISHED"}
    arrows = next(o for o in bpy.data.objects if o.type == "CURVE")
    assert len(arrows.data.splines) == 300 and arrows.data.bevel_depth > 0
    assert {m.name.split()[-1] for m in arrows.data.materials} == {"Q1", "Q2", "Q3", "Q4"}
    assert arrows.matrix_world == neutral.matrix_world


def test_a_failed_analysis_leaves_the_scene_as_it_was(head_files):
    neutral, smile = _heads(head_files)
    bpy.ops.mesh.primitive_uv_sphere_add()
    sphere = bpy.context.active_object
    from mimic.blender_mesh import select_only

    select_only(bpy.context, neutral, sphere)
    before = scene_state()
    with pytest.raises(RuntimeError, match="Sphere has 482 vertices and S1_neutral 11248"):
        bpy.ops.mimic.analyse_expression()
    assert scene_state() == before and "mimic_quadrants_xy" not in neutral.data.color_attributes
    # Someone else's smile is refused too.
    smile["mimic_person"] = "S2"
    select_only(bpy.context, neutral, smile)
    with pytest.raises(RuntimeError, match="are not the same person"):
        bpy.ops.mimic.analyse_expression()
    assert "mimic_quadrants_xy" not in neutral.data.color_attributes
