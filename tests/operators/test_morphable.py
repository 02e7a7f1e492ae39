"""The morphable-model stage: its bounded solver against exhaustive search, recovery of known
coefficients from a head the model made, what it finds on the shipped scans, and its errors."""

import itertools

import numpy as np
import pytest
from conftest import SCANS

from mimic import _core as core
from mimic._core import bounded_least_squares
from mimic.operators import FitOptions, Landmarks, Mesh, fit, load_template
from mimic.operators.dense import ScanSurface
from mimic.operators.morphable import (
    DetailField,
    detail_basis,
    fit_model_in_span,
    load_model,
    refit_model,
)


def _box_qp_by_enumeration(h, g, lower, upper):
    """The exact minimiser: every assignment of each variable to free / lower / upper, keeping
    the best feasible one."""
    best, best_x = np.inf, None
    for choice in itertools.product((0, 1, 2), repeat=len(g)):
        x = np.zeros(len(g))
        held = np.array(choice) > 0
        x[np.array(choice) == 1] = lower[np.array(choice) == 1]
        x[np.array(choice) == 2] = upper[np.array(choice) == 2]
        if np.isinf(x[held]).any():
            continue
        free = ~held
        if free.any():
            x[free] = np.linalg.solve(
                h[np.ix_(free, free)], g[free] - h[np.ix_(free, held)] @ x[held]
            )
        if np.all(x >= lower - 1e-9) and np.all(x <= upper + 1e-9):
            value = 0.5 * x @ h @ x - g @ x
            if value < best - 1e-12:
                best, best_x = value, x
    return best_x


def test_the_bounded_solver_finds_the_exact_minimum():
    rng = np.random.default_rng(3)
    for trial in range(40):
        k = 5
        a = rng.normal(size=(8, k))
        h = a.T @ a + 0.1 * np.eye(k)
        g = rng.normal(size=k) * 3
        lower = np.where(rng.random(k) < 0.6, 0.0, -np.inf)
        upper = np.where(np.isfinite(lower), 1.0, np.inf)
        if trial % 2:
            lower[0] = upper[0] = (
                0.3  # a variable held fixed (the identity, fitting from a neutral)
            )
        x = bounded_least_squares(h, g, lower, upper)
        expected = _box_qp_by_enumeration(h, g, lower, upper)
        np.testing.assert_allclose(x, expected, atol=1e-8, err_msg=f"trial {trial}")


def test_an_unbounded_problem_is_plain_least_squares():
    h = np.array([[2.0, 0.5], [0.5, 1.0]])
    g = np.array([1.0, -2.0])
    inf = np.full(2, np.inf)
    np.testing.assert_allclose(bounded_least_squares(h, g, -inf, inf), np.linalg.solve(h, g))


@pytest.fixture(scope="module")
def model(template):
    return template.morphable_model()


def test_the_shipped_model_is_ict_s(template, model):
    assert model.num_vertices == template.num_vertices
    assert model.num_components == 157 and model.is_expression.sum() == 57
    assert model.names[100] == "PupilDilate_L" and "mouthSmile_L" in model.names
    # A smile moves the mouth corner by about a centimetre, and leaves the back of the head.
    smile = model.basis[:, :, model.names.index("mouthSmile_L")]
    assert 5.0 < np.linalg.norm(smile, axis=1).max() < 30.0
    back = template.vertices[:, 2] < -50
    assert np.abs(smile[back]).max() <= 0.01  # one quantum of the stored model


def test_a_head_the_model_made_is_recovered(template, model):
    rng = np.random.default_rng(11)
    c = np.zeros(model.num_components)
    c[:100] = rng.normal(size=100) * np.linspace(1.0, 0.2, 100)
    for name, weight in (
        ("mouthSmile_L", 0.7),
        ("mouthSmile_R", 0.5),
        ("jawOpen", 0.2),
        ("browInnerUp_L", 0.4),
    ):
        c[model.names.index(name)] = weight
    head = model.shape(template.vertices, c)
    # In another pose and frame, as a scanner would give it.
    angle = np.radians(4.0)
    rot = np.array(
        [[np.cos(angle), 0, np.sin(angle)], [0, 1, 0], [-np.sin(angle), 0, np.cos(angle)]]
    )
    scan_vertices = head @ rot.T + np.array([3.0, -5.0, 2.0])
    scan = Mesh(scan_vertices, template.faces)
    names = template.landmark_sets["ibug68"]
    lm = Landmarks(names, template.landmark_positions(names, scan_vertices), "mm")
    r = fit(scan, lm, template)
    found = r.model_fit.coefficients
    for name in ("mouthSmile_L", "mouthSmile_R", "jawOpen", "browInnerUp_L"):
        k = model.names.index(name)
        assert abs(found[k] - c[k]) < 0.05, (name, found[k], c[k])
    # The identity too, but for mode 0, which is mostly the head's size and trades off against
    # the fit's own scale.
    assert np.corrcoef(found[:100], c[:100])[0, 1] > 0.99
    assert np.abs(found[1:10] - c[1:10]).max() < 0.1
    # Every face vertex lands where it really is, to a small fraction of a millimetre.
    err = np.linalg.norm(r.vertices_in("scan") - scan_vertices, axis=1)[template.regions["face"]]
    assert np.median(err) < 0.05 and np.percentile(err, 95) < 0.3


