"""The binding maps the core's errors onto Python's and hands arrays through unchanged."""

import numpy as np
import pytest

from mimic import _core


def test_errors_become_value_and_runtime_errors():
    quads = np.array([[0, 1, 2, 3]], np.int32)
    with pytest.raises(ValueError, match="LoopSubdivision: Loop subdivision needs triangles"):
        _core.LoopSubdivision(4, quads, 1)
    pts = np.array([[0, 0, 0], [1, 1, 1], [2, 2, 2.0]])
    with pytest.raises(ValueError, match="procrustes: source points are collinear"):
        _core.procrustes(pts, pts)
    c = np.array([[0, 0, 0], [40, 2, -3], [-5, 55, 10], [12, -30, 25], [33, 41, -18.0]])
    with pytest.raises(RuntimeError, match="RbfWarp: the RBF system is singular"):
        _core.RbfWarp(c, np.sin(c), "gaussian", 1e7)
    with pytest.raises(ValueError, match="unknown kernel 'cubic'; choose one of thesis thin_plate"):
        _core.RbfWarp(c, c, "cubic")


def _edge_count(faces):
    e = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    return len(np.unique(e, axis=0))


def test_subdivision_counts_and_vertex_order(template):
    faces, verts = template.faces, template.num_vertices
    for level in (1, 2):
        loop = template.at(level).subdivision
        verts += _edge_count(faces)  # Loop adds one vertex per edge
        faces = np.asarray(loop.refined_faces)
        assert loop.num_refined_vertices == verts
        refined = loop.refine(template.vertices)
        # Refined vertex i < N is the refined template vertex i: close to it, not elsewhere.
        d = np.linalg.norm(refined[: template.num_vertices] - template.vertices, axis=1)
        assert np.median(d) < 0.5 and d.max() < 6.0
        assert len(loop.refined_faces) == 4**level * len(template.faces)
    assert template.at(2).subdivision is template.at(2).subdivision  # stencils built once


def test_kdtree_from_python():
    rng = np.random.default_rng(3)
    p = rng.normal(size=(1000, 3))
    tree = _core.KdTree(p)
    q = rng.normal(size=(50, 3))
    idx, dist = tree.nearest(q)
    brute = np.linalg.norm(q[:, None] - p[None], axis=2)
    assert np.array_equal(idx, brute.argmin(axis=1))
    assert np.allclose(dist, brute.min(axis=1))


def test_option_structs_take_keywords_and_keep_the_cores_defaults():
    # The defaults are the C++ struct's (nonrigid_icp.h); a keyword changes one field only.
    default = _core.NonrigidIcpOptions()
    assert list(default.stiffness) == [100.0, 30.0, 10.0, 3.0, 1.0]
    assert default.iterations_per_stage == 4 and default.landmark_weight == 1.0
    o = _core.NonrigidIcpOptions(stiffness=[10.0, 3.0], landmark_weight=0.1)
    assert list(o.stiffness) == [10.0, 3.0] and o.landmark_weight == 0.1
    assert o.point_to_plane == default.point_to_plane and o.rejection == default.rejection
    assert o != default and _core.NonrigidIcpOptions() == default
    assert o.fields[:3] == ("stiffness", "iterations_per_stage", "landmark_weight")
    d = o.as_dict()
    assert d["rejection"] == {
        "max_distance": 10.0,
        "max_normal_angle_deg": 60.0,
        "reject_boundary": True,
    }
    assert repr(_core.RejectionOptions(max_distance=5.0)) == (
        "RejectionOptions(max_distance=5.0, max_normal_angle_deg=180.0, reject_boundary=True)"
    )
    # Per-vertex arrays compare by value.
    a = _core.NonrigidIcpOptions(bending_weights=np.ones(4))
    assert a == _core.NonrigidIcpOptions(bending_weights=np.ones(4))
    assert a != _core.NonrigidIcpOptions(bending_weights=np.full(4, 2.0))
    with pytest.raises(
        TypeError,
        match="NonrigidIcpOptions has no option 'stifness'; its "
        "options: stiffness, iterations_per_stage",
    ):
        _core.NonrigidIcpOptions(stifness=[1.0])
    with pytest.raises(TypeError):
        _core.ShapeModelFitOptions(iterations="eight")
    assert _core.ShapeModelFitOptions(iterations=3).iterations == 3
