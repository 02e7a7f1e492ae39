import numpy as np
import pytest

from mimic.operators import Landmarks, Mesh, register
from mimic.operators.fit import FitOptions, fit


def _rot_x(deg):
    a = np.radians(deg)
    return np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])


def test_recovers_a_known_similarity_exactly(template):
    names = template.landmark_names
    scan_from_template = np.eye(4)
    scan_from_template[:3, :3] = 0.001 * _rot_x(30)  # a head in metres, tilted
    scan_from_template[:3, 3] = [0.2, -0.1, 1.5]
    lm = Landmarks(names, template.landmark_positions(), "m").transformed(scan_from_template)
    reg = register(lm, template)
    assert np.allclose(reg.matrix @ scan_from_template, np.eye(4), atol=1e-9)
    assert reg.scale == pytest.approx(1000.0) and reg.detected_units == "m"
    assert reg.residuals.max() < 1e-9 and reg.outliers == []


@pytest.fixture(scope="module")
def s1(scan_data):
    return scan_data("S1_neutral")


@pytest.fixture(scope="module")
def mm_fit(s1, template):
    return fit(s1.mesh, s1.landmarks, template, FitOptions(subdivisions=1, until="sparse"))


@pytest.mark.parametrize("units, factor", [("m", 1e-3), ("cm", 0.1), ("unknown", 1e-3)])
def test_any_units_give_the_same_fit(s1, template, mm_fit, units, factor):
    lm = Landmarks(s1.landmarks.names, s1.landmarks.positions * factor, units)
    scan = Mesh(s1.mesh.vertices * factor, s1.mesh.faces)
    result = fit(scan, lm, template, FitOptions(subdivisions=1, until="sparse"))
    assert result.registration.scale == pytest.approx(mm_fit.registration.scale / factor, rel=1e-9)
    assert result.registration.detected_units == ("cm" if units == "cm" else "m")
    # How much the person was resized to the template's size is the same in any units (S1 is
    # a little larger than the template: 0.98); "unknown" units measure as metres.
    assert result.registration.size_ratio == pytest.approx(mm_fit.registration.size_ratio, rel=1e-9)
    assert 0.95 < mm_fit.registration.size_ratio < 1.0
    diff = np.linalg.norm(result.vertices_in("scan") / factor - mm_fit.vertices_in("scan"), axis=1)
    assert diff.max() < 0.1


def test_a_rotated_scan_gives_the_same_fit(s1, template, mm_fit):
    R = _rot_x(90)
    lm = Landmarks(s1.landmarks.names, s1.landmarks.positions @ R.T, "mm")
    result = fit(
        Mesh(s1.mesh.vertices @ R.T, s1.mesh.faces),
        lm,
        template,
        FitOptions(subdivisions=1, until="sparse"),
    )
    back = result.vertices_in("scan") @ R
    assert np.linalg.norm(back - mm_fit.vertices_in("scan"), axis=1).max() < 0.1


def test_declared_units_that_do_not_match_are_flagged(s1, template):
    lm = Landmarks(s1.landmarks.names, s1.landmarks.positions, "m")  # really mm
    reg = register(lm, template)
    assert reg.detected_units == "mm"
    assert "says m, but the head measures as mm" in reg.warnings[0]


def test_bad_landmark_sets(s1, template):
    lm = s1.landmarks
    with pytest.raises(
        ValueError,
        match="registration needs at least 4 landmarks that are not all in one plane, got 2",
    ):
        register(lm.subset(["ibug68_30", "ibug68_08"]), template)
    with pytest.raises(ValueError, match="at least 4 landmarks .* got 3"):
        register(lm.subset(["ibug68_36", "ibug68_45", "ibug68_48"]), template)
    # The corners of the eyes and the mouth: four points in one plane.
    corners = lm.subset(["ibug68_36", "ibug68_45", "ibug68_48", "ibug68_54"])
    flat = Landmarks(corners.names, corners.positions * [1, 1, 0], "mm")
    with pytest.raises(ValueError, match="4 landmarks lie nearly in one plane .* nose tip"):
        register(flat, template)
    # With the nose tip they are not.
    assert register(lm.subset(corners.names + ["ibug68_30"]), template).scale > 0
    line = Landmarks(
        ["ibug68_27", "ibug68_28", "ibug68_29", "ibug68_30"],
        [[0, 0, 0], [0, -10, 1], [0, -20, 2], [0, -30, 3]],
        "mm",
    )
    with pytest.raises(ValueError, match="landmarks lie nearly in one plane"):
        register(line, template)
    odd = Landmarks(
        lm.names[:5] + ["nose_tip", "left_tragus"],
        np.vstack([lm.positions[:5], [[0, 0, 0], [1, 1, 1]]]),
        "mm",
    )
    with pytest.raises(ValueError, match="not defined on template ict_skin: nose_tip, left_tragus"):
        register(odd, template)
    with pytest.raises(ValueError, match="not defined on template ict_skin: nose_tip, left_tragus"):
        fit(s1.mesh, odd, template)


def test_nan_landmarks_and_empty_scan(s1, template):
    with pytest.raises(ValueError, match="`landmark positions` contains NaN"):
        Landmarks(["a", "b", "c"], [[0, 0, 0], [1, np.nan, 0], [0, 1, 0]])
    with pytest.raises(ValueError, match="`vertices` is empty"):
        Mesh(np.zeros((0, 3)), np.zeros((0, 3), int))


def test_mirrored_landmarks_propose_the_other_side_of_each_shipped_face():
    from conftest import SCANS

    from mimic.operators import load_template, read_landmarks
    from mimic.operators.registration import mirrored_landmarks

    t = load_template()
    partners = t.landmark_partners
    assert partners["ibug68_36"] == "ibug68_45" and partners["ibug68_45"] == "ibug68_36"
    assert "ibug68_30" not in partners  # the nose tip is on the midline
    medians = []
    for name in ("S1_neutral", "S2_big_smile", "S3_neutral"):
        lm = read_landmarks(SCANS / f"{name}_landmarks.json")
        known = [n for n in lm.names if n in t.landmark_names]
        half = [n for n in known if n not in partners or n < partners[n]]
        proposed = mirrored_landmarks(lm.subset(half), t)
        assert set(proposed) == {partners[n] for n in half if n in partners}
        errors = [np.linalg.norm(p - lm.positions[lm.names.index(n)]) for n, p in proposed.items()]
        medians.append(np.median(errors))
    # The faces are not symmetric, and the picks carry noise: a proposal, a few mm off.
    assert max(medians) < 3.5
    # Too few picks, picks in one plane, or none on the midline fix no plane: no proposal.
    lm = read_landmarks(SCANS / "S1_neutral_landmarks.json")
    assert mirrored_landmarks(lm.subset(["ibug68_30", "ibug68_36", "ibug68_39"]), t) == {}
    assert mirrored_landmarks(lm.subset([f"ibug68_{k:02d}" for k in range(8)]), t) == {}
    one_side = lm.subset(["ibug68_36", "ibug68_39", "ibug68_48", "ibug68_31", "ibug68_17"])
    assert mirrored_landmarks(one_side, t) == {}
