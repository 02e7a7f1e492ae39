"""Expressions against the shipped truth: motion vectors of each person's smiles, stabilised on
the still parts of the head, and smiles cloned onto other people; exact properties on small
transformations of real fits; bad input; the command line."""

import sys

import numpy as np
import pytest
from conftest import SCANS, run_blender

from mimic import _core
from mimic.operators import Mesh, read_mesh, write_mesh
from mimic.operators.evaluate import scanned_mask
from mimic.operators.expression import CLONE_METHODS, Cloner, clone, motion_vectors

TRUTH = np.load(SCANS / "expression_truth.npz")
MIMIC = str(SCANS.parents[1] / "mimic")
# The pass marks (mm) over the face where both scans see it, and where the true motion exceeds
# 3 mm.
MV_MARKS = {"median": 0.8, "p95": 3.0, "moving_median": 1.5}
CLONE_MARK = 1.0


def _scanned(scan_data, name):
    s = scan_data(name)
    return scanned_mask(s.mesh, s.truth)


def _rotation(axis, degrees):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    a = np.radians(degrees)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(a) * k + (1 - np.cos(a)) * k @ k


def _heads(fitted, person, expression):
    return (
        fitted(f"{person}_neutral").vertices_in("scan"),
        fitted(f"{person}_{expression}", from_neutral=True).vertices_in("scan"),
    )


@pytest.mark.parametrize(
    "person,expression", [("S1", "big_smile"), ("S2", "small_smile"), ("S3", "big_smile")]
)
def test_motion_vectors_meet_the_pass_marks(fitted, scan_data, template, person, expression):
    neutral, smile = _heads(fitted, person, expression)
    mv = motion_vectors(neutral, smile, template)
    true = TRUTH[f"{person}_{expression}_mv"].astype(np.float64)
    m = (
        template.regions["face"]
        & _scanned(scan_data, f"{person}_neutral")
        & _scanned(scan_data, f"{person}_{expression}")
    )
    assert m.sum() > 4000
    err = np.linalg.norm(mv.vectors - true, axis=1)[m]
    moving = np.linalg.norm(true, axis=1)[m] > 3.0
    figures = {
        "median": np.median(err),
        "p95": np.percentile(err, 95),
        "moving_median": np.median(err[moving]),
    }
    for key, mark in MV_MARKS.items():
        assert figures[key] <= mark, (key, figures[key])
    # Fitted with the morphable model's expressions on the person's neutral, with room to spare
    # (0.12-0.44 mm on the six smiles; 0.46-0.72 without the model).
    assert figures["median"] < 0.5 and figures["moving_median"] < 0.7
    # Without stabilisation the head's change of pose is taken as motion, many times the error.
    plain = np.linalg.norm(mv.unstabilised - true, axis=1)[m]
    assert np.median(plain) > 4 * figures["median"]
    # The motion is real: a smile moves the mouth corners by millimetres, a big one by about a
    # centimetre.
    corners = template.landmark_positions(["ibug68_48", "ibug68_54"], mv.vectors)
    assert np.linalg.norm(corners, axis=1).min() > (8.0 if expression == "big_smile" else 3.0)


def test_motion_fades_out_beyond_the_face(fitted, template):
    neutral, smile = _heads(fitted, "S3", "big_smile")
    confined = motion_vectors(neutral, smile, template).vectors
    whole = motion_vectors(neutral, smile, template, confine=False).vectors
    kept = template.regions["face"] | template.regions["upper_face"]
    assert np.array_equal(confined[kept], whole[kept])
    far = (
        np.asarray(
            _core.distance_from_region(template.at(0).topology, template.vertices, kept, 1e9)
        )
        > 30.0
    )
    assert far.sum() > 300 and np.abs(confined[far]).max() == 0.0
    # Out there the fits' noise alone moved the whole-head vectors by half a millimetre (the
    # back of the head, which no scan sees, follows each fit's own extrapolation).
    assert np.median(np.linalg.norm(whole[far], axis=1)) > 0.4
    # The neutral plus its motion (a shape key) is the same expression again: its motion is the
    # same, and so is any clone of it.
    key = neutral + confined
    assert np.abs(motion_vectors(neutral, key, template).vectors - confined).max() < 1e-6
    cloner = Cloner(fitted("S1_neutral").vertices_in("scan"), template)
    assert np.abs(cloner.clone(neutral, key) - cloner.clone(neutral, smile)).max() < 1e-6


