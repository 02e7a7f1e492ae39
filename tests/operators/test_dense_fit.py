"""The dense fit against the truth of the shipped scans: the pass marks of the fidelity table,
the thesis method as the baseline, and robustness to damaged scans."""

import numpy as np
import pytest

from mimic import _core as core
from mimic.operators import FitOptions, Landmarks, Mesh, fit, perturb
from mimic.operators.evaluate import fidelity
from mimic.operators.fit import DEFAULT_METHOD

# The pass marks (mm): scanned correspondence median and p95, scanned surface distance median,
# all-vertex correspondence p95, flipped triangles.
MARKS = {"scanned_median": 1.2, "scanned_p95": 4.0, "surface_median": 0.1, "all_p95": 6.0}

_fidelity = {}


@pytest.fixture
def _fit(fitted, scan_data):
    def get(name, method=DEFAULT_METHOD):
        if (name, method) not in _fidelity:
            r = fitted(name, method)
            _fidelity[name, method] = (r, fidelity(r, scan_data(name).truth))
        return _fidelity[name, method]

    return get


def _figures(f):
    return {
        "scanned_median": f["scanned"]["correspondence"]["median"],
        "scanned_p95": f["scanned"]["correspondence"]["p95"],
        "surface_median": f["scanned"]["surface_distance"]["median"],
        "all_p95": f["all"]["correspondence"]["p95"],
    }


# The big smiles are the hardest for a free-form fit (the most skin slides), and S2's are the
# asymmetric ones.
@pytest.mark.parametrize(
    "name", ["S1_big_smile", "S2_big_smile", "S3_big_smile", "S2_small_smile", "S1_neutral"]
)
def test_default_method_meets_the_pass_marks(_fit, name):
    assert DEFAULT_METHOD == "model"
    r, f = _fit(name)
    figures = _figures(f)
    for key, mark in MARKS.items():
        assert figures[key] <= mark, (key, figures[key])
    assert f["flipped_triangles"] == 0
    assert f["scanned"]["count"] > 5000  # most of the face is scanned
    # With room to spare (measured on the 9 scans: scanned median 0.16-0.22 mm, p95 0.38-0.56,
    # all p95 0.42-0.90).
    assert figures["scanned_median"] < 0.3 and figures["scanned_p95"] < 0.8
    assert figures["all_p95"] < 1.2


@pytest.mark.parametrize("name", ["S1_neutral", "S2_neutral", "S3_small_smile"])
def test_the_model_free_method_meets_the_marks_on_neutrals(_fit, name):
    # nicp, for a template without a morphable model: it passes where little skin slides.
    _, f = _fit(name, "nicp")
    figures = _figures(f)
    for key, mark in MARKS.items():
        assert figures[key] <= mark, (key, figures[key])
    assert f["flipped_triangles"] == 0


@pytest.mark.parametrize("name", ["S1_big_smile", "S3_big_smile"])
def test_the_model_keeps_a_smile_s_correspondence_where_nicp_cannot(_fit, name):
    # On a big smile the surface does not show how far the cheeks' skin slid: nicp's median is
    # 1.38-1.40 mm, over the mark; the model's is 0.21-0.22, about a sixth of that.
    _, model = _fit(name)
    _, nicp = _fit(name, "nicp")
    assert _figures(nicp)["scanned_median"] > 1.2
    assert _figures(model)["scanned_median"] < 0.5 * _figures(nicp)["scanned_median"]
    assert _figures(model)["all_p95"] < 0.5 * _figures(nicp)["all_p95"]


@pytest.mark.parametrize("name", ["S1_neutral", "S2_neutral", "S3_small_smile"])
def test_default_beats_the_thesis_method_on_every_figure(_fit, name):
    _, ours = _fit(name)
    _, thesis = _fit(name, "thesis")
    a, b = _figures(ours), _figures(thesis)
    for key in MARKS:
        assert a[key] < b[key], (key, a[key], b[key])
    assert ours["flipped_triangles"] < thesis["flipped_triangles"]
    # The thesis method is real, not a strawman: it lands on the scan and roughly right.
    assert b["surface_median"] < 0.2 and b["scanned_median"] < 2.0


def _damaged(scan, landmarks, kind):
    p = {n: landmarks.positions[i] for i, n in enumerate(landmarks.names)}
    if kind == "holes":
        up = p["ibug68_27"] - p["ibug68_30"]
        up /= np.linalg.norm(up)
        centres = [(p["ibug68_36"] + p["ibug68_48"]) / 2, (p["ibug68_45"] + p["ibug68_54"]) / 2]
        centres += [p[k] + 35.0 * up for k in ("ibug68_19", "ibug68_27", "ibug68_24")]
        return perturb.punch_holes(scan, np.array(centres), 10.0)
    if kind == "outliers":
        return perturb.add_outliers(scan, 0.005, 5.0, seed=7)
    return perturb.reverse_triangles(scan)


