"""Motion carried from a fitted head onto a mesh of another topology (operators/character.py):
exact on a plane, and a shipped person's true smile carried onto their own scan's vertices."""

import numpy as np
import pytest
from conftest import SCANS

from mimic.operators import load_template, read_mesh
from mimic.operators._native import core
from mimic.operators.character import CharacterBinding
from mimic.operators.errors import InputError


def _plane(n=11, size=10.0):
    x, y = np.meshgrid(np.linspace(0, size, n), np.linspace(0, size, n))
    v = np.c_[x.ravel(), y.ravel(), np.zeros(n * n)]
    q = np.arange(n * n).reshape(n, n)[:-1, :-1].ravel()
    faces = np.r_[np.c_[q, q + 1, q + n + 1], np.c_[q, q + n + 1, q + n]]
    return v, faces


def test_a_linear_motion_is_carried_exactly_and_fades_out_beyond_reach():
    v, f = _plane()
    rng = np.random.default_rng(3)
    inside = np.c_[rng.uniform(0.5, 9.5, (50, 2)), np.full(50, 0.5)]  # within reach
    fading = np.array([[5.0, 5.0, 3.0]])  # between reach and twice it
    beyond = np.array([[5.0, 5.0, 4.5], [40.0, 0.0, 0.0]])
    character = np.r_[inside, fading, beyond]
    a = np.array([[0.1, 0.02, 0.0], [0.0, -0.05, 0.03], [0.01, 0.0, 0.2]])
    offsets = v @ a.T + [0.3, -0.2, 1.0]
    binding = CharacterBinding(v, f, character, reach_mm=2.0)
    out = binding.offsets(offsets)
    on_plane = inside * [1, 1, 0]
    assert np.abs(out[:50] - (on_plane @ a.T + [0.3, -0.2, 1.0])).max() < 1e-12
    # Halfway between the reach and twice the reach, the fade's weight is one half.
    assert binding.weight[50] == pytest.approx(0.5)
    assert np.all(out[51:] == 0.0) and not binding.moving[51:].any()
    assert binding.moving[:51].all()


def test_bad_input_is_named():
    v, f = _plane()
    with pytest.raises(InputError, match="within 4 mm of the fitted head"):
        CharacterBinding(v, f, np.array([[50.0, 50.0, 50.0]]), reach_mm=2.0)
    binding = CharacterBinding(v, f, v[:3] + [0, 0, 0.1])
    with pytest.raises(InputError, match="should have 121 rows"):
        binding.offsets(np.zeros((5, 3)))
    with pytest.raises(InputError, match="NaN"):
        CharacterBinding(v, f, np.array([[np.nan, 0, 0]]))


def test_a_true_smile_is_carried_onto_the_person_s_own_scan():
    """S2's scan as the 'character': its 100k vertices follow S2's true head (the truth file's
    skin) as it makes the true big smile."""
    t = load_template()
    truth = np.load(SCANS / "S2_neutral_truth.npz")
    head = truth["skin"]
    rotation = truth["scan_from_model"][:3, :3]
    rotation = rotation / np.cbrt(np.linalg.det(rotation))
    smile = np.load(SCANS / "expression_truth.npz")["S2_big_smile_mv"] @ rotation.T
    scan = read_mesh(SCANS / "S2_neutral.ply.xz")
    binding = CharacterBinding(head, t.faces, scan.vertices, reach_mm=2.0)
    assert binding.moving.mean() > 0.95
    moved = binding.offsets(smile)
    # Each template vertex's motion is its nearest scan vertex's, where the face moves.
    idx, dist = core.KdTree(scan.vertices).nearest(head)
    idx, dist = np.asarray(idx), np.asarray(dist)
    moving = (np.linalg.norm(smile, axis=1) > 3.0) & (dist < 0.5)
    assert moving.sum() > 200
    error = np.linalg.norm(moved[idx[moving]] - smile[moving], axis=1)
    assert np.median(error) < 0.3
    # Where the head stands still (the forehead), so does the scan.
    forehead = t.regions["rigid_forehead"] & (dist < 0.5)
    assert np.linalg.norm(moved[idx[forehead]], axis=1).max() < 0.5
    peak = np.linalg.norm(smile, axis=1).max()
    assert np.linalg.norm(moved, axis=1).max() == pytest.approx(peak, rel=0.1)