def test_motion_vectors_do_not_see_head_pose(fitted):
    neutral, smile = _heads(fitted, "S1", "big_smile")
    mv = motion_vectors(neutral, smile)
    r, t = _rotation([0.3, 1.0, 0.2], 25.0), np.array([40.0, -12.0, 7.0])
    turned = motion_vectors(neutral, smile @ r.T + t)
    assert np.abs(turned.vectors - mv.vectors).max() < 1e-6
    # In the neutral's frame: turning the neutral turns the vectors with it.
    both = motion_vectors(neutral @ r.T + t, smile @ r.T + t)
    assert np.abs(both.vectors - mv.vectors @ r.T).max() < 1e-6
    # A still face has no motion, stabilised or not.
    assert np.abs(motion_vectors(neutral, neutral).vectors).max() < 1e-9
    assert motion_vectors(neutral, neutral @ r.T + t).as_dict()["length_max"] < 1e-6


def _clone_error(fitted, scan_data, template, a, b, expression, method):
    sn, se = _heads(fitted, a, expression)
    target = fitted(f"{b}_neutral").vertices_in("scan")
    out = clone(sn, se, target, template, method=method)
    true = TRUTH[f"{a}_{expression}__on__{b}"].astype(np.float64) - scan_data(f"{b}_neutral").truth
    m = template.regions["face"] & _scanned(scan_data, f"{b}_neutral")
    return np.linalg.norm((out - target) - true, axis=1)[m]


@pytest.mark.parametrize("a,b", [("S1", "S2"), ("S2", "S3"), ("S3", "S1")])
def test_cloned_smiles_meet_the_pass_mark(fitted, scan_data, template, a, b):
    for expression in ("small_smile", "big_smile"):
        err = _clone_error(fitted, scan_data, template, a, b, expression, "transfer")
        assert np.median(err) <= CLONE_MARK, (expression, np.median(err))
        # The thesis method is real too: it lands near the truth, if not always as near.
        thesis = _clone_error(fitted, scan_data, template, a, b, expression, "thesis")
        assert np.median(thesis) <= 1.5


def test_cloning_follows_the_target_frame_and_intensity(fitted, template):
    sn, se = _heads(fitted, "S1", "big_smile")
    target = fitted("S2_neutral").vertices_in("scan")
    cloner = Cloner(target, template)
    full = cloner.clone(sn, se)
    # Linear in intensity: nothing at 0, half the motion at 0.5, more than all of it at 1.5.
    assert np.abs(cloner.clone(sn, se, intensity=0.0) - target).max() < 1e-9
    half = cloner.clone(sn, se, intensity=0.5)
    assert np.abs((half - target) - 0.5 * (full - target)).max() < 1e-6
    for method in CLONE_METHODS:
        out = cloner.clone(sn, se, method=method)
        r, t = _rotation([1.0, 0.2, -0.4], 40.0), np.array([-5.0, 60.0, 3.0])
        # The result is in the target's frame, whatever the frames of the inputs.
        moved = Cloner(target @ r.T + t, template).clone(sn @ r.T, se @ r.T, method=method)
        assert np.abs(moved - (out @ r.T + t)).max() < 1e-5, method
        # A source that does not move clones to the target neutral; the thesis's smoothing
        # (eq. 3.12, on the whole result) smooths even a still face.
        still = (
            target
            if method != "thesis"
            else _core.laplacian_smooth(target, template.at(0).topology, 0.5, 1)
        )
        assert np.abs(cloner.clone(sn, sn, method=method) - still).max() < 1e-6, method


def test_bad_input_is_refused_with_a_clear_error(fitted, template):
    sn, se = _heads(fitted, "S1", "small_smile")
    target = fitted("S2_neutral").vertices_in("scan")
    with pytest.raises(ValueError, match="share one mesh"):
        motion_vectors(sn, se[:-10])
    with pytest.raises(ValueError, match="no subdivision of template ict_skin"):
        motion_vectors(sn[:468], se[:468])
    bad = se.copy()
    bad[100, 1] = np.nan
    with pytest.raises(ValueError, match="`expression` contains NaN"):
        motion_vectors(sn, bad)
    with pytest.raises(ValueError, match="`target_neutral` contains NaN or infinity"):
        Cloner(np.where(np.arange(len(target))[:, None] == 5, np.inf, target), template)
    for intensity in (np.nan, np.inf, "a lot"):
        with pytest.raises(ValueError, match="`intensity`"):
            clone(sn, se, target, template, intensity=intensity)
    with pytest.raises(ValueError, match="`method`"):
        clone(sn, se, target, template, method="copy")
    with pytest.raises(ValueError, match="share one mesh"):
        clone(sn, se[:-1], target, template)
    with pytest.raises(
        ValueError, match="`target_neutral` has 11247 vertices, which is no subdivision"
    ):
        clone(sn, se, target[:-1], template)