@pytest.mark.parametrize("name", ["S1_neutral", "S2_big_smile"])
@pytest.mark.parametrize("kind", ["holes", "outliers", "reversed"])
def test_a_damaged_scan_still_fits(_fit, scan_data, template, kind, name):
    s = scan_data(name)
    clean, clean_f = _fit(name)
    damaged = _damaged(s.mesh, s.landmarks, kind)
    if kind == "holes":
        # five discs of 10 mm (on the smile, parts of them fall where the scan has holes already)
        assert 1200 < s.mesh.num_faces - damaged.num_faces < 3000
    r = fit(damaged, s.landmarks, template)
    f = fidelity(r, s.truth, scanned=clean_f["scanned_mask"])
    figures = _figures(f)
    for key in ("scanned_median", "scanned_p95", "surface_median"):
        assert figures[key] <= MARKS[key], (key, figures[key])
    # (the mark is 0.3 mm; measured, the medians move by 0.03 mm at most)
    assert abs(figures["scanned_median"] - _figures(clean_f)["scanned_median"]) <= 0.1
    assert f["flipped_triangles"] == 0
    if kind == "reversed":
        assert r.dense.orientation == -1.0
        assert r.model_fit.orientation == -1.0


@pytest.mark.parametrize("method", ["model", "nicp", "thesis"])
@pytest.mark.parametrize("level", [1, 2])
def test_every_method_fits_subdivided_heads(scan_data, template, method, level):
    s = scan_data("S3_neutral")
    r = fit(s.mesh, s.landmarks, template, FitOptions(method=method, subdivisions=level))
    assert len(r.vertices) == template.at(level).subdivision.num_refined_vertices
    face = template.at(level).region("face")
    d = r.scan_surface.distances(r.vertices[face], 20.0)
    assert np.median(d) < (0.2 if method == "thesis" else 0.01)
    e = np.linalg.norm(r.vertices_in("scan")[: template.num_vertices] - s.truth, axis=1)
    assert (
        np.median(e[template.regions["face"]]) < {"model": 0.6, "nicp": 1.5, "thesis": 2.2}[method]
    )
    if method != "thesis":  # (the thesis's method, as written, folds 559-863 triangles)
        assert core.count_flipped_triangles(template.at(level).rest, r.vertices, r.faces) == 0


@pytest.mark.parametrize(
    "name, level", [("S2_big_smile", 2), ("S2_small_smile", 1), ("S1_neutral", 2)]
)
def test_refined_heads_do_not_fold(scan_data, template, name, level):
    # The ICP folds a smile's mouth corner a little at level 0; refined as it was, that fold
    # became 114 folded triangles on S2's big smile at level 2 and 38 on its small smile at
    # level 1. And where the snap folds an eyelid rim at the eye's hole (S1's neutral at level
    # 2), going back to the unsnapped head must fade in: a step there left 6 folded.
    s = scan_data(name)
    r = fit(s.mesh, s.landmarks, template, FitOptions(subdivisions=level))
    assert core.count_flipped_triangles(template.at(level).rest, r.vertices, r.faces) == 0
    assert r.dense.folds_left == 0
    face = template.at(level).region("face")
    assert np.median(r.scan_surface.distances(r.vertices[face], 20.0)) < 0.01  # still snapped


def test_a_point_cloud_is_refused_for_the_dense_stage(scan_data, template):
    s = scan_data("S1_neutral")
    cloud = Mesh(s.mesh.vertices, np.zeros((0, 3), np.int32))
    with pytest.raises(
        ValueError,
        match="no triangles: dense fitting and the morphable model "
        "need a surface.*--method nicp --until sparse",
    ):
        fit(cloud, s.landmarks, template)
    with pytest.raises(ValueError, match="no triangles"):
        fit(cloud, s.landmarks, template, FitOptions(until="sparse"))
    landmarks_only = fit(cloud, s.landmarks, template, FitOptions(method="nicp", until="sparse"))
    assert len(landmarks_only.vertices) == 11248


def test_a_scan_in_metres_fits_the_same(_fit, scan_data, template):
    s = scan_data("S2_neutral")
    clean, _ = _fit("S2_neutral")
    lm = Landmarks(s.landmarks.names, s.landmarks.positions / 1000.0, "m")
    r = fit(Mesh(s.mesh.vertices / 1000.0, s.mesh.faces), lm, template)
    assert np.abs(r.vertices_in("scan") * 1000.0 - clean.vertices_in("scan")).max() < 0.1


def test_the_scanned_split_is_truth_within_a_millimetre_of_the_scan():
    from mimic.operators.evaluate import scanned_mask

    square = Mesh(
        np.array([[0, 0, 0], [10, 0, 0], [10, 10, 0], [0, 10, 0]], float),
        np.array([[0, 1, 2], [0, 2, 3]], np.int32),
    )
    truth = np.array([[5, 5, 0.5], [5, 5, -0.99], [5, 5, 1.5], [30, 5, 0]], float)
    assert scanned_mask(square, truth).tolist() == [True, True, False, False]
    assert scanned_mask(square, truth, within=2.0).tolist() == [True, True, True, False]
    with pytest.raises(ValueError):
        scanned_mask(square, truth, within=0.0)
