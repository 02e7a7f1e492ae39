"""Expressions as shape keys in Blender, end to end: heads fitted on the command line are
imported, a person's smile becomes a shape key, it is cloned onto another person and matches the
command line's clone, survives a save and reload, animates, and failures leave nothing behind."""

import json

import bpy
import numpy as np
import pytest
from conftest import SCANS, landmarks_path, mesh_vertices, scan_object, scene_state

HEADS = ("S1_neutral", "S1_big_smile", "S2_neutral", "S2_small_smile")


@pytest.fixture(scope="module")
def head_files(tmp_path_factory):
    """The heads, fitted by `mimic fit` (expressions from the person's fitted neutral)."""
    from mimic.operators.cli import main

    out = tmp_path_factory.mktemp("heads")
    for name in HEADS:
        person, expression = name.split("_", 1)
        args = [
            "fit",
            str(SCANS / f"{name}.ply.xz"),
            "-l",
            landmarks_path(name),
            "-o",
            str(out / f"{name}.ply"),
            "--frame",
            "scan",
            "-q",
        ]
        if expression != "neutral":
            args += ["--neutral", str(out / f"{person}_neutral.ply")]
        assert main(args) == 0
    return out


def _import(head_files, *names):
    files = [{"name": f"{n}.ply"} for n in names]
    assert bpy.ops.mimic.import_head(directory=str(head_files), files=files) == {"FINISHED"}
    return [bpy.data.objects[n] for n in names]


def _select(active, *others):
    from mimic.blender_mesh import select_only

    select_only(bpy.context, active, *others)


def _key(obj, name):
    from mimic.blender_mesh import coordinates

    return coordinates(obj.data.shape_keys.key_blocks[name].data)


def _z_up(points):
    from mimic.blender_mesh import y_up_to_z_up

    return y_up_to_z_up(points)


def test_import_keeps_the_heads_and_their_template(head_files):
    from mimic.operators import read_mesh

    n, e = _import(head_files, "S1_neutral", "S1_big_smile")
    assert n["mimic_template"] == "ict_skin" and len(n.data.vertices) == 11248
    expected = _z_up(read_mesh(head_files / "S1_neutral.ply").vertices)
    assert np.abs(mesh_vertices(n) - expected).max() < 1e-4
    assert bpy.context.view_layer.objects.active == e


def test_imported_people_stand_side_by_side_and_heads_over_their_scans(head_files):
    from mathutils import Matrix

    s1, s1_smile, s2 = _import(head_files, "S1_neutral", "S1_big_smile", "S2_neutral")
    # A person's heads on one spot; the next person beside them, not overlapping.
    assert tuple(s1.location) == tuple(s1_smile.location) == (0.0, 0.0, 0.0)
    s1_right = mesh_vertices(s1)[:, 0].max() + s1.location.x
    s2_left = mesh_vertices(s2)[:, 0].min() + s2.location.x
    assert s2_left > s1_right
    (s2_smile,) = _import(head_files, "S2_small_smile")
    assert tuple(s2_smile.location) == tuple(s2.location)
    # With the scan in the scene (as Blender's PLY importer leaves it, moved and turned), a head
    # written over its scan lands on it.
    for o in (s1, s1_smile, s2, s2_smile):
        bpy.data.objects.remove(o)
    matrix = Matrix.Translation((10.0, -5.0, 2.0)) @ Matrix.Rotation(0.5, 4, "X")
    scan = scan_object("S1_neutral", matrix=matrix)
    bpy.ops.mimic.import_head(directory=str(head_files), files=[{"name": "S1_neutral.ply"}])
    head = bpy.data.objects["S1_neutral.001"]
    assert np.allclose(np.array(head.matrix_world), np.array(scan.matrix_world))
    from mimic.operators import read_mesh

    expected = read_mesh(head_files / "S1_neutral.ply").vertices
    assert np.abs(mesh_vertices(head) - expected).max() < 1e-4
    assert head["mimic_person"] == "S1" and head.data.uv_layers


