"""The command line, run as a user runs it: ./mimic under /usr/bin/python3 and inside blender -b."""

import json
import shutil
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT, SCANS, run_blender

from mimic.operators import load_template, read_mesh

MIMIC = str(ROOT / "mimic")
#: The interpreter Debian's Blender runs on, with the NumPy it sees.
BLENDER_PYTHON = "/usr/bin/python3"
SCAN = str(SCANS / "S2_small_smile.ply.xz")
LANDMARKS = str(SCANS / "S2_small_smile_landmarks.json")


def run(*args, python=sys.executable):
    return subprocess.run([python, MIMIC, *args], capture_output=True, text=True, timeout=300)


def test_fit_writes_the_head_and_a_report(tmp_path):
    # nicp's sparse stage is the RBF warp, which interpolates the landmarks (checked below).
    r = run(
        "fit",
        SCAN,
        "--landmarks",
        LANDMARKS,
        "--out",
        str(tmp_path / "s.ply"),
        "--report",
        str(tmp_path / "r.json"),
        "--frame",
        "scan",
        "--until",
        "sparse",
        "--method",
        "nicp",
    )
    assert r.returncode == 0, r.stderr
    assert "100%" in r.stderr  # the progress bar
    r = run(
        "fit",
        SCAN,
        "-l",
        LANDMARKS,
        "-o",
        str(tmp_path / "t.obj"),
        "--frame",
        "template",
        "--until",
        "sparse",
        "-q",
        "--method",
        "nicp",
    )
    assert r.returncode == 0, r.stderr
    doc = json.loads((tmp_path / "r.json").read_text())
    scan_frame = read_mesh(tmp_path / "s.ply").vertices
    template_frame = read_mesh(tmp_path / "t.obj").vertices
    # An OBJ keeps the template's UV layout (to the six decimals it writes).
    assert np.abs(read_mesh(tmp_path / "t.obj").corner_uv - load_template().corner_uv).max() < 1e-6
    assert len(scan_frame) == 11248 and doc["output"]["vertices"] == 11248
    # The two frames differ by exactly the reported registration.
    m = np.asarray(doc["registration"]["template_from_scan"])
    assert np.abs(scan_frame @ m[:3, :3].T + m[:3, 3] - template_frame).max() < 1e-4
    # Vertex i is template vertex i: the landmark vertices sit on the registered landmarks.
    picked = np.array([p["position"] for p in json.loads(open(LANDMARKS).read())["landmarks"]])
    ids = [
        p["vertex"]
        for p in json.loads((ROOT / "data/templates/ict_skin/template.json").read_text())[
            "landmarks"
        ]
    ][:68]
    assert np.abs(scan_frame[ids] - picked).max() < 1e-4
    assert doc["registration"]["detected_units"] == "mm"
    assert len(doc["landmarks"]) == 68 and "register" in doc["timings_ms"]
    assert doc["stages"] == ["register", "check_landmarks", "sparse", "refine"]
    assert doc["plan"]["stages"] == doc["stages"] and doc["quality"] is None


def test_the_full_fit_reports_its_quality(tmp_path):
    r = run(
        "fit",
        SCAN,
        "-l",
        LANDMARKS,
        "-o",
        str(tmp_path / "s.ply"),
        "-r",
        str(tmp_path / "r.json"),
        "-q",
    )
    assert r.returncode == 0, r.stderr
    doc = json.loads((tmp_path / "r.json").read_text())
    assert doc["stages"] == [
        "register",
        "check_landmarks",
        "sparse",
        "dense",
        "refine",
        "snap",
        "repair",
    ]
    # The plan says what ran, with the core's settings: the model method's ICP departs from the
    # core's defaults in its stiffness schedule and landmark weight only.
    plan = doc["plan"]
    assert plan["method"] == "model" and plan["stages"] == doc["stages"]
    assert (
        plan["dense"]["stiffness"] == [10.0, 3.0, 1.0] and plan["dense"]["landmark_weight"] == 0.1
    )
    assert plan["dense"]["point_to_plane"] == 0.9 and plan["sparse"]["kind"] == "model"
    assert plan["snap"]["rejection"] == {
        "max_distance": 10.0,
        "max_normal_angle_deg": 60.0,
        "reject_boundary": True,
    }
    q = doc["quality"]
    assert q["fit_to_scan"]["median"] < 0.05 and q["scan_to_fit"]["median"] < 0.2
    assert q["flipped_triangles"] == 0
    assert 0.0 < q["rejected_fraction"] < 0.5
    assert set(q["rejected"]) == {"no_match", "too_far", "normals_disagree", "on_scan_boundary"}
    assert {"scan_bvh", "model", "nicp", "snap"} <= set(doc["timings_ms"])
    assert doc["method"]["name"] == "model" and doc["sparse"] is None
    m = doc["model"]
    assert len(m["identity"]) == 100 and m["model"] == "ICT-FaceKit light"
    assert m["scan_orientation"] == "outward"
    # The expressions it combined folded the inner lips (13 triangles here), and the repair took
    # them out before the ICP; the smile it found is S2's: mouthSmile 0.6 left, 0.3 right.
    assert m["folds_removed"] > 0
    assert 0.45 < m["expressions"]["mouthSmile_L"] < 0.75
    assert 0.15 < m["expressions"]["mouthSmile_R"] < 0.45
    # The landmark vertices now follow the scan, a little off the picked points (1 mm noise).
    rows = doc["landmarks"]
    assert np.median([row["final_mm"] for row in rows]) < 1.5


