"""Bake Scan Colour in Blender: a coloured scan imported by Blender's own PLY importer, baked onto
its person's head; a texture read through the scan's UV map; and the refusals."""

import json
import lzma

import bpy
import numpy as np
import pytest
from conftest import ROOT, scene_state

PEOPLE = ROOT / "data" / "people"


def _import_ply(path):
    """The scan as Blender's own PLY importer of this version makes it (3.4: a corner colour
    attribute of bytes; 4.x: a point colour attribute of floats)."""
    if bpy.app.version >= (4, 0, 0):
        bpy.ops.wm.ply_import(filepath=str(path))
    else:
        bpy.ops.import_mesh.ply(filepath=str(path))
    return bpy.context.active_object


def _true_head(scan, name="O1_neutral head"):
    """O1's true neutral head (its truth file's skin, in the scan's frame) as a head Mimic made:
    the template's mesh and UV map, the template and the scan recorded."""
    from mimic import blender_mesh
    from mimic.operators import load_template

    t = load_template()
    skin = np.load(PEOPLE / "O1_neutral_truth.npz")["skin"]
    head = blender_mesh.new_mesh_object(
        name, skin, t.faces, bpy.context.scene.collection, scan.matrix_world.copy(), t.corner_uv
    )
    head["mimic_template"] = t.name
    head["mimic_fit"] = json.dumps({"scan": scan.name, "mm_per_unit": 1.0})
    return head, t


@pytest.fixture
def o1_scan(tmp_path):
    path = tmp_path / "O1_neutral.ply"
    path.write_bytes(lzma.decompress((PEOPLE / "O1_neutral.ply.xz").read_bytes()))
    return _import_ply(path)


def test_a_coloured_scan_bakes_onto_its_head_s_uv_map(o1_scan):
    from mimic.operators import read_mesh
    from mimic.operators._native import core

    head, t = _true_head(o1_scan)
    bpy.context.view_layer.objects.active = head
    head.select_set(True)
    assert bpy.ops.mimic.bake_scan_colour(size="512") == {"FINISHED"}
    image = bpy.data.images[f"{head.name} colour"]
    assert tuple(image.size) == (1024, 512) and image.packed_file is not None
    mat = head.data.materials[0]
    nodes = mat.node_tree.nodes
    tex = next(n for n in nodes if n.type == "TEX_IMAGE")
    assert tex.image == image
    assert tex.outputs["Color"].links[0].to_socket.name == "Base Color"
    # The UV map packs the template's two UDIM tiles side by side, as the image holds them.
    assert tuple(head["mimic_uv_tiles"]) == (2, 1)
    assert tex.inputs["Vector"].links[0].from_node.type == "UVMAP"
    # At each vertex's texel, the colour of the scan point at that vertex.
    pixels = np.empty(1024 * 512 * 4, np.float32)
    image.pixels.foreach_get(pixels)
    pixels = pixels.reshape(512, 1024, 4)
    uv = np.zeros((t.num_vertices, 2))
    uv[t.faces.ravel()] = t.corner_uv.reshape(-1, 2)
    px = np.clip((uv * 512).astype(int), 0, [1023, 511])
    baked = pixels[px[:, 1], px[:, 0], :3]
    scan = read_mesh(PEOPLE / "O1_neutral.ply.xz")
    skin = np.load(PEOPLE / "O1_neutral_truth.npz")["skin"]
    idx, dist = core.KdTree(scan.vertices).nearest(skin)
    on_scan = np.asarray(dist) < 0.5
    error = np.abs(baked - scan.colours[np.asarray(idx)] / 255.0).max(axis=1)[on_scan]
    assert np.median(error) < 0.02


def test_a_scan_s_texture_is_read_through_its_uv_map():
    """A flat 'scan' whose image is a red ramp in u, its UVs mirrored; a flat 'head' over it
    with its own UVs: the bake is the ramp mirrored back."""
    from mimic import blender_mesh

    square = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float) * 100.0
    faces = np.array([[0, 1, 2], [0, 2, 3]])
    uv = square[faces][:, :, :2] / 100.0
    mirrored = uv.copy()
    mirrored[:, :, 0] = 1.0 - mirrored[:, :, 0]
    col = bpy.context.scene.collection
    scan = blender_mesh.new_mesh_object("flat scan", square, faces, col, corner_uv=mirrored)
    ramp = bpy.data.images.new("ramp", 64, 64, alpha=False)
    px = np.zeros((64, 64, 4), np.float32)
    px[:, :, 0] = ((np.arange(64) + 0.5) / 64)[None, :]
    px[:, :, 3] = 1.0
    ramp.pixels.foreach_set(px.ravel())
    mat = bpy.data.materials.new("scan skin")
    mat.use_nodes = True
    node = mat.node_tree.nodes.new("ShaderNodeTexImage")
    node.image = ramp
    bsdf = next(n for n in mat.node_tree.nodes if n.type == "BSDF_PRINCIPLED")
    mat.node_tree.links.new(node.outputs["Color"], bsdf.inputs["Base Color"])
    scan.data.materials.append(mat)
    head = blender_mesh.new_mesh_object("flat head", square + [0, 0, 0.5], faces, col, None, uv)
    head["mimic_template"] = "flat"
    scan.select_set(True)
    head.select_set(True)
    bpy.context.view_layer.objects.active = head
    assert bpy.ops.mimic.bake_scan_colour(size="256") == {"FINISHED"}
    out = np.empty(256 * 256 * 4, np.float32)
    bpy.data.images["flat head colour"].pixels.foreach_get(out)
    red = out.reshape(256, 256, 4)[128, 16:-16, 0]
    expected = 1.0 - (np.arange(256) + 0.5)[16:-16] / 256
    # Both images are stored in bytes: within half a step of 1/255 each.
    assert np.abs(red - expected).max() < 1.05 / 255