def test_shape_key_clone_matches_the_command_line_and_survives_a_reload(head_files, tmp_path):
    from mimic.operators import cli, motion_vectors, read_mesh

    s1, s1_smile, s2 = _import(head_files, "S1_neutral", "S1_big_smile", "S2_neutral")
    # 1. The smile as a shape key of S1, stabilised, at value 0.
    _select(s1, s1_smile)
    assert bpy.ops.mimic.add_expression_key() == {"FINISHED"}
    keys = s1.data.shape_keys.key_blocks
    assert keys.keys() == ["Basis", "big_smile"]
    assert keys["big_smile"].value == 0.0 and keys["big_smile"].relative_key == keys["Basis"]
    mv = motion_vectors(mesh_vertices(s1), mesh_vertices(s1_smile))
    assert np.abs(_key(s1, "big_smile") - (mesh_vertices(s1) + mv.vectors)).max() < 1e-4
    assert json.loads(s1["mimic_shape_keys"])["big_smile"]["kind"] == "expression"
    # 2. Cloned onto S2.
    _select(s2, s1)
    assert bpy.ops.mimic.clone_expression() == {"FINISHED"}
    assert s2.data.shape_keys.key_blocks.keys() == ["Basis", "big_smile from S1"]
    cloned = _key(s2, "big_smile from S1")
    # 3. The same as the command line's clone of the fitted files, within a micrometre: Blender
    # keeps the heads in float32, and the clone's solve carries that rounding a little further.
    out = tmp_path / "clone.ply"
    assert (
        cli.main(
            [
                "clone",
                "--source-neutral",
                str(head_files / "S1_neutral.ply"),
                "--source-expression",
                str(head_files / "S1_big_smile.ply"),
                "--target-neutral",
                str(head_files / "S2_neutral.ply"),
                "--out",
                str(out),
            ]
        )
        == 0
    )
    expected = _z_up(read_mesh(out).vertices)
    assert np.abs(cloned - expected).max() < 1e-3
    assert np.linalg.norm(cloned - mesh_vertices(s2), axis=1).max() > 8.0  # it smiles
    # 4. Saved and reopened, the keys are intact.
    path = str(tmp_path / "heads.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path, load_ui=False)
    s2 = bpy.data.objects["S2_neutral"]
    assert s2.data.shape_keys.key_blocks.keys() == ["Basis", "big_smile from S1"]
    assert np.array_equal(_key(s2, "big_smile from S1"), cloned)
    assert bpy.data.objects["S1_neutral"].data.shape_keys.key_blocks.keys() == [
        "Basis",
        "big_smile",
    ]


def test_a_keyframed_key_moves_the_face(head_files):
    s1, s1_smile = _import(head_files, "S1_neutral", "S1_big_smile")
    _select(s1, s1_smile)
    assert bpy.ops.mimic.add_expression_key() == {"FINISHED"}
    block = s1.data.shape_keys.key_blocks["big_smile"]
    scene = bpy.context.scene
    for frame, value in ((1, 0.0), (11, 1.0)):
        block.value = value
        block.keyframe_insert("value", frame=frame)

    def evaluated():
        scene.frame_set(scene.frame_current)
        from mimic.blender_mesh import coordinates

        evaluated_s1 = s1.evaluated_get(bpy.context.evaluated_depsgraph_get())
        co = coordinates(evaluated_s1.to_mesh().vertices)
        evaluated_s1.to_mesh_clear()
        return co

    basis, smile = _key(s1, "Basis"), _key(s1, "big_smile")
    scene.frame_set(1)
    assert np.abs(evaluated() - basis).max() < 1e-5
    scene.frame_set(6)
    assert np.abs(evaluated() - (basis + 0.5 * (smile - basis))).max() < 1e-3  # eased halfway-ish
    scene.frame_set(11)
    assert np.abs(evaluated() - smile).max() < 1e-5


def test_exchange_all_puts_every_expression_on_every_other_person(head_files):
    s1, s1_smile, s2, s2_smile = _import(head_files, *HEADS)
    _select(s1, s1_smile)
    assert bpy.ops.mimic.add_expression_key() == {"FINISHED"}
    _select(s2, s2_smile)
    assert bpy.ops.mimic.add_expression_key() == {"FINISHED"}
    _select(s1, s2)
    assert bpy.ops.mimic.exchange_expressions(method="transfer") == {"FINISHED"}
    assert s1.data.shape_keys.key_blocks.keys() == ["Basis", "big_smile", "small_smile from S2"]
    assert s2.data.shape_keys.key_blocks.keys() == ["Basis", "small_smile", "big_smile from S1"]
    # The same as cloning one by one; run again, the keys are updated, not doubled.
    first = _key(s2, "big_smile from S1")
    block = s2.data.shape_keys.key_blocks["big_smile from S1"]
    block.value = 0.5  # as an animator set it
    assert bpy.ops.mimic.exchange_expressions(method="transfer") == {"FINISHED"}
    assert len(s2.data.shape_keys.key_blocks) == 3
    # The key holds the whole motion and keeps the value the animator gave it; its slider
    # reaches past 1, to exaggerate.
    block = s2.data.shape_keys.key_blocks["big_smile from S1"]
    assert block.value == 0.5 and block.slider_max == 2.0
    assert np.abs(_key(s2, "big_smile from S1") - first).max() < 1e-6


def test_failures_leave_the_heads_as_they_were(head_files):
    s1, s1_smile, s2 = _import(head_files, "S1_neutral", "S1_big_smile", "S2_neutral")
    # An expression with another topology.
    small = bpy.data.meshes.new("small")
    small.from_pydata([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [], [(0, 1, 2)])
    other = bpy.data.objects.new("other", small)
    bpy.context.scene.collection.objects.link(other)
    _select(s1, other)
    before = scene_state()
    with pytest.raises(RuntimeError, match="'other' has 3 vertices, so it is not a head fitted"):
        bpy.ops.mimic.add_expression_key()
    assert scene_state() == before and s1.data.shape_keys is None
    # Heads fitted to different templates.
    s1_smile["mimic_template"] = "mediapipe_face"
    _select(s1, s1_smile)
    with pytest.raises(RuntimeError, match="different templates"):
        bpy.ops.mimic.add_expression_key()
    assert s1.data.shape_keys is None
    s1_smile["mimic_template"] = "ict_skin"
    # A neutral with a vertex at NaN.
    s1_smile.data.vertices[5].co.x = float("nan")
    with pytest.raises(RuntimeError, match="NaN"):
        bpy.ops.mimic.add_expression_key()
    assert s1.data.shape_keys is None
    # Nothing to exchange, and a clone needs a key to clone.
    _select(s1, s2)
    with pytest.raises(RuntimeError, match="none of the selected heads has an expression"):
        bpy.ops.mimic.exchange_expressions()
    assert not bpy.ops.mimic.clone_expression.poll()
    assert s1.data.shape_keys is None and s2.data.shape_keys is None


def test_fit_from_the_neutral_in_blender(head_files):
    from mimic.operators import read_mesh

    (neutral,) = _import(head_files, "S1_neutral")
    scan = scan_object("S1_big_smile")
    settings = bpy.context.scene.mimic
    settings.landmarks_path = landmarks_path("S1_big_smile")
    settings.neutral_object = neutral
    assert bpy.ops.mimic.fit_template() == {"FINISHED"}
    fitted = bpy.data.objects["S1_big_smile fitted"]
    info = json.loads(fitted["mimic_fit"])
    assert info["from_neutral"] == "S1_neutral"
    # S1's big smile is mouthSmile 1.0 on each side: the model finds it on the neutral.
    assert (
        min(
            info["model"]["expressions"]["mouthSmile_L"],
            info["model"]["expressions"]["mouthSmile_R"],
        )
        > 0.8
    )
    assert fitted["mimic_person"] == "S1"
    # The pipeline's fit from the neutral as Blender holds it (float32, turned Z up: the fit does
    # not depend on the neutral's frame, but rounding to float32 alone moves it by up to 0.3 mm
    # here and there, where a match is accepted or rejected differently).
    from mimic.operators import FitOptions, fit, read_landmarks

    expected = fit(
        read_mesh(SCANS / "S1_big_smile.ply.xz"),
        read_landmarks(landmarks_path("S1_big_smile")),
        options=FitOptions(neutral=mesh_vertices(neutral)),
    ).vertices_in("scan")
    assert np.abs(mesh_vertices(fitted) - expected).max() < 1e-4
    cli = read_mesh(head_files / "S1_big_smile.ply").vertices
    assert np.median(np.linalg.norm(mesh_vertices(fitted) - cli, axis=1)) < 0.02
    _select(scan)
    settings.neutral_object = scan
    before = scene_state()
    with pytest.raises(RuntimeError, match="cannot be fitted from itself"):
        bpy.ops.mimic.fit_template()
    # A neutral that is not a fitted head.
    settings.neutral_object = fitted
    fitted.data.vertices.add(1)
    with pytest.raises(RuntimeError, match="11249 vertices, which is no subdivision"):
        bpy.ops.mimic.fit_template()
    assert sorted(o.name for o in bpy.data.objects) == before["objects"]


@pytest.mark.window
def test_undo_takes_the_shape_keys_back(head_files):
    s1, s1_smile, s2 = _import(head_files, "S1_neutral", "S1_big_smile", "S2_neutral")
    _select(s1, s1_smile)
    bpy.ops.ed.undo_push(message="heads imported")
    assert bpy.ops.mimic.add_expression_key() == {"FINISHED"}
    bpy.ops.ed.undo_push(message="key added")
    _select(bpy.data.objects["S2_neutral"], bpy.data.objects["S1_neutral"])
    assert bpy.ops.mimic.clone_expression() == {"FINISHED"}
    bpy.ops.ed.undo_push(message="key cloned")
    cloned = _key(bpy.data.objects["S2_neutral"], "big_smile from S1")
    bpy.ops.ed.undo()
    assert bpy.data.objects["S2_neutral"].data.shape_keys is None
    assert bpy.data.objects["S1_neutral"].data.shape_keys.key_blocks.keys() == [
        "Basis",
        "big_smile",
    ]
    bpy.ops.ed.undo()
    assert bpy.data.objects["S1_neutral"].data.shape_keys is None
    assert "mimic_shape_keys" not in bpy.data.objects["S1_neutral"]
    bpy.ops.ed.redo()
    bpy.ops.ed.redo()
    assert np.array_equal(_key(bpy.data.objects["S2_neutral"], "big_smile from S1"), cloned)


def test_heads_know_who_they_are_and_wrong_pairs_are_refused(head_files):
    s1, s1_smile, s2, s2_smile = _import(head_files, *HEADS)
    assert (s1["mimic_person"], s1["mimic_expression"]) == ("S1", "neutral")
    assert (s2_smile["mimic_person"], s2_smile["mimic_expression"]) == ("S2", "small_smile")
    refusals = [
        # The neutral and the smile swapped: an inverse smile.
        ((s1_smile, s1), "make the neutral the active object and select the"),
        # Another person's smile on S1's neutral.
        ((s1, s2_smile), "is not S1's: an expression goes on its own person's"),
        # Two neutrals.
        ((s1, s2), r"'S2_neutral' \(S2, neutral\) is a neutral, not an"),
    ]
    for (active, selected), message in refusals:
        _select(active, selected)
        before = scene_state()
        with pytest.raises(RuntimeError, match=message):
            bpy.ops.mimic.add_expression_key()
        assert scene_state() == before and s1.data.shape_keys is None
    # The recorded person, not the object's name, decides: renamed, S2's smile is still S2's.
    s2_smile.name = "S1_small_smile"
    _select(s1, s2_smile)
    with pytest.raises(RuntimeError, match="is not S1's"):
        bpy.ops.mimic.add_expression_key()


def test_one_person_twice_is_refused_and_copies_keep_their_person(head_files):
    s1, s1_smile = _import(head_files, "S1_neutral", "S1_big_smile")
    _select(s1, s1_smile)
    assert bpy.ops.mimic.add_expression_key() == {"FINISHED"}
    (again,) = _import(head_files, "S1_neutral")  # Blender names it S1_neutral.001
    copy = bpy.data.objects["S1_neutral.001"]
    copy.pop("mimic_person")  # as if it came from elsewhere: its name still says S1
    _select(copy, s1)
    with pytest.raises(RuntimeError, match=r"are both S1's: clone onto another person's neutral"):
        bpy.ops.mimic.clone_expression()
    with pytest.raises(RuntimeError, match=r"are both S1's: select each person's neutral once"):
        bpy.ops.mimic.exchange_expressions()
    assert copy.data.shape_keys is None


def test_clones_by_two_methods_stand_side_by_side(head_files):
    s1, s1_smile, s2 = _import(head_files, "S1_neutral", "S1_big_smile", "S2_neutral")
    _select(s1, s1_smile)
    assert bpy.ops.mimic.add_expression_key() == {"FINISHED"}
    _select(s2, s1)
    assert bpy.ops.mimic.clone_expression(method="transfer", intensity=0.8) == {"FINISHED"}
    assert bpy.ops.mimic.clone_expression(method="thesis") == {"FINISHED"}
    keys = s2.data.shape_keys.key_blocks
    assert keys.keys() == ["Basis", "big_smile from S1", "big_smile from S1 (thesis)"]
    assert keys["big_smile from S1"].value == pytest.approx(0.8)
    assert keys["big_smile from S1 (thesis)"].value == 1.0
    assert not np.array_equal(_key(s2, "big_smile from S1"), _key(s2, "big_smile from S1 (thesis)"))


def test_arkit_keys_carry_the_template_s_expressions_onto_the_person(head_files, tmp_path):
    import mimic
    from mimic.operators.arkit import ARKIT_NAMES

    (s1,) = _import(head_files, "S1_neutral")
    _select(s1)
    assert bpy.ops.mimic.add_arkit_keys() == {"FINISHED"}
    keys = s1.data.shape_keys.key_blocks
    assert keys.keys() == ["Basis", *[n for n in ARKIT_NAMES if n != "tongueOut"]]
    assert all(k.value == 0.0 for k in keys)
    corners = mimic.operators.load_template().landmark_corners[:, 0]
    rest = _key(s1, "Basis")
    # Blender's Z is the head's up: the jaw opens down, the left mouth corner smiles up and out.
    chin = _key(s1, "jawOpen")[corners[8]] - rest[corners[8]]
    assert chin[2] < -10.0
    corner = _key(s1, "mouthSmileLeft")[corners[54]] - rest[corners[54]]
    assert corner[2] > 2.0 and corner[0] > 1.0
    other = _key(s1, "mouthSmileLeft")[corners[48]] - rest[corners[48]]
    assert np.linalg.norm(other) < 0.5 * np.linalg.norm(corner)
    # Exported with its shape keys (glTF): the file has them as morph targets, by name.
    path = tmp_path / "s1.glb"
    bpy.ops.export_scene.gltf(filepath=str(path), use_selection=True, export_morph=True)
    data = path.read_bytes()
    length = int.from_bytes(data[12:16], "little")
    doc = json.loads(data[20 : 20 + length])
    (mesh,) = doc["meshes"]
    assert mesh["extras"]["targetNames"] == keys.keys()[1:]
    assert all(len(p["targets"]) == len(keys) - 1 for p in mesh["primitives"])
    if bpy.app.version >= (4, 0, 0):  # Debian's Blender 3.4 cannot import glTF with its NumPy
        bpy.ops.import_scene.gltf(filepath=str(path))
        back = next(o for o in bpy.context.selected_objects if o.type == "MESH")
        assert back.data.shape_keys.key_blocks.keys()[1:] == keys.keys()[1:]
