"""The database batch (operators/database.py, batch.py, batch_dask.py, ``./mimic batch``): the
layouts it reads, what it writes, what a second run redoes, a kill, a broken scan, and the same
results from one job, two jobs and a Dask cluster.

The runs use a small database of the shipped scans, two people with a neutral and a big smile
each, at level 0, so that the whole file stays within a couple of minutes."""

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT, SCANS

from mimic.operators import read_mesh
from mimic.operators.batch import (
    BLOCKED,
    DONE,
    FAILED,
    JOURNAL_NAME,
    BatchOptions,
    load_records,
    plan_items,
    run_batch,
)
from mimic.operators.database import read_database
from mimic.operators.errors import EXIT_BATCH, EXIT_INPUT, InputError
from mimic.operators.outputs import TEMP_PREFIX

MIMIC = str(ROOT / "mimic")
SMALL = [("S1", "neutral"), ("S1", "big_smile"), ("S2", "neutral"), ("S2", "big_smile")]
#: Items of the small database: 4 fits, 2 motions, 2 analyses, 2 clones, 1 comparison.
SMALL_ITEMS = 11
QUICK = BatchOptions(figures=False)


def make_database(folder: Path, entries=SMALL, nested=False) -> Path:
    """The shipped scans linked, their landmark files copied (so that a test may edit them)."""
    folder.mkdir(parents=True, exist_ok=True)
    for person, expression in entries:
        stem = f"{person}_{expression}"
        if nested:
            (folder / person).mkdir(exist_ok=True)
            scan, lm = (
                folder / person / f"{expression}.ply.xz",
                folder / person / f"{expression}_landmarks.json",
            )
        else:
            scan, lm = folder / f"{stem}.ply.xz", folder / f"{stem}_landmarks.json"
        scan.symlink_to(SCANS / f"{stem}.ply.xz")
        shutil.copy(SCANS / f"{stem}_landmarks.json", lm)
    return folder