def _write_heads(tmp_path, fitted, person, expression, target="S2"):
    paths = {}
    for key, res in (
        ("n", fitted(f"{person}_neutral")),
        ("e", fitted(f"{person}_{expression}", from_neutral=True)),
        ("t", fitted(f"{target}_neutral")),
    ):
        paths[key] = tmp_path / f"{key}.ply"
        write_mesh(paths[key], res.mesh("scan"))
    return paths


def _run(*args):
    import subprocess

    return subprocess.run(
        [sys.executable, MIMIC, *map(str, args)], capture_output=True, text=True, timeout=300
    )


def test_the_expression_and_clone_commands(tmp_path, fitted, template):
    p = _write_heads(tmp_path, fitted, "S1", "big_smile")
    meta = read_mesh(p["n"]).meta
    assert {k: meta[k] for k in ("template", "level", "frame")} == {
        "template": "ict_skin",
        "level": 0,
        "frame": "scan",
    }
    # The head's pose: a rotation (template from scan) and the scan's unit in mm.
    rotation = np.array([float(x) for x in meta["template_rotation"].split(",")]).reshape(3, 3)
    assert np.allclose(rotation @ rotation.T, np.eye(3), atol=1e-9) and meta["mm_per_unit"] == 1
    r = _run(
        "expression", "--neutral", p["n"], "--expression", p["e"], "--out", tmp_path / "mv.npz"
    )
    assert r.returncode == 0, r.stderr
    saved = np.load(tmp_path / "mv.npz")
    n, e = read_mesh(p["n"]).vertices, read_mesh(p["e"]).vertices
    assert saved["motion_vectors"].shape == (11248, 3)
    assert np.abs(saved["motion_vectors"] - motion_vectors(n, e, template).vectors).max() < 1e-9
    assert np.abs(saved["unstabilised"] - (e - n)).max() < 1e-9
    r = _run(
        "clone",
        "--source-neutral",
        p["n"],
        "--source-expression",
        p["e"],
        "--target-neutral",
        p["t"],
        "--out",
        tmp_path / "c.ply",
        "--intensity",
        "0.5",
    )
    assert r.returncode == 0, r.stderr
    out = read_mesh(tmp_path / "c.ply")
    t = read_mesh(p["t"]).vertices
    assert out.meta["template"] == "ict_skin"
    assert np.abs(out.vertices - clone(n, e, t, template, intensity=0.5)).max() < 1e-9


def test_fitting_an_expression_from_the_neutral_on_the_command_line(tmp_path, fitted, scan_data):
    p = _write_heads(tmp_path, fitted, "S3", "small_smile")
    s = scan_data("S3_small_smile")
    r = _run(
        "fit",
        s.mesh_path,
        "-l",
        s.landmarks_path,
        "--neutral",
        p["n"],
        "-o",
        tmp_path / "e.ply",
        "--frame",
        "scan",
        "-q",
    )
    assert r.returncode == 0, r.stderr
    assert np.abs(read_mesh(tmp_path / "e.ply").vertices - read_mesh(p["e"]).vertices).max() < 1e-6


def test_the_commands_refuse_bad_heads(tmp_path, fitted):
    p = _write_heads(tmp_path, fitted, "S1", "small_smile")
    other = read_mesh(p["e"])
    write_mesh(
        tmp_path / "other.ply", Mesh(other.vertices, other.faces, {"template": "mediapipe_face"})
    )
    r = _run(
        "expression",
        "--neutral",
        p["n"],
        "--expression",
        tmp_path / "other.ply",
        "-o",
        tmp_path / "mv.npz",
    )
    assert r.returncode == 2 and "different templates" in r.stderr, r.stderr
    bad = read_mesh(p["t"])
    bad.vertices[7] = np.nan
    write_mesh(tmp_path / "nan.ply", bad)
    r = _run(
        "clone",
        "--source-neutral",
        p["n"],
        "--source-expression",
        p["e"],
        "--target-neutral",
        tmp_path / "nan.ply",
        "-o",
        tmp_path / "c.ply",
    )
    assert r.returncode == 2 and "nan.ply" in r.stderr and "NaN" in r.stderr, r.stderr
    r = _run(
        "clone",
        "--source-neutral",
        p["n"],
        "--source-expression",
        p["e"],
        "--target-neutral",
        p["t"],
        "-o",
        tmp_path / "c.ply",
        "--intensity",
        "inf",
    )
    assert r.returncode == 2 and "intensity" in r.stderr, r.stderr
    half = Mesh(other.vertices[:5000], np.zeros((0, 3), np.int32))
    write_mesh(tmp_path / "half.ply", half)
    r = _run(
        "expression",
        "--neutral",
        p["n"],
        "--expression",
        tmp_path / "half.ply",
        "-o",
        tmp_path / "mv.npz",
    )
    assert r.returncode == 2 and "share one mesh" in r.stderr, r.stderr
    assert not (tmp_path / "mv.npz").exists() and not (tmp_path / "c.ply").exists()


