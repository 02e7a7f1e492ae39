"""Landmarks in Blender: one empty per landmark, parented to its scan, named
"<scan>:<landmark>" and carrying the landmark's exact name in the custom property
`mimic_landmark`. Positions are in the scan mesh's own coordinates (the empties' local space).
"""

import bpy
import numpy as np
from mathutils import Matrix, Vector

from .operators import Landmarks
from .operators.errors import InputError

PROPERTY = "mimic_landmark"
UNITS_PROPERTY = "mimic_landmark_units"
AXES_PROPERTY = "mimic_landmark_axes"


def landmark_empties(scan):
    """The scan's landmark empties, in name order of creation (children with the property)."""
    return [c for c in scan.children if c.type == "EMPTY" and PROPERTY in c]


def landmarks_of(scan) -> Landmarks:
    """The scan's landmark empties as Landmarks in the scan mesh's coordinates."""
    empties = landmark_empties(scan)
    if not empties:
        raise InputError(
            f"{scan.name!r} has no landmark empties; import a landmark file or "
            "place landmarks first"
        )
    names = [e[PROPERTY] for e in empties]
    positions = np.array([list(e.matrix_parent_inverse @ e.location) for e in empties])
    return Landmarks(names, positions.reshape(-1, 3), scan.get(UNITS_PROPERTY, "unknown"))


def _new_empty(scan, name: str, position, anatomy: str = ""):
    e = bpy.data.objects.new(f"{scan.name}:{name}", None)
    e.empty_display_type = "SPHERE"
    # About 0.4% of the scan's size, in its own units.
    e.empty_display_size = 0.004 * max(scan.dimensions) / max(max(scan.scale), 1e-12)
    e[PROPERTY] = name
    if anatomy:
        e["mimic_anatomy"] = anatomy
    for collection in scan.users_collection or [bpy.context.scene.collection]:
        collection.objects.link(e)
    e.parent = scan
    e.matrix_parent_inverse = Matrix.Identity(4)
    e.location = Vector(position)
    return e


def set_landmark(scan, name: str, position, anatomy: str = ""):
    """Creates or moves the scan's empty for landmark `name` to `position` (scan coordinates)."""
    for e in landmark_empties(scan):
        if e[PROPERTY] == name:
            e.location = Vector(position)
            return e
    return _new_empty(scan, name, position, anatomy)


def remove_landmarks(scan) -> None:
    for e in landmark_empties(scan):
        bpy.data.objects.remove(e)


def replace_landmarks(scan, landmarks: Landmarks, anatomy: dict | None = None) -> list:
    """The scan's landmark empties become exactly `landmarks` (scan coordinates). Nothing is
    changed if creating them fails."""
    old = landmark_empties(scan)
    made = []
    try:
        for name, p in zip(landmarks.names, landmarks.positions):
            made.append(_new_empty(scan, name, p, (anatomy or {}).get(name, "")))
    except Exception:
        for e in made:
            bpy.data.objects.remove(e)
        raise
    for e in old:
        bpy.data.objects.remove(e)
    scan[UNITS_PROPERTY] = landmarks.units
    return made