def test_what_cannot_be_baked_is_refused_and_the_scene_is_kept(o1_scan):
    from mimic import blender_mesh

    head, _ = _true_head(o1_scan)
    # A scan without colour.
    plain = blender_mesh.new_mesh_object(
        "plain scan",
        np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float),
        np.array([[0, 1, 2]]),
        bpy.context.scene.collection,
    )
    for o in bpy.context.view_layer.objects:
        o.select_set(False)
    plain.select_set(True)
    head.select_set(True)
    bpy.context.view_layer.objects.active = head
    before = scene_state()
    images = len(bpy.data.images)
    with pytest.raises(RuntimeError, match="plain scan has no colour to bake"):
        bpy.ops.mimic.bake_scan_colour()
    # The head's own scan, but the head moved off it.
    plain.select_set(False)
    o1_scan.select_set(True)
    head.location = (80.0, 80.0, 0.0)
    with pytest.raises(RuntimeError, match="lies within 3 mm of O1_neutral: is it this head's"):
        bpy.ops.mimic.bake_scan_colour(size="256")
    head.location = (0.0, 0.0, 0.0)
    # Two scans selected.
    plain.select_set(True)
    with pytest.raises(RuntimeError, match="2 scans are selected"):
        bpy.ops.mimic.bake_scan_colour()
    assert scene_state() == before and len(bpy.data.images) == images
    assert not head.data.materials
    # A mesh that is not a head is greyed, saying why.
    bpy.context.view_layer.objects.active = plain
    assert not bpy.ops.mimic.bake_scan_colour.poll()


def test_an_expression_fitted_from_its_neutral_follows_the_skin_by_its_colour(tmp_path):
    """O1's coloured scans imported by Blender's importer: the big smile fitted from the fitted
    neutral follows the skin by the colour of both scans, as the pipeline's fit with the
    neutral's scan does."""
    from mimic import blender_mesh
    from mimic.operators import FitOptions, fit, read_landmarks, read_mesh

    paths = {}
    for name in ("O1_neutral", "O1_big_smile"):
        paths[name] = tmp_path / f"{name}.ply"
        paths[name].write_bytes(lzma.decompress((PEOPLE / f"{name}.ply.xz").read_bytes()))
    neutral_scan = _import_ply(paths["O1_neutral"])
    settings = bpy.context.scene.mimic
    settings.landmark_source = "FILE"
    settings.landmarks_path = str(PEOPLE / "O1_neutral_landmarks.json")
    assert bpy.ops.mimic.fit_template() == {"FINISHED"}
    neutral = bpy.data.objects[f"{neutral_scan.name} fitted"]
    smile_scan = _import_ply(paths["O1_big_smile"])
    settings.landmarks_path = str(PEOPLE / "O1_big_smile_landmarks.json")
    settings.neutral_object = neutral
    assert bpy.ops.mimic.fit_template() == {"FINISHED"}
    smile = bpy.data.objects[f"{smile_scan.name} fitted"]
    info = json.loads(smile["mimic_fit"])
    assert info["colour_from"] == neutral_scan.name
    assert info["tracks"]["followed"] > 2000
    # The pipeline's fit of the same scans, the neutral's scan given.
    expected = fit(
        read_mesh(PEOPLE / "O1_big_smile.ply.xz"),
        read_landmarks(PEOPLE / "O1_big_smile_landmarks.json"),
        options=FitOptions(
            neutral=blender_mesh.coordinates(neutral.data.vertices),
            neutral_scan=read_mesh(PEOPLE / "O1_neutral.ply.xz"),
        ),
    )
    assert len(expected.tracks.vertices) == pytest.approx(info["tracks"]["followed"], rel=0.02)
    got = blender_mesh.coordinates(smile.data.vertices)
    assert np.median(np.linalg.norm(got - expected.vertices_in("scan"), axis=1)) < 0.01