def test_the_clone_command_inside_blender(tmp_path, fitted):
    p = _write_heads(tmp_path, fitted, "S2", "big_smile", target="S3")
    args = ["--source-neutral", p["n"], "--source-expression", p["e"], "--target-neutral", p["t"]]
    assert _run("clone", *args, "-o", tmp_path / "py.ply").returncode == 0
    r = run_blender(
        "--python", MIMIC, "--", "clone", *map(str, args), "-o", str(tmp_path / "bl.ply")
    )
    assert r.returncode == 0, r.stdout + r.stderr
    assert (
        np.abs(
            read_mesh(tmp_path / "bl.ply").vertices - read_mesh(tmp_path / "py.ply").vertices
        ).max()
        < 1e-6
    )


def test_the_neutral_may_be_given_in_any_frame(fitted, scan_data, template):
    # A fitted neutral in the template frame (mm, sized to the template) or in its scan's frame
    # gives the same expression fit: the model measures the person's size on the expression
    # scan itself. (Holding the neutral's scale instead put S2's smile 6% too small from a
    # template-frame neutral: motion vectors 3.5 mm off.)
    from mimic.operators import FitOptions, fit

    neutral = fitted("S2_neutral")
    s = scan_data("S2_big_smile")
    in_scan = fitted("S2_big_smile", from_neutral=True).vertices_in("scan")
    from_template = fit(
        s.mesh, s.landmarks, template, FitOptions(neutral=neutral.vertices)
    ).vertices_in("scan")
    assert np.abs(from_template - in_scan)[template.regions["face"]].max() < 0.05


def test_every_fold_of_a_fit_is_taken_out_by_the_least_change(
    fitted, scan_data, template, monkeypatch
):
    # A fold (a big smile's mouth corner) is opened where it is, not replaced by a copy of the
    # reference's shape, which put the mouth corners of people of another family back where
    # they were at rest (docs/fidelity.md, items 6 to 9; the repair itself is tested in the
    # core's FoldRepair tests). Every repair takes that path, from a neutral and from the
    # generic head alike.
    from mimic.operators import FitOptions, fit, repair

    neutral = fitted("S1_neutral").vertices_in("scan")
    unfold, calls = repair.core.unfold, []

    def recording(*args, keep_motion=False, **kwargs):
        calls.append(keep_motion)
        return unfold(*args, keep_motion=keep_motion, **kwargs)

    monkeypatch.setattr(repair.core, "unfold", recording)
    s = scan_data("S1_big_smile")
    fit(s.mesh, s.landmarks, template, FitOptions(neutral=neutral))
    assert calls and all(calls)
    calls.clear()
    fit(s.mesh, s.landmarks, template, FitOptions())
    assert calls and all(calls)


def test_arkit_names_come_from_the_model_s_expressions(template):
    from mimic.operators.arkit import ARKIT_NAMES, arkit_shapes, arkit_sources

    model = template.morphable_model()
    names = [n for n, e in zip(model.names, model.is_expression) if e]
    sources = arkit_sources(names)
    assert len(ARKIT_NAMES) == 52 and len(sources) == 51
    assert set(ARKIT_NAMES) - set(sources) == {"tongueOut"}
    assert sources["browInnerUp"] == ("browInnerUp_L", "browInnerUp_R")
    assert sources["mouthSmileLeft"] == ("mouthSmile_L",) and sources["jawOpen"] == ("jawOpen",)
    # On the generic head itself the transfer gives back the model's own shape, nearly.
    shapes = arkit_shapes(template.vertices, template)
    k = list(model.names).index("jawOpen")
    expected = template.vertices + model.basis[:, :, k]
    chin = template.landmark_corners[8, 0]
    assert shapes["jawOpen"][chin, 1] - template.vertices[chin, 1] < -10.0  # down, in mm
    assert np.linalg.norm(shapes["jawOpen"][chin] - expected[chin]) < 2.0
