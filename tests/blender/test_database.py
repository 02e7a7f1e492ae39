"""The Database panel's operator: a small database batch run from Blender in a child Python,
its results added to the scene as people with shape keys and analysis colours, a rerun that
redoes nothing, and a database that cannot be read refused with the scene unchanged."""

import json
import shutil

import bpy
import numpy as np
import pytest
from conftest import SCANS, scene_state

SMALL = [("S1", "neutral"), ("S1", "big_smile"), ("S2", "neutral"), ("S2", "big_smile")]


@pytest.fixture
def database(tmp_path):
    db = tmp_path / "db"
    for person, expression in SMALL:
        (db / person).mkdir(parents=True, exist_ok=True)
        (db / person / f"{expression}.ply.xz").symlink_to(SCANS / f"{person}_{expression}.ply.xz")
        shutil.copy(
            SCANS / f"{person}_{expression}_landmarks.json",
            db / person / f"{expression}_landmarks.json",
        )
    return db


def _remove_database_collections():
    for c in list(bpy.data.collections):
        bpy.data.collections.remove(c)


def test_run_database_adds_every_person_with_keys_and_maps(database, tmp_path):
    settings = bpy.context.scene.mimic
    assert not bpy.ops.mimic.run_batch.poll()  # no folders chosen yet
    settings.database_path = str(database)
    settings.database_out = str(tmp_path / "out")
    settings.database_figures = False
    assert bpy.ops.mimic.run_batch.poll()
    try:
        assert bpy.ops.mimic.run_batch() == {"FINISHED"}
        doc = json.loads((tmp_path / "out" / "database.json").read_text())
        assert {r["status"] for r in doc["items"]} == {"done"} and doc["counts"]["ran"] == 11
        root = bpy.data.collections["Mimic database"]
        assert sorted(c.name for c in root.children) == ["S1", "S2"]
        s1 = bpy.data.objects["S1_neutral"]
        assert s1["mimic_person"] == "S1" and s1["mimic_template"] == "ict_skin"
        keys = [k.name for k in s1.data.shape_keys.key_blocks]
        assert keys == ["Basis", "big_smile", "big_smile from S2"]
        smile = np.empty(len(s1.data.vertices) * 3, np.float32)
        s1.data.shape_keys.key_blocks["big_smile"].data.foreach_get("co", smile)
        rest = np.empty_like(smile)
        s1.data.vertices.foreach_get("co", rest)
        moved = np.linalg.norm((smile - rest).reshape(-1, 3), axis=1)
        assert moved.max() > 5.0 and np.median(moved) < 1.5  # the mouth moves, the back not
        attrs = s1.data.color_attributes
        assert "mimic_quadrants_xy_big_smile" in attrs and "mimic_orientation_yz_big_smile" in attrs
        assert attrs.active_color.name == "mimic_quadrants_xy_big_smile"
        s2 = bpy.data.objects["S2_neutral"]
        assert s2.location.x > s1.location.x  # side by side, not stacked
        # Run again: nothing is redone, and the people are added once more for a new scene.
        _remove_database_collections()
        for obj in list(bpy.data.objects):
            bpy.data.objects.remove(obj)
        assert bpy.ops.mimic.run_batch() == {"FINISHED"}
        doc = json.loads((tmp_path / "out" / "database.json").read_text())
        assert doc["counts"]["ran"] == 0 and doc["counts"]["up_to_date"] == 11
    finally:
        _remove_database_collections()


def test_a_database_that_cannot_be_read_is_refused_and_the_scene_kept(tmp_path):
    (tmp_path / "db").mkdir()
    (tmp_path / "db" / "database.csv").write_text("person,expression,scan\n")
    settings = bpy.context.scene.mimic
    settings.database_path = str(tmp_path / "db")
    settings.database_out = str(tmp_path / "out")
    before = scene_state()
    with pytest.raises(RuntimeError, match="no column landmarks"):
        bpy.ops.mimic.run_batch()
    assert scene_state() == before
    assert "Mimic database" not in bpy.data.collections
    assert not (tmp_path / "out").exists()