def test_a_detail_field_is_the_normal_part_of_smooth_bumps_spread_over_the_fitted_skin(template):
    detail = DetailField(length_mm=30.0, centres=12, prior=3.0)
    b = detail_basis(template, detail)
    assert b.shape == (template.num_vertices, 3, 36) and b.dtype == np.float32
    normals = np.asarray(core.vertex_normals(template.vertices, template.faces))
    # Every column moves every vertex along its own normal only.
    across = np.cross(b.transpose(2, 0, 1), normals[None])
    assert np.abs(across).max() < 1e-6
    # Column 3k + j is bump k's amplitude along axis j: the three together move a vertex by
    # its normal's agreement with the amplitude, at most the bump's value, all of it at the
    # bump's centre, a vertex of the fitted region.
    bumps = np.linalg.norm(b.reshape(len(b), 3, 12, 3), axis=(1, 3))
    assert bumps.max() <= 1.0 + 1e-6
    peaks = bumps.argmax(axis=0)
    assert np.allclose(bumps[peaks, np.arange(12)], 1.0, atol=1e-6)
    assert template.at(0).fitted[peaks].all() and len(set(peaks)) == 12
    k, c = 4, peaks[4]
    per_bump = b.reshape(len(b), 3, 12, 3)[:, :, k, :]
    along = per_bump @ normals[c]  # a unit amplitude along the centre's normal
    assert np.allclose(along[c], normals[c], atol=1e-6)
    side = np.cross(normals[c], [0.0, 0.0, 1.0])
    assert np.abs(per_bump[c] @ (side / np.linalg.norm(side))).max() < 1e-6  # across: none
    # Elsewhere the same amplitude moves a vertex by the bump's value times its normal's
    # agreement with the centre's: less where the normal turns away, back where it turns round.
    agree = normals @ normals[c]
    assert np.allclose(along, (bumps[:, k] * agree)[:, None] * normals, atol=1e-6)
    # Within reach of some bumps (the nose's, the ears') the normals turn by more than 60°.
    turned = [(normals[bumps[:, j] > 0.5] @ normals[peaks[j]] < 0.5).any() for j in range(12)]
    assert 0 < sum(turned) < 12
    # Spread out: no two centres nearer than a third of the length.
    p = template.vertices[peaks]
    gaps = np.linalg.norm(p[:, None] - p[None], axis=2) + np.eye(12) * 1e9
    assert gaps.min() > 10.0
    fitted = int(template.at(0).fitted.sum())
    for bad, match in (
        (DetailField(centres=0), "detail centres"),
        (DetailField(centres=fitted + 1), "detail centres"),
        (DetailField(length_mm=-1.0), "detail length_mm"),
        (DetailField(prior=float("nan")), "detail prior"),
    ):
        with pytest.raises(ValueError, match=match):
            detail_basis(template, bad)


def test_a_shape_beyond_the_model_s_people_is_taken_along_the_normals(template, model):
    """A person of the model's span, plus a smooth displacement along the normals that no
    person of the model has (a detail field's, some millimetres RMS over the fitted skin): the
    rounds that hold the identity back put that displacement into the detail field, and every
    vertex lands near where it really is; without the field the identity stretches to explain
    it and the skin slides by millimetres."""
    rng = np.random.default_rng(5)
    c = np.zeros(model.num_components)
    c[:100] = rng.normal(size=100) * np.linspace(0.8, 0.2, 100)
    detail = DetailField()
    b = detail_basis(template, detail)
    shift = (b.reshape(-1, b.shape[2]) @ (2.0 * rng.normal(size=b.shape[2]))).reshape(-1, 3)
    head = model.shape(template.vertices, c) + shift
    names = template.landmark_sets["ibug68"]
    lm = Landmarks(names, template.landmark_positions(names, head), "mm")
    surface = ScanSurface(head, template.faces)
    face = template.regions["face"] & template.at(0).fitted
    error = {}
    for field in (detail, None):
        mf = fit_model_in_span(model, template, surface, lm, core.ShapeModelFitOptions(), (), field)
        assert not mf.in_span and len(mf.span_rounds) > 1
        error[field] = np.linalg.norm(mf.vertices - head, axis=1)[face]
        if field is not None:
            assert mf.detail == detail and mf.detail_amplitudes.shape == (detail.centres, 3)
            # Fitted again as it ended (the last round's priors and field), it is the same fit.
            again = refit_model(mf, template, surface, lm, core.ShapeModelFitOptions())
            assert np.array_equal(again.vertices, mf.vertices) and again.detail == detail
            # Most of the displacement goes into the field, and no more than all of it.
            rms = np.sqrt((shift[template.at(0).fitted] ** 2).sum(axis=1).mean())
            assert 0.75 * rms < mf.detail_rms_mm < 1.05 * rms
            assert mf.as_dict()["detail"]["rms_mm"] == mf.detail_rms_mm
        else:
            assert mf.detail is None and mf.as_dict()["detail"] is None
    assert np.median(error[detail]) < 0.6 and np.percentile(error[detail], 95) < 1.4
    assert np.median(error[None]) > 2.0 * np.median(error[detail])


