"""The default template's anatomy: landmark sets, regions, mirror map, and fitting with each set."""

import json

import numpy as np
import pytest
from conftest import ROOT

from mimic.operators import FitOptions, Landmarks, fit
from mimic.operators.evaluate import fidelity
from mimic.operators.perturb import simulated_picks

MUSCLES = (
    "orbicularis_oris",
    "zygomaticus_major",
    "zygomaticus_minor",
    "masseter",
    "depressor_anguli_oris",
    "orbicularis_oculi",
    "frontalis",
)


def test_landmark_sets(template):
    sets = template.landmark_sets
    assert len(sets["ibug68"]) == 68 and len(sets["registration13"]) == 13
    assert len(sets["full128"]) == 128 == len(template.landmark_names)
    assert set(sets["registration13"]) <= set(sets["ibug68"])
    corners = template.landmark_corners[:, 0]
    assert len(set(corners.tolist())) == 128  # no two landmarks on one vertex
    # The regions the thesis names for the lips: 7 over the upper lip, 9 under the lower lip.
    assert sum(n.startswith("upper_lip_region_") for n in template.landmark_names) == 7
    assert sum(n.startswith("lower_lip_region_") for n in template.landmark_names) == 9
    for name in template.landmark_names:
        assert template.landmark_info[name]["anatomy"], name


def test_mirror_map_is_an_involution_and_mirrors_positions(template):
    m = template.at(0).mirror
    assert np.array_equal(m[m], np.arange(template.num_vertices))
    mirrored = template.vertices[m] * [-1.0, 1.0, 1.0]
    assert np.abs(mirrored - template.vertices).max() < 0.5
    midline = np.abs(template.vertices[:, 0]) < 1e-6
    assert midline.sum() > 100 and np.all(m[midline] == np.flatnonzero(midline))
    m2 = template.at(2).mirror
    rest = template.at(2).rest
    assert np.array_equal(m2[m2], np.arange(len(rest)))
    assert np.abs(rest[m2] * [-1.0, 1.0, 1.0] - rest).max() < 0.5
    # Landmarks pair up across the midline: the right eye's outer corner mirrors the left's.
    lm = dict(zip(template.landmark_names, template.landmark_corners[:, 0]))
    assert m[lm["ibug68_36"]] == lm["ibug68_45"] and m[lm["cheekbone_R"]] == lm["cheekbone_L"]


def test_regions_are_where_the_anatomy_says(template):
    r = template.regions
    v = template.vertices
    P = dict(zip(template.landmark_names, template.landmark_positions()))
    m = template.at(0).mirror
    for muscle in MUSCLES:
        right, left = r[muscle + "_R"], r[muscle + "_L"]
        assert right.sum() > 30, muscle
        assert np.array_equal(left, right[m]), muscle  # mirror images
        assert np.all(v[right & ~left, 0] < 0), muscle  # right is the subject's right, x < 0

    def near(region, point, mm):
        return np.linalg.norm(v[r[region]] - P[point], axis=1).min() < mm

    # Zygomaticus major runs from the cheekbone to the mouth corner.
    assert near("zygomaticus_major_R", "ibug68_48", 6.0) and near(
        "zygomaticus_major_R", "cheekbone_R", 12.0
    )
    # The masseter sits over the angle of the jaw, behind the cheek, not on the lips.
    assert near("masseter_R", "ibug68_04", 12.0) and not near("masseter_R", "ibug68_48", 20.0)
    # Depressor anguli oris: from the mouth corner down toward the jaw line.
    assert near("depressor_anguli_oris_R", "ibug68_48", 6.0)
    assert v[r["depressor_anguli_oris_R"], 1].mean() < P["ibug68_48"][1]
    # The orbicularis oris rings the mouth; the orbicularis oculi rings the eye.
    for k in (48, 51, 57):
        assert near("orbicularis_oris_R", f"ibug68_{k:02d}", 2.0)
    assert near("orbicularis_oculi_R", "ibug68_36", 3.0)
    # Frontalis and the rigid forehead are above the brows; the analysis mask leaves the top out.
    brow = max(P[f"ibug68_{k}"][1] for k in range(17, 27))
    assert v[r["frontalis_R"], 1].min() > brow - 6.0
    assert v[r["rigid_forehead"], 1].min() > brow
    assert r["analysis"].sum() < r["face"].sum() and not np.any(r["analysis"] & ~r["face"])
    assert np.all(r["rigid"] == (r["rigid_forehead"] | r["rigid_nose_bridge"] | r["rigid_ears"]))
    # The fitted region leaves out what a front scanner cannot see: inside the nostrils and lips,
    # the back of the head.
    assert r["fitted"][r["face"]].mean() > 0.8
    assert not r["fitted"][np.argmin(v[:, 2])]
    for point, mm in (("ibug68_60", 4.0), ("ibug68_64", 4.0)):  # inside the mouth corners
        around = np.linalg.norm(v - P[point], axis=1) < mm
        assert r["fitted"][around].any() and not r["fitted"][around].all(), point
    assert r["border"].sum() > 0 and not np.all(r["border"])


