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


def simulated_picks(
    truth: np.ndarray,
    template,
    names,
    scan: Mesh,
    noise: float = 1.0,
    seed: int = 0,
    visible_within: float = 1.0,
):
    """Landmarks "as a person would pick them" on a scan whose truth is known: each named
    template landmark at its true position (`truth`, (N,3) template vertices in the scan frame),
    moved by Gaussian noise of `noise` (scan units) and snapped to the scan surface. The same
    model as the shared scans' landmark files, for landmarks they do not carry. A landmark whose
    true position is farther than `visible_within` from the scan (in a hole, an ear's fold) is
    not picked: nobody places a point where the scan shows nothing."""
    from .landmarks import Landmarks

    truth = validate.points("truth", truth, rows=template.num_vertices)
    rng = np.random.default_rng(seed)
    names = list(names)
    true_p = template.landmark_positions(names, truth)
    bvh = core.TriangleBvh(scan.vertices, scan.faces)
    seen = np.asarray(bvh.closest_points(true_p).distance) <= visible_within
    picked = true_p + rng.normal(
        0.0, validate.scalar("noise", noise, nonnegative=True), true_p.shape
    )
    snapped = np.asarray(bvh.closest_points(picked[seen]).points)
    return Landmarks([n for n, s in zip(names, seen) if s], snapped, "mm")
