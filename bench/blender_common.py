"""Helpers for the benchmarks' Blender side (run inside `blender -b`): meshes made by the
add-on's own boundary code, and the timing of a modifier re-evaluated after a change of shape."""

import statistics
import time

import bpy
import numpy as np

from mimic.blender_mesh import new_mesh_object


def mesh_object(name, mesh):
    """A new object in the scene with `mesh`'s (a mimic.operators.Mesh) triangles."""
    return new_mesh_object(name, mesh.vertices, mesh.faces, bpy.context.scene.collection)


def time_reevaluation(changed, evaluated, shapes, runs, skip=2):
    """Median ms of re-evaluating `evaluated` after `changed` takes the next of `shapes` (float32
    flat coordinate arrays, cycled), over `runs` minus the first `skip`. Returns (median, runs
    counted, vertices of the evaluated mesh)."""
    dg = bpy.context.evaluated_depsgraph_get()
    times = []
    for k in range(runs):
        changed.data.vertices.foreach_set("co", shapes[k % len(shapes)])
        changed.data.update()
        t0 = time.perf_counter()
        dg.update()
        n = len(evaluated.evaluated_get(dg).data.vertices)
        times.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(times[skip:]), len(times) - skip, n


def nudged(vertices, runs):
    """`runs` copies of `vertices` (float32, flat), each moved a little from the last, so that
    every evaluation sees a new shape."""
    base = np.ascontiguousarray(vertices, np.float32).ravel()
    out = []
    for k in range(runs):
        b = base.copy()
        b[0] += 1e-3 * (k + 1)
        out.append(b)
    return out