def test_regions_survive_subdivision(template):
    for level in (1, 2):
        for name in ("zygomaticus_major_L", "fitted", "analysis"):
            refined = template.at(level).region(name)
            assert len(refined) == template.at(level).subdivision.num_refined_vertices
            assert np.array_equal(refined[: template.num_vertices], template.regions[name])
            assert refined.sum() > template.regions[name].sum() * (3.0**level)


def test_the_shipped_template_file_names_every_region(template):
    doc = json.loads((ROOT / "data/templates/ict_skin/template.json").read_text())
    assert set(doc["regions"]) == set(template.regions)
    assert all(spec["description"] for spec in doc["regions"].values())


_fits = {}


@pytest.mark.parametrize("landmark_set", ["registration13", "ibug68", "full128"])
@pytest.mark.parametrize("name", ["S1_neutral", "S3_small_smile"])
def test_fitting_with_each_landmark_set(scan_data, template, landmark_set, name):
    s = scan_data(name)
    names = template.landmark_sets[landmark_set]
    if landmark_set == "full128":
        # The shipped files carry the 68 iBUG points; the other 60 are picked from truth with the
        # same 1 mm noise and snapped to the scan, where the scan shows them.
        lm = simulated_picks(s.truth, template, names, s.mesh, noise=1.0, seed=11)
        names = lm.names
        assert 110 < len(names) <= 128
    else:
        lm = s.landmarks
    r = fit(s.mesh, lm, template, FitOptions(landmarks_used=names))
    assert r.scan_landmarks.names == names  # the report's "landmarks_used"
    left_out = set(r.landmark_check.inconsistent) if r.landmark_check else set()
    assert (r.landmark_check is None) == (len(names) < 20)  # too few to check against each other
    assert r.registration.names == [n for n in names if n not in left_out]
    assert len(left_out) <= 2
    f = fidelity(r, s.truth)
    med = f["scanned"]["correspondence"]["median"]
    # 13 points fit; 68 do better; more points do better still where they are seen.
    assert med < {"registration13": 2.5, "ibug68": 1.2, "full128": 1.0}[landmark_set], med
    assert f["flipped_triangles"] == 0


def test_many_landmarks_on_a_big_smile_leave_no_fold(scan_data, template):
    # The file's 68 points and the other 60 picked from truth: the lip-region points pull the
    # mouth corner into the scan's crease, where the snap onto the scan used to fold 13 triangles.
    s = scan_data("S2_big_smile")
    extra = [n for n in template.landmark_sets["full128"] if n not in s.landmarks.names]
    sim = simulated_picks(s.truth, template, extra, s.mesh, noise=1.0, seed=11)
    lm = Landmarks(
        list(s.landmarks.names) + sim.names, np.vstack([s.landmarks.positions, sim.positions]), "mm"
    )
    r = fit(s.mesh, lm, template, FitOptions(landmarks_used=lm.names))
    f = fidelity(r, s.truth)
    assert f["flipped_triangles"] == 0 and r.dense.folds_left == 0
    assert f["scanned"]["correspondence"]["median"] < 1.1
