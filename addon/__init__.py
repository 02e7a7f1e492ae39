"""Mimic for Blender: fit scanned faces to one topology.

This file stays importable without bpy, so that plain Python can use the package's pipeline
(``mimic.operators``); Blender's parts are imported when the add-on registers.
"""

import sys

bl_info = {
    "name": "Mimic",
    "author": "Mimic developers",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "View3D > Sidebar > Mimic",
    "description": "Fit a generic head to face scans so every head shares one mesh",
    "category": "Mesh",
    "support": "COMMUNITY",
}

REQUIRED_PYTHON = (3, 11)


def _check_runtime():
    """Raises with a plain message when this Python cannot load the native module."""
    if sys.version_info[:2] != REQUIRED_PYTHON:
        raise RuntimeError(
            "Mimic's native module is built for Python %d.%d, but this Blender runs Python %d.%d. "
            "Use Blender 3.4-4.5 (Python 3.11) or rebuild Mimic for this Python."
            % (REQUIRED_PYTHON + sys.version_info[:2])
        )
    from .operators import _native  # noqa: F401  (raises ImportError that says what is missing)


def register():
    _check_runtime()
    from . import classes

    classes.register()


def unregister():
    from . import classes

    classes.unregister()
