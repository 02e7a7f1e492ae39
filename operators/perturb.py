"""Damaged copies of a scan, for testing how a fit copes: extra holes, outliers, reversed
triangles, other units and poses. Deterministic for a given seed."""
from __future__ import annotations

import numpy as np

from . import validate
from ._native import core
from .mesh_io import Mesh


def punch_holes(scan: Mesh, centres: np.ndarray, radius: float) -> Mesh:
    """The scan without its triangles whose centroid lies within `radius` of any centre (the
    vertices stay, unreferenced ones included, as a scanner's output would keep them)."""
    c = validate.points("centres", centres)
    centroids = scan.vertices[scan.faces].mean(axis=1)
    tree = core.KdTree(c)
    _, d = tree.nearest(centroids)
    keep = np.asarray(d) > validate.scalar("radius", radius, positive=True)
    return Mesh(scan.vertices, scan.faces[keep])


def add_outliers(scan: Mesh, fraction: float, offset: float, seed: int = 0) -> Mesh:
    """A copy with `fraction` of the vertices pushed `offset` along their normal, in or out at
    random."""
    f = validate.scalar("fraction", fraction, low=0.0, high=1.0)
    rng = np.random.default_rng(seed)
    n = np.asarray(core.vertex_normals(scan.vertices, scan.faces))
    pick = rng.choice(scan.num_vertices, int(round(f * scan.num_vertices)), replace=False)
    v = scan.vertices.copy()
    v[pick] += (rng.choice([-1.0, 1.0], len(pick)) * offset)[:, None] * n[pick]
    return Mesh(v, scan.faces)


def reverse_triangles(scan: Mesh) -> Mesh:
    """The same surface with every triangle's corner order reversed (normals flipped)."""
    return Mesh(scan.vertices, scan.faces[:, ::-1].copy())
