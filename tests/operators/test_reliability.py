"""No input crashes the core, no file is lost, every failure is a clear error with its exit
status, and a fit that its own figures call poor says so.

Each case checks the message, the exit status, and that every file that existed before is the
same bytes after (the inputs, and an earlier output under the same name)."""

import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
from conftest import BUILD, ROOT, SCANS

MIMIC = str(ROOT / "mimic")
SCAN = SCANS / "S2_small_smile.ply.xz"
LANDMARKS = SCANS / "S2_small_smile_landmarks.json"
NEUTRAL = SCANS / "S1_neutral.ply.xz"
NEUTRAL_LANDMARKS = SCANS / "S1_neutral_landmarks.json"


def run(*args, preexec=None, timeout=300, env=None):
    return subprocess.run(
        [sys.executable, MIMIC, *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
        preexec_fn=preexec,
        env=env,
    )


def snapshot(*folders):
    """Every file below the folders, name -> bytes."""
    out = {}
    for folder in folders:
        for p in sorted(folder.rglob("*")):
            if p.is_file():
                out[p] = p.read_bytes()
    return out


@pytest.fixture
def work(tmp_path):
    """A folder with copies of one scan and its landmarks, and an earlier output in it."""
    for src in (SCAN, LANDMARKS):
        shutil.copy(src, tmp_path / src.name)
    (tmp_path / "old.ply").write_bytes(b"an earlier result that must survive")
    return tmp_path


def no_temporary_files(folder):
    return [p.name for p in folder.rglob("*") if p.name.startswith(".mimic-tmp-")] == []


# --- the native module: inputs that used to crash the process -------------------------------

NATIVE_CASES = {
    "far index": ("core.face_normals(V, np.array([[0, 1, 10**9]]))", "refers to vertex 1000000000"),
    "near index": (
        "core.vertex_normals(V, np.array([[0, 1, 4]]))",
        "refers to vertex 4, outside [0, 4)",
    ),
    "negative index": (
        "core.count_flipped_triangles(V, V, np.array([[0, -1, 2]]))",
        "refers to vertex -1",
    ),
    "int64 index that wraps": (
        "core.face_normals(V, np.array([[0, 1, 2**32 + 2]]))",
        "does not fit in 32 bits",
    ),
    "float index": (
        "core.face_normals(V, np.array([[0, 1, 2.5]]))",
        "should be integers, dtype is float64",
    ),
    "empty bounded least squares": (
        "print('solution', core.bounded_least_squares(np.zeros((0, 0)), np.zeros(0), np.zeros(0), "
        "np.zeros(0)).shape)",
        None,
    ),
    "huge origin for Embree": (
        "core.TriangleBvh(V, T).ray_cast(np.full((1, 3), 1e154), np.ones((1, 3)))",
        "coordinate of 1e+154, beyond the +-1e9",
    ),
    "huge vertex for Embree": ("core.TriangleBvh(V * 1e200, T)", "beyond the +-1e9"),
    "huge normal projection": (
        "core.normal_projection(core.TriangleBvh(V, T), np.full((2, 3), -1e154), np.ones((2, 3)))",
        "beyond the +-1e9",
    ),
    "huge cylinder axis": (
        "core.cylindrical_projection(core.TriangleBvh(V, T), V, np.full(3, 1e300), np.ones(3))",
        "axis_point row 0 has a coordinate of 1e+300",
    ),
    "endless smoothing": (
        "core.laplacian_smooth(V, core.MeshTopology(4, T), 0.5, 2**31 - 1)",
        "iterations is 2147483647, should lie in [0, 10000]",
    ),
    "endless ICP": (
        "o = core.NonrigidIcpOptions(); o.iterations_per_stage = 2**31 - 1\n"
        "core.NonrigidIcp(4, T).fit(V, V, core.TriangleBvh(V, T), np.zeros((0, 3), np.int32), "
        "np.zeros((0, 3)), np.zeros((0, 3)), np.ones(4, bool), o)",
        "should lie in [1, 1000]",
    ),
    "a topology of 2^31 vertices": ("core.MeshTopology(2**31 - 1, T)", "more than the 134217728"),
    "points of the wrong shape": (
        "core.face_normals(np.zeros((4, 2)), T)",
        "points should have shape (N, 3), shape is (4, 2)",
    ),
    "a model with an index out of range": (
        "core.fit_shape_model(V, np.zeros((12, 1), np.float32), np.ones(1), np.ones(1), "
        "-np.ones(1), np.ones(1), np.array([[0, 1, 7]]), np.ones(4, bool), core.TriangleBvh(V, T), "
        "np.zeros((0, 3), np.int32), np.zeros((0, 3)), np.zeros((0, 3)), "
        "core.ShapeModelFitOptions())",
        "fit_shape_model: triangles row 0 refers to vertex 7",
    ),
}


@pytest.mark.parametrize("case", sorted(NATIVE_CASES))
def test_the_core_refuses_what_used_to_crash_it(case):
    """Each in a process of its own, so that a crash fails this test instead of the session."""
    code, message = NATIVE_CASES[case]
    body = textwrap.indent(code, "    ")
    script = (
        f"import sys\nsys.path.insert(0, {str(BUILD)!r})\n"
        "import numpy as np\nfrom mimic import _core as core\n"
        "V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])\n"
        "T = np.array([[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]], np.int32)\n"
        f"try:\n{body}\nexcept core.InvalidInput as e:\n    print('refused:', e)\n"
    )
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, f"the process died ({r.returncode}): {r.stderr[-2000:]}"
    if message is None:
        assert "solution (0,)" in r.stdout
    else:
        assert "refused:" in r.stdout and message in r.stdout, r.stdout + r.stderr


def test_a_short_fuzzing_run_finds_no_crash_or_hang(tmp_path):
    """2,000 structured random calls over every entry point (tests/fuzz/README.md has the long
    campaign); a crash or a hang of over 10 s fails, and its case is saved."""
    r = subprocess.run(
        [
            sys.executable,
            str(ROOT / "tests/fuzz/fuzz_native.py"),
            "--calls",
            "2000",
            "--batch",
            "1000",
            "--seed",
            "11",
            "--crash-dir",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0 and "0 crashes, 0 hangs" in r.stdout, r.stdout[-3000:] + r.stderr
    counts = [line for line in r.stdout.splitlines() if line.startswith("| all |")]
    assert counts and int(counts[0].split("|")[2]) == 2000


# --- the command line: outputs that would destroy an input ----------------------------------


@pytest.mark.parametrize(
    "outputs, message",
    [
        (lambda w: ["-o", w / SCAN.name], "--out {} is the input the scan"),
        (lambda w: ["-o", w / LANDMARKS.name], "is the input --landmarks"),
        (lambda w: ["-o", w / "a.ply", "-r", w / "a.ply"], "--report and --out are the same file"),
        (lambda w: ["-o", w / "h.ply", "-r", w / LANDMARKS.name], "is the input --landmarks"),
        (lambda w: ["-o", w], "is a folder; give a file name"),
        (lambda w: ["-o", "/proc/mimic/head.ply"], "the folder /proc is not writable"),
        (lambda w: ["-o", w / "head.stl"], "can write .ply or .obj"),
    ],
)
def test_clashing_or_unwritable_outputs_are_refused_before_any_work(work, outputs, message):
    before = snapshot(work)
    args = outputs(work)
    t0 = time.perf_counter()
    r = run("fit", work / SCAN.name, "-l", work / LANDMARKS.name, *args, "-q")
    assert r.returncode == 2, r.stderr
    want = message.format(args[1]) if "{}" in message else message
    assert want in r.stderr, r.stderr
    assert snapshot(work) == before and no_temporary_files(work)
    if "stl" not in message:
        assert time.perf_counter() - t0 < 20  # refused up front, not after a fit


def test_expression_and_clone_refuse_to_overwrite_their_inputs(tmp_path):
    a = tmp_path / "a.ply"
    assert run("fit", SCAN, "-l", LANDMARKS, "-o", a, "--until", "sparse", "-q").returncode == 0
    before = snapshot(tmp_path)
    r = run("expression", "--neutral", a, "--expression", a, "-o", a)
    assert r.returncode == 2 and "--out" in r.stderr and "is the input --neutral" in r.stderr
    r = run(
        "clone", "--source-neutral", a, "--source-expression", a, "--target-neutral", a, "-o", a
    )
    assert r.returncode == 2 and "is the input --source-neutral" in r.stderr
    assert snapshot(tmp_path) == before


def test_expression_writes_exactly_the_file_it_names(tmp_path):
    a = tmp_path / "a.ply"
    assert run("fit", SCAN, "-l", LANDMARKS, "-o", a, "--until", "sparse", "-q").returncode == 0
    r = run("expression", "--neutral", a, "--expression", a, "-o", tmp_path / "motion")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "motion").is_file() and not (tmp_path / "motion.npz").exists()
    assert r.stdout.startswith(f"{tmp_path / 'motion'}:")
    assert np.load(tmp_path / "motion")["motion_vectors"].shape == (11248, 3)


# --- the command line: bad input files get a message, not a traceback -----------------------


def _truncated_ply(w):
    p = w / "cut.ply"
    write_small_ply(p)
    p.write_bytes(p.read_bytes()[:-7])
    return p


def write_small_ply(path):
    from mimic.operators import Mesh, write_mesh

    write_mesh(path, Mesh(np.eye(3), [[0, 1, 2]]))


def _file(path, data):
    path.write_bytes(data)
    return path


@pytest.mark.parametrize(
    "scan, message",
    [
        (
            lambda w: _file(w / "s.ply.xz", b"\xfd7zXZ\x00 not really"),
            "the .xz compression is corrupt or truncated",
        ),
        (
            lambda w: _file(w / "s.ply.gz", b"\x1f\x8b\x08 broken"),
            "the .gz compression is corrupt or truncated",
        ),
        (
            lambda w: shutil.copy(SCAN, w / "scan") and w / "scan",
            "the file name has no suffix to tell its format",
        ),
        (_truncated_ply, "cut.ply: the file ends inside"),
        (lambda w: w, "is a folder, not a mesh file"),
    ],
)
def test_unreadable_scans_are_named(work, scan, message):
    path = scan(work)
    before = snapshot(work)
    r = run("fit", path, "-l", work / LANDMARKS.name, "-o", work / "o.ply", "-q")
    assert r.returncode == 2, r.stderr
    assert message in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert snapshot(work) == before


def test_a_landmark_file_that_is_not_text_is_named(work):
    bad = work / "bad_landmarks.json"
    bad.write_bytes(bytes(range(256)))
    r = run("fit", work / SCAN.name, "-l", bad, "-o", work / "o.ply", "-q")
    assert (
        r.returncode == 2 and "bad_landmarks.json: not a landmark file (not UTF-8 text" in r.stderr
    )


# --- landmarks that cannot fix a head, or that belong elsewhere -------------------------------


def landmark_file(path, source=LANDMARKS, keep=None, move=None, scale=1.0, units=None):
    doc = json.loads(source.read_text())
    if keep is not None:
        doc["landmarks"] = [lm for lm in doc["landmarks"] if lm["name"] in keep]
    for lm in doc["landmarks"]:
        lm["position"] = [x * scale + (move or 0) for x in lm["position"]]
    if units:
        doc["units"] = units
    path.write_text(json.dumps(doc))
    return path


@pytest.mark.parametrize(
    "make, message",
    [
        (
            lambda w: landmark_file(w / "3.json", keep={"ibug68_36", "ibug68_45", "ibug68_30"}),
            "needs at least 4 landmarks that are not all in one plane, got 3",
        ),
        (
            lambda w: landmark_file(
                w / "flat.json", keep={"ibug68_36", "ibug68_45", "ibug68_48", "ibug68_54"}
            ),
            "landmarks lie nearly in one plane",
        ),
        (
            lambda w: landmark_file(w / "far.json", move=1000.0),
            "mm (median) from the scan's surface, so they are not in the scan's frame",
        ),
        (
            lambda w: landmark_file(w / "cm.json", scale=0.1, units="cm"),
            "but times 10 they lie on it",
        ),
    ],
)
def test_landmarks_that_cannot_fix_the_head_are_refused(work, make, message):
    lm = make(work)
    before = snapshot(work)
    for command in (
        ["fit", work / SCAN.name, "-l", lm, "-o", work / "o.ply", "-q"],
        ["register", work / SCAN.name, "-l", lm, "-o", work / "o.ply"],
    ):
        r = run(*command)
        assert r.returncode == 2, (command, r.stderr)
        assert message in r.stderr, r.stderr
    assert snapshot(work) == before


def test_the_four_flat_corners_are_refused_but_not_with_the_nose_tip(work):
    corners = {"ibug68_36", "ibug68_45", "ibug68_48", "ibug68_54"}
    lm = landmark_file(work / "5.json", keep=corners | {"ibug68_30", "ibug68_08"})
    r = run("register", work / SCAN.name, "-l", lm, "-o", work / "o.ply")
    assert r.returncode == 0, r.stderr


# --- results judged before they are called a success ------------------------------------------


def sphere_scan(folder):
    """A ball where a face should be, and the shipped landmarks pushed onto it."""
    from mimic.operators import Mesh, write_mesh

    doc = json.loads(NEUTRAL_LANDMARKS.read_text())
    picks = np.array([lm["position"] for lm in doc["landmarks"]])
    c = picks.mean(axis=0)
    lat, lon = np.meshgrid(
        np.linspace(0.02, np.pi - 0.02, 60), np.linspace(0, 2 * np.pi, 120, endpoint=False)
    )
    v = np.stack([np.sin(lat) * np.cos(lon), np.cos(lat), np.sin(lat) * np.sin(lon)], -1)
    v = (v.transpose(1, 0, 2).reshape(-1, 3)) * 90 + c
    m = 120
    faces = [[i * m + j, (i + 1) * m + j, i * m + (j + 1) % m] for i in range(59) for j in range(m)]
    faces += [
        [i * m + (j + 1) % m, (i + 1) * m + j, (i + 1) * m + (j + 1) % m]
        for i in range(59)
        for j in range(m)
    ]
    write_mesh(folder / "ball.ply", Mesh(v, faces))
    for lm in doc["landmarks"]:
        p = np.array(lm["position"]) - c
        lm["position"] = list(c + 90 * p / np.linalg.norm(p))
    (folder / "ball_landmarks.json").write_text(json.dumps(doc))
    return folder / "ball.ply", folder / "ball_landmarks.json"


def test_a_ball_fitted_as_a_face_is_written_but_flagged(tmp_path):
    ball, lm = sphere_scan(tmp_path)
    r = run("fit", ball, "-l", lm, "-o", tmp_path / "o.ply", "-r", tmp_path / "r.json", "-q")
    assert r.returncode == 3, r.stderr
    # The head is bent toward the ball, and what gives the ball away is in every figure: the
    # head lies far from its picks and off the scan, at twice a person's size (the landmarks
    # say mm).
    assert "warning: fitted, but badly:" in r.stderr
    assert "the head comes out" in r.stderr and "from the 68 landmarks" in r.stderr
    assert (tmp_path / "o.ply").is_file()
    verdict = json.loads((tmp_path / "r.json").read_text())["verdict"]
    assert not verdict["ok"] and verdict["figures"]["size_vs_template"] > 1.4
    assert any("the landmarks' unit or placement is wrong" in p for p in verdict["problems"])
    r = run("fit", ball, "-l", lm, "-o", tmp_path / "o.ply", "-q", "--accept-poor")
    assert r.returncode == 0 and "fitted, but badly" in r.stderr


def test_a_good_fit_says_so_with_its_figures(tmp_path):
    r = run("fit", SCAN, "-l", LANDMARKS, "-o", tmp_path / "o.ply", "-r", tmp_path / "r.json", "-q")
    assert r.returncode == 0, r.stderr
    assert "fitted well: scan to head median" in r.stdout and "68 landmarks, median" in r.stdout
    doc = json.loads((tmp_path / "r.json").read_text())
    assert doc["verdict"]["ok"] and doc["verdict"]["figures"]["landmark_median_mm"] < 1.5
    assert doc["head"]["person"] == "S2" and doc["head"]["expression"] == "small_smile"


# --- the disk, the memory, and a kill ----------------------------------------------------------


def test_a_full_disk_leaves_nothing_half_written(work):
    """A file-size limit stands in for a full disk: the write fails with EFBIG."""
    (work / "head.ply").write_bytes(b"yesterday's head")
    before = snapshot(work)

    def small_files():
        resource.setrlimit(resource.RLIMIT_FSIZE, (100_000, 100_000))

    r = run(
        "fit",
        work / SCAN.name,
        "-l",
        work / LANDMARKS.name,
        "-o",
        work / "head.ply",
        "-q",
        "--until",
        "sparse",
        preexec=small_files,
    )
    assert r.returncode == 4, r.stderr
    assert (
        f"writing {work / 'head.ply'} failed: the file is larger than this process may write"
        in r.stderr
        and "Traceback" not in r.stderr
    )
    assert snapshot(work) == before and no_temporary_files(work)


def test_running_out_of_memory_is_a_message(work):
    def little_memory():
        resource.setrlimit(resource.RLIMIT_AS, (700_000_000, 700_000_000))

    r = run(
        "fit",
        work / SCAN.name,
        "-l",
        work / LANDMARKS.name,
        "-o",
        work / "o.ply",
        "-q",
        "-s",
        "3",
        preexec=little_memory,
        env=dict(os.environ, OMP_NUM_THREADS="1"),
    )
    assert r.returncode == 4, r.stderr[-3000:]
    assert "out of memory" in r.stderr and "Traceback" not in r.stderr
    assert not (work / "o.ply").exists() and no_temporary_files(work)


KILL_DURING_WRITE = """
import os, sys, time
sys.path.insert(0, {build!r})
from mimic.operators import outputs
real = outputs.os.fsync
def slow_fsync(fd):
    open({marker!r}, "w").close()   # the file is half on disk: kill me now
    time.sleep(60)
    real(fd)
outputs.os.fsync = slow_fsync
from mimic.operators.cli import main
sys.exit(main(sys.argv[1:]))
"""


def test_a_fit_killed_during_its_write_leaves_the_old_file(work):
    """SIGKILL while the new head is being written: the old file under the real name is intact,
    and the next run cleans nothing up because nothing was left but the temporary file, which
    is hidden and named as Mimic's."""
    (work / "head.ply").write_bytes(b"yesterday's head")
    marker = work / "writing"
    script = KILL_DURING_WRITE.format(build=str(BUILD), marker=str(marker))
    p = subprocess.Popen(
        [
            sys.executable,
            "-c",
            script,
            "fit",
            str(work / SCAN.name),
            "-l",
            str(work / LANDMARKS.name),
            "-o",
            str(work / "head.ply"),
            "-q",
            "--until",
            "sparse",
        ],
        stderr=subprocess.PIPE,
    )
    for _ in range(600):
        if marker.exists() or p.poll() is not None:
            break
        time.sleep(0.1)
    assert marker.exists(), p.stderr.read().decode()
    p.send_signal(signal.SIGKILL)
    p.wait()
    p.stderr.close()
    assert (work / "head.ply").read_bytes() == b"yesterday's head"
    left = [q.name for q in work.iterdir() if q.name.startswith(".mimic-tmp-")]
    assert len(left) <= 1  # at most the dead write's own temporary file, never the real name
    # The next run replaces the head whole.
    r = run(
        "fit",
        work / SCAN.name,
        "-l",
        work / LANDMARKS.name,
        "-o",
        work / "head.ply",
        "-q",
        "--until",
        "sparse",
    )
    assert r.returncode == 0 and (work / "head.ply").read_bytes().startswith(b"ply")


def test_a_bug_prints_its_traceback_and_exits_1(tmp_path):
    script = (
        f"import sys; sys.path.insert(0, {str(BUILD)!r})\n"
        "from mimic.operators import cli\n"
        "cli._templates = lambda args: [][1]\n"
        "sys.exit(cli.main(['templates']))\n"
    )
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert r.returncode == 1 and "Traceback" in r.stderr and "internal error (a bug" in r.stderr


# --- threads -------------------------------------------------------------------------------------


def test_the_result_does_not_depend_on_the_number_of_threads(tmp_path):
    heads = []
    for threads in (1, 2, 3):
        out = tmp_path / f"t{threads}.ply"
        r = run(
            "fit",
            SCAN,
            "-l",
            LANDMARKS,
            "-o",
            out,
            "-q",
            env=dict(os.environ, OMP_NUM_THREADS=str(threads)),
        )
        assert r.returncode == 0, r.stderr
        heads.append(out.read_bytes())
    assert heads[0] == heads[1] == heads[2]


def test_fits_at_once_write_the_same_bytes_as_one_alone(tmp_path):
    """Two fits started together split the cores between them (one holds them, the other runs
    on one thread); each writes what a fit alone writes."""
    alone = tmp_path / "alone.ply"
    assert run("fit", SCAN, "-l", LANDMARKS, "-o", alone, "-q").returncode == 0
    env = {k: v for k, v in os.environ.items() if k != "OMP_NUM_THREADS"}
    procs = [
        subprocess.Popen(
            [
                sys.executable,
                MIMIC,
                "fit",
                str(SCAN),
                "-l",
                str(LANDMARKS),
                "-o",
                str(tmp_path / f"together{k}.ply"),
                "-q",
            ],
            env=env,
        )
        for k in range(2)
    ]
    assert [p.wait() for p in procs] == [0, 0]
    for k in range(2):
        assert (tmp_path / f"together{k}.ply").read_bytes() == alone.read_bytes()


def test_processes_at_once_share_the_cores(tmp_path):
    """Each process claims the cores no other holds; together they never ask for more threads
    than there are cores, plus one each for those that found none free."""
    code = (
        "import importlib.util, os, sys, time\n"
        "spec = importlib.util.spec_from_file_location("
        f"'t', {str(BUILD / 'mimic/operators/threads.py')!r})\n"
        "t = importlib.util.module_from_spec(spec); spec.loader.exec_module(t)\n"
        "print(t.claim_cores(), len(t._held), flush=True); time.sleep(3)\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "OMP_NUM_THREADS"}
    procs = [
        subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True, env=env)
        for _ in range(3)
    ]
    got = [tuple(map(int, p.stdout.readline().split())) for p in procs]
    for p in procs:
        p.wait()
        p.stdout.close()
    cores = len(os.sched_getaffinity(0))
    assert sum(held for _, held in got) >= 1  # the cores were free: someone claimed them
    assert sum(held for _, held in got) <= cores
    assert all(threads == max(1, held) for threads, held in got)
