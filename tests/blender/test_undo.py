"""Undo needs a window: these run under Xvfb (see run_in_blender.py), not with -b."""

import bpy
import pytest
from conftest import landmarks_path, scan_object, scene_state


@pytest.mark.window
def test_undo_takes_the_fit_back_and_redo_restores_it():
    scan_object("S1_neutral")
    bpy.context.scene.mimic.landmarks_path = landmarks_path("S1_neutral")
    bpy.ops.ed.undo_push(message="scan loaded")
    before = scene_state()
    assert bpy.ops.mimic.fit_template() == {"FINISHED"}
    bpy.ops.ed.undo_push(message="after fit")
    after = scene_state()
    assert "S1_neutral fitted" in after["objects"]
    bpy.ops.ed.undo()
    assert scene_state() == before
    bpy.ops.ed.redo()
    assert scene_state() == after
