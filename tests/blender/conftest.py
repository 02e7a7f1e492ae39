"""Fixtures of the Blender tier: a clean scene before each test, and shipped scans as objects."""

import sys
from pathlib import Path

import bpy
import pytest

ROOT = Path(__file__).resolve().parents[2]
SCANS = ROOT / "data" / "scans"


def pytest_configure(config):
    config.addinivalue_line("markers", "window: needs a Blender window (undo); run under Xvfb")


@pytest.fixture(autouse=True)
def clean_scene():
    """Removes every object and mesh and resets the add-on's settings."""
    for collection in (bpy.data.objects, bpy.data.meshes, bpy.data.materials):
        for item in list(collection):
            collection.remove(item)
    settings = bpy.context.scene.mimic
    for prop in settings.bl_rna.properties:
        if prop.identifier != "rna_type":
            settings.property_unset(prop.identifier)
    yield


@pytest.fixture
def mimic_addon():
    return sys.modules["mimic"]


def scan_object(name, convert_y_up=False, matrix=None):
    """The shipped scan `name` as a new mesh object (optionally converted to Z-up the way Blender's
    OBJ importer converts a Y-up file), made active and selected."""
    import mimic
    from mimic import blender_mesh

    mesh = mimic.operators.read_mesh(SCANS / f"{name}.ply.xz")
    v = blender_mesh.y_up_to_z_up(mesh.vertices) if convert_y_up else mesh.vertices
    obj = blender_mesh.new_mesh_object(name, v, mesh.faces, bpy.context.scene.collection)
    if matrix is not None:
        obj.matrix_world = matrix
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    return obj


def landmarks_path(name):
    return str(SCANS / f"{name}_landmarks.json")


def mesh_vertices(obj):
    from mimic.blender_mesh import coordinates

    return coordinates(obj.data.vertices)


def scene_state():
    """What a failed operator must leave exactly as it was."""
    return {
        "objects": sorted(o.name for o in bpy.data.objects),
        "meshes": sorted(m.name for m in bpy.data.meshes),
        "vertices": {
            o.name: mesh_vertices(o).tobytes() for o in bpy.data.objects if o.type == "MESH"
        },
        "active": bpy.context.view_layer.objects.active.name
        if bpy.context.view_layer.objects.active
        else None,
    }