def test_it_finds_the_smile_on_a_real_scan(fitted):
    # S1's big smile is mouthSmile 1.0 on each side, cheekSquint 0.6 and jawOpen 0.15.
    smile = fitted("S1_big_smile").model_fit
    m = smile.as_dict()
    assert m["expressions"]["mouthSmile_L"] > 0.8 and m["expressions"]["mouthSmile_R"] > 0.8
    assert all(it["matched"] > 5000 for it in m["iterations"])
    assert m["iterations"][-1]["rms_plane_mm"] < 0.3
    # Its neutral has none of it, and the identity found on both scans is the person's.
    neutral = fitted("S1_neutral").model_fit
    assert neutral.coefficients[neutral.model.names.index("mouthSmile_L")] < 0.1
    true_identity = np.load(SCANS / "S1_neutral_truth.npz")["identity"]
    for found in (neutral, smile):
        assert np.corrcoef(found.coefficients[:20], true_identity[:20])[0, 1] > 0.9


def test_a_template_without_a_model_says_which_method_to_use():
    face = load_template("mediapipe_face")
    assert face.model_path is None
    with pytest.raises(ValueError, match="has no morphable model.*--method nicp"):
        face.morphable_model()


def test_the_default_method_follows_the_template(template):
    # One place decides it (the plan, which fit() resolves once): the model where the template
    # has one, nicp where it has none; a method chosen is kept; and the ICP after the model
    # takes the model method's own settings, the rest the core's defaults.
    assert FitOptions().plan(template).method.name == "model"
    assert FitOptions().plan(load_template("mediapipe_face")).method.name == "nicp"
    assert FitOptions(method="thesis").plan(template).method.name == "thesis"
    plan = FitOptions().plan(template)
    assert plan.icp.landmark_weight == 0.1 and list(plan.icp.stiffness) == [10.0, 3.0, 1.0]
    assert plan.icp.point_to_plane == core.NonrigidIcpOptions().point_to_plane
    assert FitOptions(method="nicp").plan(template).icp == core.NonrigidIcpOptions()
    assert plan.stages == (
        "register",
        "check_landmarks",
        "sparse",
        "dense",
        "refine",
        "snap",
        "repair",
    )
    assert FitOptions(method="thesis").plan(template).stages == (
        "register",
        "check_landmarks",
        "sparse",
        "refine",
        "dense",
    )


def test_a_model_of_another_head_is_refused(tmp_path, template):
    path = template.model_path
    with np.load(path) as f:
        doc = dict(f)
    bad = tmp_path / "other.npz"
    np.savez(bad, **{**doc, "format": np.array("something else")})
    with pytest.raises(ValueError, match="not a Mimic morphable model"):
        load_model(bad, template.vertices)
    small = tmp_path / "small.npz"
    np.savez(small, **{**doc, "offsets": doc["offsets"][:100], "neutral": doc["neutral"][:100]})
    with pytest.raises(ValueError, match="has 100 vertices, the template 11248"):
        load_model(small, template.vertices)
    moved = tmp_path / "moved.npz"
    np.savez(moved, **{**doc, "neutral": doc["neutral"] + 50})
    other = template.with_shape(template.vertices)
    other.model_path = moved
    with pytest.raises(ValueError, match="built for another shape than template ict_skin"):
        fit_with(other)
    missing = tmp_path / "missing.npz"
    np.savez(missing, **{k: v for k, v in doc.items() if k != "kinds"})
    with pytest.raises(ValueError, match="cannot read the morphable model"):
        load_model(missing, template.vertices)


def fit_with(template):
    names = template.landmark_sets["ibug68"]
    lm = Landmarks(names, template.landmark_positions(names), "mm")
    return fit(Mesh(template.vertices, template.faces), lm, template)
