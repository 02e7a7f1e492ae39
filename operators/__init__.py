"""Mimic's pipeline, free of bpy: numpy arrays in, numpy arrays out.

Each step validates its input once and calls the native core. The same functions serve the
command line (``./mimic``), headless ``blender --background`` batch jobs and the Blender add-on.
"""

from .expression import Cloner, MotionResult, clone, motion_vectors
from .fit import FitOptions, FitResult, fit
from .landmarks import Landmarks, read_landmarks, write_landmarks
from .mesh_io import Mesh, read_mesh, write_mesh
from .registration import Registration, register
from .sparse import SparseFit, sparse_fit
from .template import Template, load_template

__all__ = [
    "Cloner",
    "FitOptions",
    "FitResult",
    "Landmarks",
    "Mesh",
    "MotionResult",
    "Registration",
    "SparseFit",
    "Template",
    "clone",
    "fit",
    "load_template",
    "motion_vectors",
    "read_landmarks",
    "read_mesh",
    "register",
    "sparse_fit",
    "write_landmarks",
    "write_mesh",
]
