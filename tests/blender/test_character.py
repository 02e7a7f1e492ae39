"""Transfer to Character: shape keys of a fitted head carried onto a mesh of another topology
(here a person's own scan stands in for the artist's character)."""

import bpy
import numpy as np
import pytest
from conftest import SCANS, mesh_vertices, scan_object, scene_state


def _fit_with_smile(character):
    """S2's true head over the 'character' (S2's scan), as a fit of it, with the true big smile
    as a shape key."""
    from mimic import blender_mesh, shape_keys
    from mimic.operators import load_template

    t = load_template()
    truth = np.load(SCANS / "S2_neutral_truth.npz")
    rotation = truth["scan_from_model"][:3, :3]
    rotation = rotation / np.cbrt(np.linalg.det(rotation))
    smile = np.load(SCANS / "expression_truth.npz")["S2_big_smile_mv"] @ rotation.T
    head = blender_mesh.new_mesh_object(
        "character fitted",
        truth["skin"],
        t.faces,
        bpy.context.scene.collection,
        character.matrix_world.copy(),
    )
    head["mimic_template"] = t.name
    writer = shape_keys.KeyWriter()
    writer.add(head, "big_smile from S1", truth["skin"] + smile, {"kind": "clone"}, slider_max=2)
    writer.commit()
    return head, smile


def test_the_fit_s_keys_move_the_character_s_own_vertices():
    from mathutils import Matrix

    character = scan_object("S2_neutral", matrix=Matrix.Rotation(0.3, 4, "Z"))
    character.name = "Character"
    head, smile = _fit_with_smile(character)
    head.select_set(True)
    character.select_set(True)
    bpy.context.view_layer.objects.active = character
    assert bpy.ops.mimic.transfer_to_character() == {"FINISHED"}
    block = character.data.shape_keys.key_blocks["big_smile from S1"]
    assert block.slider_max == 2.0 and block.value == 0.0
    rest = mesh_vertices(character)
    from mimic.blender_mesh import coordinates

    moved = coordinates(block.data) - rest
    peak = np.linalg.norm(smile, axis=1).max()
    assert np.linalg.norm(moved, axis=1).max() == pytest.approx(peak, rel=0.1)
    # Much of the scan stands still (the back, the forehead); the mouth moves.
    assert np.median(np.linalg.norm(moved, axis=1)) < 0.5
    # A second run replaces the key rather than adding another.
    head.active_shape_key_index = 1
    assert bpy.ops.mimic.transfer_to_character(only_active=True) == {"FINISHED"}
    assert len(character.data.shape_keys.key_blocks) == 2


def test_what_cannot_be_transferred_is_refused_and_the_scene_is_kept():
    character = scan_object("S2_neutral")
    head, _ = _fit_with_smile(character)
    head.select_set(True)
    bpy.context.view_layer.objects.active = character
    # The fit far from the character.
    head.location = (500.0, 0.0, 0.0)
    before = scene_state()
    with pytest.raises(RuntimeError, match="no vertex of the character lies within 4 mm"):
        bpy.ops.mimic.transfer_to_character()
    head.location = (0.0, 0.0, 0.0)
    # A fit without keys.
    head.shape_key_clear()
    with pytest.raises(RuntimeError, match="has no shape key to transfer: clone"):
        bpy.ops.mimic.transfer_to_character()
    assert scene_state() == before and character.data.shape_keys is None
    # The fitted head active instead of the character: greyed, saying why.
    bpy.context.view_layer.objects.active = head
    assert not bpy.ops.mimic.transfer_to_character.poll()