def batch_cli(*args, timeout=600):
    return subprocess.run(
        [sys.executable, MIMIC, "batch", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def head_files(out: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(out)): p.read_bytes()
        for folder in ("heads", "clones", "motion")
        for p in sorted((out / folder).rglob("*"))
        if p.is_file()
    }


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The small database run once, uninterrupted, with one job."""
    root = tmp_path_factory.mktemp("batch")
    db = make_database(root / "db")
    out = root / "out"
    result = run_batch(read_database(db), out, QUICK)
    return db, out, result


# --- reading a database -----------------------------------------------------------------------


def test_the_shipped_folder_is_a_database_of_nine_scans():
    db = read_database(SCANS)
    people = db.people()
    assert sorted(people) == ["S1", "S2", "S3"]
    assert all(sorted(e) == ["big_smile", "neutral", "small_smile"] for e in people.values())
    # The truth files, expression_truth.npz and recipe.json beside them are not scans.
    assert len(db.entries) == 9
    assert all(
        e.problem is None and e.landmarks.name.endswith("_landmarks.json") for e in db.entries
    )
    assert list(people["S1"])[0] == "neutral"  # the neutral comes first


def test_nested_flat_and_manifest_layouts_give_the_same_entries(tmp_path):
    flat = read_database(make_database(tmp_path / "flat"))
    nested = read_database(make_database(tmp_path / "nested", nested=True))
    key = lambda db: sorted((e.person, e.expression, e.scan.resolve()) for e in db.entries)  # noqa: E731
    assert key(flat) == key(nested)
    rows = ["person,expression,scan,landmarks,units"]
    rows += [f"{p},{e},{SCANS}/{p}_{e}.ply.xz,{SCANS}/{p}_{e}_landmarks.json,mm" for p, e in SMALL]
    (tmp_path / "database.csv").write_text("\n".join(rows) + "\n")
    manifest = read_database(tmp_path / "database.csv")
    assert key(manifest) == key(flat)
    assert {e.units for e in manifest.entries} == {"mm"}
    doc = [
        {
            "person": p,
            "expression": e,
            "scan": f"{SCANS}/{p}_{e}.ply.xz",
            "landmarks": f"{SCANS}/{p}_{e}_landmarks.json",
        }
        for p, e in SMALL
    ]
    (tmp_path / "m.json").write_text(json.dumps({"scans": doc}))
    assert key(read_database(tmp_path / "m.json")) == key(flat)


@pytest.mark.parametrize(
    "content, message",
    [
        ("person,expression,scan\nS1,neutral,a.ply\n", "no column landmarks"),
        ("person,expression,scan,landmarks,colour\n", "unknown column colour"),
        (
            "person,expression,scan,landmarks,units\nS1,neutral,a.ply,a.json,furlongs\n",
            "unknown units",
        ),
        (
            "person,expression,scan,landmarks\nS1,neutral,a.ply,a.json\nS1,neutral,b.ply,b.json\n",
            "listed again",
        ),
        ("person,expression,scan,landmarks\nS1/x,neutral,a.ply,a.json\n", "person's name"),
        ("person,expression,scan,landmarks\n", "lists no scans"),
    ],
)
def test_a_bad_manifest_is_refused_naming_the_problem(tmp_path, content, message):
    (tmp_path / "database.csv").write_text(content)
    with pytest.raises(InputError, match=message):
        read_database(tmp_path)


def test_scans_that_cannot_be_fitted_are_entries_with_a_problem(tmp_path):
    db = make_database(tmp_path / "db", [("S1", "neutral"), ("S2", "big_smile")])
    (db / "S1_neutral_landmarks.json").unlink()
    entries = {(e.person, e.expression): e for e in read_database(db).entries}
    assert "no landmark file S1_neutral_landmarks.json" in entries["S1", "neutral"].problem
    assert "S2 has no neutral scan" in entries["S2", "big_smile"].problem
    (db / "S1_neutral.obj").write_text("v 0 0 0\n")
    with pytest.raises(InputError, match="2 scans of S1 neutral"):
        read_database(db)
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(InputError, match="holds no scans"):
        read_database(empty)


def test_the_graph_puts_every_item_after_what_it_needs(reference):
    db, out, _ = reference
    items = plan_items(read_database(db), out, QUICK)
    assert len(items) == SMALL_ITEMS
    seen = set()
    for item in items:
        assert set(item["deps"]) <= seen, item["id"]
        seen.add(item["id"])
    by_id = {i["id"]: i for i in items}
    assert by_id["fit/S1/big_smile"]["deps"] == ["fit/S1/neutral"]
    assert by_id["clone/S1/big_smile/S2"]["files"]["head"] == "clones/S2/big_smile_from_S1.ply"
    assert set(by_id["comparison"]["deps"]) == {"analysis/S1/big_smile", "analysis/S2/big_smile"}
    # An analysis is keyed by what its regions are taken within, so that one made over the
    # whole regions (before they were the skin a scan sees) is made again.
    assert by_id["analysis/S1/big_smile"]["options"]["regions_within"] == "fitted"


# --- a run, and the next ----------------------------------------------------------------------


def test_a_run_writes_every_output_where_its_path_says(reference):
    _, out, result = reference
    assert result.exit_code == 0 and result.ran == SMALL_ITEMS
    assert {r["status"] for r in result.records.values()} == {DONE}
    for person, expression in SMALL:
        head = read_mesh(out / "heads" / person / f"{expression}.ply")
        assert head.num_vertices == 11248
        assert (head.meta["person"], head.meta["expression"]) == (person, expression)
        report = json.loads((out / "reports" / person / f"{expression}.json").read_text())
        assert report["verdict"]["ok"]
    for person, other in (("S1", "S2"), ("S2", "S1")):
        clone = read_mesh(out / "clones" / other / f"big_smile_from_{person}.ply")
        neutral = read_mesh(out / "heads" / other / "neutral.ply")
        moved = np.linalg.norm(clone.vertices - neutral.vertices, axis=1)
        assert moved.max() > 5.0  # the corners of the mouth moved by a smile's size
        assert np.median(moved) < 1.5  # and the back of the head did not
        motion = np.load(out / "motion" / person / "big_smile.npz")["motion_vectors"]
        assert motion.shape == (11248, 3)
        analysis = json.loads(
            (out / "analysis" / person / "big_smile" / "analysis.json").read_text()
        )
        # A smile pulls each side of the mouth up and outward: Q1 on the left, Q2 on the right.
        zl = analysis["regions"]["zygomaticus_major_L"]["xy"]["quadrants"]
        assert max(zl, key=zl.get) == "Q1"
    comparison = json.loads((out / "analysis" / "comparison.json").read_text())
    assert set(comparison["expressions"]["big_smile"]["analysis"]["people"]) == {"S1", "S2"}
    doc = json.loads((out / "database.json").read_text())
    assert len(doc["items"]) == SMALL_ITEMS and len({r["id"] for r in doc["items"]}) == SMALL_ITEMS
    fit = next(r for r in doc["items"] if r["id"] == "fit/S1/neutral")
    assert fit["inputs"]["scan"]["sha256"] and fit["figures"]["landmark_median_mm"] < 3.0
    summary = (out / "summary.md").read_text()
    assert "| S1 | [neutral](heads/S1/neutral.ply) | done |" in summary
    assert not (out / JOURNAL_NAME).exists()


def test_a_second_run_redoes_nothing_and_one_changed_landmark_file_redoes_what_depends_on_it(
    reference, tmp_path
):
    db, out, _ = reference
    db2, out2 = tmp_path / "db", tmp_path / "out"
    shutil.copytree(db, db2, symlinks=True)
    shutil.copytree(out, out2)
    r = batch_cli(db2, "--out", out2, "--no-figures")
    assert r.returncode == 0, r.stderr
    assert f"all {SMALL_ITEMS} items up to date; nothing was redone" in r.stdout
    # A time stamp alone changes nothing.
    os.utime(db2 / "S1_big_smile_landmarks.json")
    # One landmark moved by half a millimetre: its scan, and what depends on it, are redone.
    lm = db2 / "S1_big_smile_landmarks.json"
    doc = json.loads(lm.read_text())
    doc["landmarks"][30]["position"][0] += 0.5
    lm.write_text(json.dumps(doc))
    result = run_batch(read_database(db2), out2, QUICK)
    ran = {k for k, r in result.records.items() if r["ran"]}
    assert ran == {
        "fit/S1/big_smile",
        "motion/S1/big_smile",
        "analysis/S1/big_smile",
        "clone/S1/big_smile/S2",
        "comparison",
    }
    assert result.up_to_date == SMALL_ITEMS - len(ran)
    # --force redoes everything, to the same bytes.
    before = head_files(out2)
    forced = run_batch(read_database(db2), out2, BatchOptions(figures=False, force=True))
    assert forced.ran == SMALL_ITEMS and head_files(out2) == before


def test_a_batch_killed_in_a_fit_resumes_to_the_same_bytes(reference, tmp_path):
    db, out, _ = reference
    killed = tmp_path / "out"
    p = subprocess.Popen(
        [sys.executable, MIMIC, "batch", str(db), "--out", str(killed), "--no-figures", "-q"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    journal = killed / JOURNAL_NAME
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and p.poll() is None:
        if journal.exists() and journal.read_text().count("\n") >= 1:
            break
        time.sleep(0.02)
    time.sleep(0.3)  # into the next fit, which takes longer than this
    p.send_signal(signal.SIGKILL)
    p.wait()
    assert journal.read_text().count("\n") == 1, "the kill should land in the second fit"
    assert not (killed / "database.json").exists()
    # A half-written file such as a kill inside a write leaves.
    stray = killed / "heads" / "S1" / f"{TEMP_PREFIX}abc.ply"
    stray.parent.mkdir(parents=True, exist_ok=True)
    stray.write_bytes(b"ply\nformat binary_little_endian 1.0\n")
    r = batch_cli(db, "--out", killed, "--no-figures", "-q")
    assert r.returncode == 0, r.stderr
    assert f"{SMALL_ITEMS - 1} items computed, 1 up to date" in r.stdout
    assert head_files(killed) == head_files(out)
    assert not list(killed.rglob(f"{TEMP_PREFIX}*")) and not journal.exists()
    doc = json.loads((killed / "database.json").read_text())
    ids = [r["id"] for r in doc["items"]]
    assert len(ids) == len(set(ids)) == SMALL_ITEMS
    assert doc["temporaries_cleared"] == 1


def test_one_broken_scan_fails_alone_and_the_batch_exits_5(reference, tmp_path):
    db = tmp_path / "db"
    shutil.copytree(reference[0], db, symlinks=True)
    (db / "S2_big_smile.ply.xz").unlink()
    (db / "S2_big_smile.ply.xz").write_bytes(b"\xfd7zXZ\x00 not really xz")
    (db / "S1_big_smile_landmarks.json").write_text("{not json")
    out = tmp_path / "out"
    r = batch_cli(db, "--out", out, "--no-figures", "-q")
    assert r.returncode == EXIT_BATCH, r.stderr
    assert "failed: fit/S2/big_smile (exit status 2)" in r.stdout
    assert (
        "failed: fit/S1/big_smile (exit status 2): S1_big_smile_landmarks.json: not valid JSON"
        in r.stdout
    )
    records = load_records(out)
    assert (
        records["fit/S2/big_smile"]["status"] == FAILED
        and "compression" in records["fit/S2/big_smile"]["message"]
    )
    assert records["motion/S2/big_smile"]["status"] == BLOCKED
    assert records["clone/S2/big_smile/S1"]["status"] == BLOCKED
    # What does not depend on the broken scans completes: both neutrals, to the reference's bytes.
    for person in ("S1", "S2"):
        assert records[f"fit/{person}/neutral"]["status"] == DONE
        rel = f"heads/{person}/neutral.ply"
        assert (out / rel).read_bytes() == (reference[1] / rel).read_bytes()
    summary = (out / "summary.md").read_text()
    assert "## Failed" in summary and "| fit/S2/big_smile | failed | 2 |" in summary
    # Unchanged input errors are not retried; the report says so again.
    again = batch_cli(db, "--out", out, "--no-figures", "-q")
    assert again.returncode == EXIT_BATCH and "nothing was redone" in again.stdout
    assert "failed as before (their inputs have not changed)" in again.stdout


def test_the_batch_refuses_bad_arguments_before_any_work(reference, tmp_path):
    db, out, _ = reference
    r = batch_cli(db, "--out", db)
    assert r.returncode == EXIT_INPUT and "holds the database" in r.stderr
    r = batch_cli(db, "--out", tmp_path / "o", "--only", "S9")
    assert r.returncode == EXIT_INPUT and "S9 not in the database" in r.stderr
    (tmp_path / "file").write_text("")
    r = batch_cli(db, "--out", tmp_path / "file")
    assert r.returncode == EXIT_INPUT and "is a file" in r.stderr
    r = batch_cli(tmp_path / "missing", "--out", tmp_path / "o")
    assert r.returncode == EXIT_INPUT and "does not exist" in r.stderr


# --- the same results on two jobs and on a Dask cluster ----------------------------------------


def test_two_jobs_give_the_same_bytes(reference, tmp_path):
    db, out, _ = reference
    result = run_batch(read_database(db), tmp_path / "out", QUICK, jobs=2)
    assert result.exit_code == 0 and result.ran == SMALL_ITEMS
    assert head_files(tmp_path / "out") == head_files(out)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_local_dask_cluster_gives_the_same_heads(reference, tmp_path):
    if os.environ.get("MIMIC_REQUIRE_DASK") != "1":
        pytest.importorskip("distributed")
    import distributed  # noqa: F401 - fails here when the tier requires it

    from mimic.operators.batch_dask import local_cluster

    db, out, _ = reference
    with local_cluster(2, tmp_path / "cluster") as address:
        result = run_batch(read_database(db), tmp_path / "out", QUICK, scheduler=address)
        assert result.exit_code == 0 and result.ran == SMALL_ITEMS, [
            r["message"] for r in result.records.values() if r["status"] != DONE
        ]
        mine, theirs = head_files(out), head_files(tmp_path / "out")
        assert mine.keys() == theirs.keys()
        for rel in mine:
            if rel.endswith(".ply"):
                a, b = read_mesh(out / rel).vertices, read_mesh(tmp_path / "out" / rel).vertices
                np.testing.assert_allclose(b, a, rtol=0, atol=1e-9, err_msg=rel)
        # The cluster's run is the same work: a run on one job now redoes nothing.
        again = run_batch(read_database(db), tmp_path / "out", QUICK)
        assert again.ran == 0


def test_a_scheduler_that_does_not_answer_is_named(reference, tmp_path):
    pytest.importorskip("distributed")
    db, _, _ = reference
    address = f"tcp://127.0.0.1:{_free_port()}"
    from mimic.operators import batch_dask

    saved = batch_dask.CONNECT_TIMEOUT_S
    batch_dask.CONNECT_TIMEOUT_S = 2
    try:
        with pytest.raises(InputError, match="no Dask scheduler answered"):
            run_batch(read_database(db), tmp_path / "out", QUICK, scheduler=address)
    finally:
        batch_dask.CONNECT_TIMEOUT_S = saved


def test_inside_blender_the_batch_also_saves_the_scene(reference, tmp_path):
    from conftest import run_blender

    db, out, _ = reference
    mine = tmp_path / "out"
    shutil.copytree(out, mine)
    blend = mine / "database.blend"
    r = run_blender(
        "--python",
        MIMIC,
        "--",
        "batch",
        str(db),
        "--out",
        str(mine),
        "--no-figures",
        "-q",
        "--blend",
        str(blend),
    )
    assert r.returncode == 0, r.stdout + r.stderr
    assert "nothing was redone" in r.stdout and blend.is_file()
    assert not list(mine.glob(f"{TEMP_PREFIX}*"))
    probe = (
        "import bpy, json; print('SCENE', json.dumps({o.name: "
        "[[c.name for c in o.users_collection], [k.name for k in o.data.shape_keys.key_blocks], "
        "len(o.data.color_attributes)] for o in bpy.data.objects}))"
    )
    r = run_blender(str(blend), "--python-expr", probe)
    scene = json.loads(next(line for line in r.stdout.splitlines() if line.startswith("SCENE"))[6:])
    assert scene == {
        "S1_neutral": [["S1"], ["Basis", "big_smile", "big_smile from S2"], 10],
        "S2_neutral": [["S2"], ["Basis", "big_smile", "big_smile from S1"], 10],
    }
    # Without Blender, --blend is refused before any work.
    r = batch_cli(db, "--out", tmp_path / "o2", "--blend", tmp_path / "x.blend")
    assert r.returncode == EXIT_INPUT and "--blend needs Blender" in r.stderr
    assert not (tmp_path / "o2").exists()


def test_only_runs_the_chosen_people_and_keeps_the_others(reference, tmp_path):
    db, out, _ = reference
    mine = tmp_path / "out"
    only = run_batch(read_database(db), mine, BatchOptions(figures=False, only=["S1"]))
    assert sorted(only.records) == [
        "analysis/S1/big_smile",
        "fit/S1/big_smile",
        "fit/S1/neutral",
        "motion/S1/big_smile",
    ]
    whole = run_batch(read_database(db), mine, QUICK)
    ran = sorted(k for k, r in whole.records.items() if r["ran"])
    assert len(ran) == SMALL_ITEMS - 4 and not any(k.startswith("fit/S1") for k in ran)
    assert head_files(mine) == head_files(out)


def test_ctrl_c_stops_cleanly_and_the_next_run_continues(reference, tmp_path):
    db, out, _ = reference
    mine = tmp_path / "out"
    p = subprocess.Popen(
        [sys.executable, MIMIC, "batch", str(db), "--out", str(mine), "--no-figures", "-q"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # A test run from a background job (`./test.sh &`) has Ctrl-C ignored, and so would the
        # batch, as a background job should: here it stands for one run in a terminal.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    journal = mine / JOURNAL_NAME
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (journal.exists() and journal.read_text()):
        time.sleep(0.02)
    p.send_signal(signal.SIGINT)
    stdout, _ = p.communicate(timeout=120)
    assert p.returncode == 130
    assert "stopped before the end: run the same command again to continue" in stdout
    doc = json.loads((mine / "database.json").read_text())
    assert doc["stopped"] and 1 <= len(doc["items"]) < SMALL_ITEMS
    assert "stopped before the end" in (mine / "summary.md").read_text()
    again = run_batch(read_database(db), mine, QUICK)
    assert again.up_to_date == len(doc["items"]) and not again.stopped
    assert head_files(mine) == head_files(out)


def test_the_progress_bar_counts_items_and_estimates_the_time_left():
    import io

    from mimic.operators.batch import BatchProgress

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    stream = Terminal()
    bar = BatchProgress(stream, width=10)
    record = {
        "id": "fit/S1/neutral",
        "status": DONE,
        "ran": True,
        "seconds": 1.5,
        "message": "fitted well",
    }
    bar(record, {"total": 4, "done": 1, "failed": 0, "ran": 1, "up_to_date": 0})
    text = stream.getvalue()
    assert "   done fit/S1/neutral (1.5 s): fitted well\n" in text
    assert "[##--------] 1/4 · 0 failed · 3 left · about" in text
    failed = {
        "id": "fit/S2/neutral",
        "status": FAILED,
        "ran": True,
        "seconds": 0.1,
        "message": "S2_neutral.ply: the mesh is empty\nmore",
    }
    bar(failed, {"total": 4, "done": 4, "failed": 1, "ran": 2, "up_to_date": 2})
    assert (
        " FAILED fit/S2/neutral (0.1 s): S2_neutral.ply: the mesh is empty\n" in stream.getvalue()
    )
    assert stream.getvalue().endswith("[##########] 4/4 · 1 failed · 0 left\n")
    log = io.StringIO()  # not a terminal: plain lines, no bar
    BatchProgress(log)(record, {"total": 4, "done": 1, "failed": 0, "ran": 1, "up_to_date": 0})
    assert log.getvalue() == "   done fit/S1/neutral (1.5 s): fitted well\n"


def test_a_manifest_s_units_reach_the_fit(tmp_path):
    """The manifest says the S1 scan is in metres: the fit then finds a head a thousand times
    the template's size and judges it poor, where the landmark file's own units fit well."""
    rows = [
        "person,expression,scan,landmarks,units",
        f"S1,neutral,{SCANS}/S1_neutral.ply.xz,{SCANS}/S1_neutral_landmarks.json,m",
    ]
    (tmp_path / "database.csv").write_text("\n".join(rows) + "\n")
    result = run_batch(read_database(tmp_path / "database.csv"), tmp_path / "out", QUICK)
    record = result.records["fit/S1/neutral"]
    assert record["status"] in ("poor", FAILED), record
    assert "size" in record["message"] or "unit" in record["message"], record["message"]


def test_with_figures_the_graph_draws_the_thesis_s_sheets(reference):
    from mimic.operators.analysis_sheets import can_render

    db, out, _ = reference
    items = {i["id"]: i for i in plan_items(read_database(db), out, BatchOptions())}
    assert items["comparison"]["files"]["rose_big_smile"] == "figures/rose_big_smile.png"
    if can_render() is None:
        sheets = items["sheets"]
        assert len(sheets["files"]) == 25  # the face's 10 maps and 3 for each of 5 muscles
        assert sheets["files"]["face_quadrants_xy"] == "figures/sheets/face_quadrants_xy.png"
        assert set(sheets["deps"]) == {"analysis/S1/big_smile", "analysis/S2/big_smile"}
    else:
        assert "sheets" not in items


def test_the_workers_malloc_is_given_room():
    import platform

    from mimic.operators.batch_dask import roomy_malloc

    if platform.libc_ver()[0] != "glibc":
        pytest.skip("mallopt is glibc's")
    assert roomy_malloc()
