"""Sparse fit (registration, RBF warp, subdivision: the fit stopped before its dense stage)
against the truth of the shipped scans."""

import numpy as np
import pytest
from conftest import SCAN_NAMES

from mimic.operators import Landmarks
from mimic.operators.evaluate import correspondence_errors
from mimic.operators.fit import FitOptions, fit
from mimic.operators.report import fit_report

_fits = {}


def _fit(scan_data, template, name, landmarks=None):
    key = (name, landmarks is None)
    if landmarks is not None or key not in _fits:
        s = scan_data(name)
        # nicp: its sparse stage is the RBF warp (the model method's is the model's fit).
        r = fit(
            s.mesh, landmarks or s.landmarks, template, FitOptions(method="nicp", until="sparse")
        )
        if landmarks is not None:
            return r
        _fits[key] = r
    return _fits[key]


@pytest.mark.parametrize("name", SCAN_NAMES)
def test_the_warp_cuts_the_registration_error(scan_data, template, name):
    s = scan_data(name)
    result = _fit(scan_data, template, name)
    face = template.regions["face"]
    registered = result.registration.to_scan(template.vertices)
    e_reg = correspondence_errors(registered, s.truth, face)
    e_warp = correspondence_errors(result.vertices_in("scan"), s.truth, face)
    assert np.median(e_warp) <= 0.7 * np.median(e_reg), (np.median(e_warp), np.median(e_reg))
    assert np.median(e_warp) < 2.6  # about 2 mm from 68 landmarks alone
    # The template's landmarks land within 2 mm (median) of where they truly are.
    ids = template.landmark_corners[:, 0]
    lm_on_fit = result.registration.to_scan(template.landmark_positions(vertices=result.vertices))
    assert np.median(np.linalg.norm(lm_on_fit - s.truth[ids], axis=1)) < 2.0
    # Clean landmark files have nothing to leave out.
    assert result.landmark_check.inconsistent == []


@pytest.mark.parametrize("name", ["S1_neutral", "S2_big_smile", "S3_small_smile"])
def test_a_landmark_30mm_off_is_named_and_ignored(scan_data, template, name):
    s = scan_data(name)
    clean = _fit(scan_data, template, name)
    moved = s.landmarks.positions.copy()
    moved[30] += [0.0, 30.0, 0.0]  # the nose tip, picked 30 mm too high
    result = _fit(scan_data, template, name, Landmarks(s.landmarks.names, moved, "mm"))
    assert result.landmark_check.inconsistent == ["ibug68_30"]
    doc = fit_report(result, frame="scan")
    assert doc["landmark_check"]["inconsistent"] == ["ibug68_30"]
    assert [r["name"] for r in doc["landmarks"] if r["outlier"]] == ["ibug68_30"]
    face = template.regions["face"]
    med_clean = np.median(correspondence_errors(clean.vertices_in("scan"), s.truth, face))
    med = np.median(correspondence_errors(result.vertices_in("scan"), s.truth, face))
    assert abs(med - med_clean) < 0.5


def test_report_records_transform_residuals_and_timings(scan_data, template):
    result = _fit(scan_data, template, "S2_neutral")
    doc = fit_report(result, frame="scan", timings_ms={"read": 12.0})
    reg = doc["registration"]
    assert reg["detected_units"] == "mm" and 0.8 < reg["scale_mm_per_scan_unit"] < 1.2
    assert np.asarray(reg["template_from_scan"]).shape == (4, 4)
    rows = doc["landmarks"]
    assert len(rows) == 68
    assert all(r["warp_mm"] < 1e-6 for r in rows)  # the warp interpolates its landmarks
    assert np.median([r["registration_mm"] for r in rows]) > 1.0
    assert {"read", "register", "rbf", "subdivide", "total"} <= set(doc["timings_ms"])


def test_thesis_method_runs_on_the_same_scan(scan_data, template):
    s = scan_data("S3_neutral")
    r = fit(s.mesh, s.landmarks, template, FitOptions(method="thesis", until="sparse"))
    assert r.method.kernel == "thesis" and r.landmark_check is None
    e = correspondence_errors(r.vertices_in("scan"), s.truth, template.regions["face"])
    assert np.median(e) < 3.0