@pytest.mark.parametrize("method", ["nicp", "thesis"])
def test_fit_subdivided(tmp_path, method):
    r = run(
        "fit",
        SCAN,
        "-l",
        LANDMARKS,
        "-o",
        str(tmp_path / "s.ply"),
        "-s",
        "2",
        "--method",
        method,
        "-q",
    )
    if method == "thesis":
        # The thesis's cylindrical projection turns triangles over where rays graze the
        # surface; the verdict says so (exit 3, written anyway).
        assert r.returncode == 3 and "triangles are turned over" in r.stderr, r.stderr
    else:
        assert r.returncode == 0, r.stderr
    assert read_mesh(tmp_path / "s.ply").num_vertices == 178726


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda p: p.unlink(), "no landmark file"),
        (
            lambda p: p.write_text(
                '{"units": "mm", "landmarks": [{"name": "ibug68_30", "position": [0, 0, 0]},'
                ' {"name": "ibug68_08", "position": [0, -60, 0]}]}'
            ),
            "registration needs at least 4 landmarks that are not all in one plane, got 2",
        ),
        (
            lambda p: p.write_text('{"units": "leagues", "landmarks": []}'),
            "unknown units 'leagues'",
        ),
    ],
)
def test_bad_input_exits_2_with_a_message(tmp_path, mutate, message):
    lm = tmp_path / "l.json"
    shutil.copy(LANDMARKS, lm)
    mutate(lm)
    r = run("fit", SCAN, "-l", str(lm), "-o", str(tmp_path / "o.ply"), "-q")
    assert r.returncode == 2
    assert message in r.stderr
    assert not (tmp_path / "o.ply").exists()


def test_register_and_subdivide_commands(tmp_path):
    r = run("register", SCAN, "-l", LANDMARKS, "-o", str(tmp_path / "reg.ply"))
    assert r.returncode == 0, r.stderr
    assert read_mesh(tmp_path / "reg.ply").num_vertices == read_mesh(SCAN).num_vertices
    tet = tmp_path / "tet.obj"
    tet.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n")
    r = run("subdivide", str(tet), "--level", "2", "-o", str(tmp_path / "tet2.ply"))
    assert r.returncode == 0, r.stderr
    assert read_mesh(tmp_path / "tet2.ply").num_faces == 64


@pytest.mark.skipif(shutil.which("blender") is None, reason="Blender is not installed")
def test_the_same_command_inside_blender(tmp_path):
    """Blender runs the command on the interpreter and NumPy it was built with, so the reference
    is the command line on that same interpreter, whichever Python runs this test (the NumPy 2
    tier runs it too). With one NumPy and one core on both sides the results are the same
    bytes: what this checks is Blender's side of the command line, not NumPy's rounding."""
    out_py, out_bl = tmp_path / "py.ply", tmp_path / "bl.ply"
    probe = run_blender(
        "--python-expr",
        "import sys, numpy; print('numpy', numpy.__version__, "
        "numpy.__file__, sys.version_info[:2])",
    )
    blender_numpy = next(line for line in probe.stdout.splitlines() if line.startswith("numpy "))
    python = BLENDER_PYTHON
    mine = subprocess.run(
        [
            python,
            "-c",
            "import sys, numpy; print('numpy', numpy.__version__, "
            "numpy.__file__, sys.version_info[:2])",
        ],
        capture_output=True,
        text=True,
    ).stdout.strip()
    assert mine == blender_numpy, f"Blender runs {blender_numpy}, {python} has {mine}"
    assert run("fit", SCAN, "-l", LANDMARKS, "-o", str(out_py), "-q", python=python).returncode == 0
    r = run_blender("--python", MIMIC, "--", "fit", SCAN, "-l", LANDMARKS, "-o", str(out_bl), "-q")
    assert r.returncode == 0, r.stdout + r.stderr
    assert out_bl.read_bytes() == out_py.read_bytes()
    r = run_blender(
        "--python", MIMIC, "--", "fit", "/no/such/scan.ply", "-l", LANDMARKS, "-o", str(out_bl)
    )
    assert r.returncode == 2 and "no mesh file" in r.stderr


def test_a_custom_template_fits_through_the_command_line(tmp_path):
    """The MediaPipe face: another topology, eleven landmarks named after iBUG points, one
    region."""
    r = run(
        "fit",
        str(SCANS / "S2_neutral.ply.xz"),
        "-l",
        str(SCANS / "S2_neutral_landmarks.json"),
        "--template",
        str(ROOT / "data/templates/mediapipe_face/template.json"),
        "--landmarks-used",
        "template",
        "-o",
        str(tmp_path / "mp.ply"),
        "-r",
        str(tmp_path / "mp.json"),
        "-q",
    )
    assert r.returncode == 0, r.stderr
    doc = json.loads((tmp_path / "mp.json").read_text())
    assert doc["template"]["name"] == "mediapipe_face" and doc["output"]["vertices"] == 468
    assert len(doc["landmarks_used"]) == 11
    assert (
        doc["quality"]["fit_to_scan"]["median"] < 0.05 and doc["quality"]["flipped_triangles"] == 0
    )
    # Without choosing the landmarks, the 57 iBUG points it does not define are named.
    r = run(
        "fit",
        str(SCANS / "S2_neutral.ply.xz"),
        "-l",
        str(SCANS / "S2_neutral_landmarks.json"),
        "--template",
        "mediapipe_face",
        "-o",
        str(tmp_path / "x.ply"),
        "-q",
    )
    assert r.returncode == 2 and "not defined on template mediapipe_face: ibug68_00" in r.stderr
