"""The database batch: every scan of a database fitted, every expression turned into motion,
cloned onto every other person and analysed, and the people compared, resumably, on this machine
or on a Dask cluster.

The work is a graph of items, each a pure function of its inputs' contents and its options:

    fit P neutral ──► fit P EXPR ──► motion P EXPR ──► analysis P EXPR ──► comparison
                  └─────────────────────────────┴──► clone P EXPR onto Q
                                  fit Q neutral ──┘

Each item's key is a hash of its kind, its options, the contents of its input files and the
contents of the outputs of the items it depends on. An item whose key matches the one recorded
when it last finished, and whose outputs are still there with the recorded contents, is not
redone; so changing one landmark file redoes that scan and what depends on it, and nothing else.

Items are run by `run_item`, the same function in this process (``jobs=1``), in a pool of worker
processes, or on Dask workers: it writes its outputs (each atomically, see outputs.write_atomic)
and returns a record, and only the coordinator, which holds a lock on the output folder, writes
the database's record (``database.json``, with a journal appended as each item finishes, so that a
killed run loses nothing that was finished).
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import os
import sys
import time
import traceback
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

from .analysis import REGIONS_WITHIN
from .analysis_sheets import can_render, sheet_names
from .database import NEUTRAL, Database
from .errors import EXIT_BUG, EXIT_INPUT, InputError, classify, expected_errors
from .outputs import TEMP_PREFIX, json_bytes, write_atomic
from .threads import available_cores

FORMAT = 1
DONE, POOR, FAILED, BLOCKED = "done", "poor", "failed", "blocked"
FINISHED = (DONE, POOR)
RECORD_NAME = "database.json"
SUMMARY_NAME = "summary.md"
JOURNAL_NAME = ".mimic-batch-journal.jsonl"
LOCK_NAME = ".mimic-batch.lock"
DEFAULT_TEMPLATE = "ict_skin"


@dataclass
class BatchOptions:
    """What the batch does; every field that changes a result is part of the items' keys."""

    method: str | None = None  #: the fitting method (None: the template's default)
    subdivisions: int = 0
    clone_method: str = "transfer"
    exchange: bool = True  #: clone every expression onto every other person's neutral
    tracking: bool = True  #: follow the skin's colour from the neutral's scan where there is colour
    min_motion_mm: float | None = None  #: the analysis's "still" threshold (None: its default)
    length_scale_mm: float | None = None  #: the length maps' full scale (None: each its own)
    figures: bool = True
    force: bool = False
    only: list[str] | None = None  #: run only these people's items

    def fit_options(self) -> dict:
        return {"method": self.method, "subdivisions": self.subdivisions}


@dataclass
class BatchResult:
    records: dict[str, dict]  #: item id -> record
    seconds: float
    ran: int  #: items that were computed in this run
    up_to_date: int  #: items found up to date
    stopped: bool = False  #: the run was interrupted before every item finished

    def of_status(self, *status: str) -> list[dict]:
        return [r for r in self.records.values() if r["status"] in status]

    @property
    def exit_code(self) -> int:
        from .errors import EXIT_BATCH, EXIT_OK, EXIT_POOR

        if self.of_status(FAILED, BLOCKED):
            return EXIT_BATCH
        return EXIT_POOR if self.of_status(POOR) else EXIT_OK


# --- the graph --------------------------------------------------------------------------------


def head_path(person: str, expression: str) -> str:
    return f"heads/{person}/{expression}.ply"


def plan_items(database: Database, out: Path, options: BatchOptions) -> list[dict]:
    """The items, each a JSON-ready spec, in an order where every item follows what it needs."""
    out = Path(out).resolve()
    people = database.people()
    if options.only:
        chosen = set(database.only(options.only).people())
    else:
        chosen = set(people)
    fits, motions, clones, analyses = [], [], [], []
    base = {"out": str(out), "force": bool(options.force)}

    def spec(kind, id_, person, expression, inputs, files, opts, deps=(), **extra):
        return {
            **base,
            "id": id_,
            "kind": kind,
            "person": person,
            "expression": expression,
            "inputs": {k: str(v) for k, v in inputs.items()},
            "files": files,
            "options": opts,
            "deps": list(deps),
            **extra,
        }

    for person, entries in people.items():
        if person not in chosen:
            continue
        neutral = entries.get(NEUTRAL)
        for expression, e in entries.items():
            inputs = {"scan": e.scan}
            if e.landmarks is not None:
                inputs["landmarks"] = e.landmarks
            deps = []
            opts = {
                **options.fit_options(),
                "template": e.template or DEFAULT_TEMPLATE,
                "units": e.units,
                "tracking": False,
            }
            if not e.is_neutral and neutral is not None:
                deps = [f"fit/{person}/{NEUTRAL}"]
                opts["tracking"] = bool(options.tracking)
                if options.tracking:
                    inputs["neutral_scan"] = neutral.scan
            fits.append(
                spec(
                    "fit",
                    f"fit/{person}/{expression}",
                    person,
                    expression,
                    inputs,
                    {
                        "head": head_path(person, expression),
                        "report": f"reports/{person}/{expression}.json",
                    },
                    opts,
                    deps,
                    problem=e.problem,
                )
            )
            if e.is_neutral:
                continue
            template = {"template": e.template or DEFAULT_TEMPLATE}
            motions.append(
                spec(
                    "motion",
                    f"motion/{person}/{expression}",
                    person,
                    expression,
                    {},
                    {"motion": f"motion/{person}/{expression}.npz"},
                    template,
                    [f"fit/{person}/{NEUTRAL}", f"fit/{person}/{expression}"],
                )
            )
            analyses.append(
                spec(
                    "analysis",
                    f"analysis/{person}/{expression}",
                    person,
                    expression,
                    {},
                    {
                        "analysis": f"analysis/{person}/{expression}/analysis.json",
                        "maps": f"analysis/{person}/{expression}/maps.npz",
                        "muscles": f"analysis/{person}/{expression}/muscles.csv",
                    },
                    {
                        **template,
                        "min_motion_mm": options.min_motion_mm,
                        "length_scale_mm": options.length_scale_mm,
                        # (an analysis made when the regions were taken whole is made again)
                        "regions_within": REGIONS_WITHIN,
                    },
                    [f"fit/{person}/{NEUTRAL}", f"motion/{person}/{expression}"],
                )
            )
            if not options.exchange:
                continue
            for other, theirs in people.items():
                if other == person or other not in chosen or NEUTRAL not in theirs:
                    continue
                if (theirs[NEUTRAL].template or DEFAULT_TEMPLATE) != template["template"]:
                    continue  # heads of two templates share no mesh
                clones.append(
                    spec(
                        "clone",
                        f"clone/{person}/{expression}/{other}",
                        person,
                        expression,
                        {},
                        {"head": f"clones/{other}/{expression}_from_{person}.ply"},
                        {**template, "method": options.clone_method},
                        [
                            f"fit/{person}/{NEUTRAL}",
                            f"motion/{person}/{expression}",
                            f"fit/{other}/{NEUTRAL}",
                        ],
                        target=other,
                    )
                )
    items = fits + motions + analyses + clones
    # The comparison sees every person; with --only it is left as it was unless all are chosen.
    if analyses and chosen == set(people):
        expressions = sorted({a["expression"] for a in analyses})
        files = {
            "comparison": "analysis/comparison.json",
            "comparison_csv": "analysis/comparison.csv",
            "muscles": "analysis/muscles.csv",
        }
        if options.figures:
            for e in expressions:
                files[f"rose_{e}"] = f"figures/rose_{e}.png"
                files[f"lengths_{e}"] = f"figures/lengths_{e}.png"
        if options.figures and can_render() is None:
            items.append(
                spec(
                    "sheets",
                    "sheets",
                    None,
                    None,
                    {},
                    {stem: f"figures/sheets/{stem}.png" for stem, *_ in sheet_names()},
                    {"length_scale_mm": options.length_scale_mm},
                    [a["id"] for a in analyses],
                    partial_ok=True,
                )
            )
        items.append(
            spec(
                "comparison",
                "comparison",
                None,
                None,
                {},
                files,
                {"figures": bool(options.figures), "min_motion_mm": options.min_motion_mm},
                [a["id"] for a in analyses],
                partial_ok=True,
            )
        )
    return items


def hash_file(path: str | os.PathLike) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def hash_inputs(items: list[dict]) -> None:
    """Adds each item's input hashes (`input_hashes`); an input that cannot be read becomes the
    item's problem. Each file is hashed once however many items read it."""
    seen: dict[str, str] = {}
    for item in items:
        hashes = {}
        for role, path in item["inputs"].items():
            if path not in seen:
                try:
                    seen[path] = hash_file(path)
                except OSError as e:
                    seen[path] = f"unreadable: {e.strerror or e}"
            if seen[path].startswith("unreadable") and not item.get("problem"):
                item["problem"] = f"the {role.replace('_', ' ')} {path} is {seen[path]}"
            hashes[role] = seen[path]
        item["input_hashes"] = hashes


def item_key(spec: dict, deps: list[dict]) -> str:
    from ._native import core

    doc = {
        "format": FORMAT,
        "mimic": core.__version__,
        "kind": spec["kind"],
        "options": spec["options"],
        "inputs": spec.get("input_hashes", {}),
        "files": spec["files"],
        "deps": {d["id"]: [d["status"], d.get("outputs", {})] for d in deps},
    }
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


# --- one item ---------------------------------------------------------------------------------


def new_record(spec: dict) -> dict:
    """An item's record before it has run: what it is, what it reads, and nothing done yet."""
    return {
        "id": spec["id"],
        "kind": spec["kind"],
        "person": spec.get("person"),
        "expression": spec.get("expression"),
        "target": spec.get("target"),
        "inputs": {
            role: {"path": path, "sha256": spec.get("input_hashes", {}).get(role)}
            for role, path in spec["inputs"].items()
        },
        "files": spec["files"],
        "outputs": {},
        "figures": {},
        "message": "",
        "code": 0,
        "ran": False,
    }


def run_item(spec: dict, previous: dict | None, *deps: dict) -> dict:
    """Runs one item (or finds it up to date) and returns its record. Never raises for the
    item's own failure: that is the record's status, code and message."""
    t0 = time.perf_counter()
    record = new_record(spec)
    if spec.get("problem"):
        return {**record, "status": FAILED, "code": EXIT_INPUT, "message": spec["problem"]}
    unfinished = [d for d in deps if d["status"] not in FINISHED]
    if unfinished and (not spec.get("partial_ok") or len(unfinished) == len(deps)):
        d = unfinished[0]
        return {
            **record,
            "status": BLOCKED,
            "code": d.get("code") or EXIT_INPUT,
            "message": f"needs {d['id']}, which {d['status']}",
        }
    key = item_key(spec, list(deps))
    record["key"] = key
    out = Path(spec["out"])
    if previous and previous.get("key") == key and not spec.get("force"):
        if previous["status"] in FINISHED and _intact(out, previous.get("outputs", {})):
            return {**previous, "ran": False}
        if previous["status"] == FAILED and previous.get("code") == EXIT_INPUT:
            return {**previous, "ran": False}
    try:
        status, message, figures, written = _WORK[spec["kind"]](spec, {d["id"]: d for d in deps})
        record["outputs"] = {rel: hash_file(out / rel) for rel in written}
        record.update(status=status, message=message, figures=figures, ran=True)
    except Exception as e:  # noqa: BLE001 - every failure becomes the item's record
        code = classify(e)
        message = str(e) if isinstance(e, expected_errors()) else f"{type(e).__name__}: {e}"
        if code == EXIT_BUG:
            message += "\n" + "".join(traceback.format_exception(e)[-6:])
        _remove(out, spec["files"].values())
        record.update(status=FAILED, code=code, message=message, ran=True)
    record["seconds"] = round(time.perf_counter() - t0, 3)
    return record


def _intact(out: Path, outputs: dict) -> bool:
    try:
        return bool(outputs) and all(hash_file(out / rel) == sha for rel, sha in outputs.items())
    except OSError:
        return False


def _remove(out: Path, rels) -> None:
    """A failed item leaves none of its outputs: an old one would not match the new inputs."""
    for rel in rels:
        with contextlib.suppress(OSError):
            (out / rel).unlink()


@functools.lru_cache(maxsize=4)
def _template(name: str):
    from .template import load_template

    return load_template(name)


def _read_head(out: Path, dep: dict, role: str = "head"):
    from .mesh_io import read_mesh

    return read_mesh(out / dep["files"][role])


def _fit_work(spec, deps):
    from .fit import FitOptions, fit
    from .landmarks import read_landmarks
    from .mesh_io import read_mesh, write_mesh
    from .report import judged_fit, write_report

    out, o, inputs = Path(spec["out"]), spec["options"], spec["inputs"]
    person, expression = spec["person"], spec["expression"]
    template = _template(o["template"])
    scan = read_mesh(inputs["scan"])
    landmarks = read_landmarks(inputs["landmarks"])
    if o.get("units"):
        landmarks.units = o["units"]
    neutral = neutral_scan = None
    if expression != NEUTRAL:
        neutral = _read_head(out, deps[f"fit/{person}/{NEUTRAL}"]).vertices
        if o.get("tracking"):
            neutral_scan = read_mesh(inputs["neutral_scan"])
    result = fit(
        scan,
        landmarks,
        template,
        FitOptions(
            method=o["method"],
            subdivisions=o["subdivisions"],
            neutral=neutral,
            neutral_scan=neutral_scan,
        ),
    )
    files = spec["files"]
    mesh, doc, verdict = judged_fit(
        result,
        frame="scan",
        scan=scan,
        scan_path=inputs["scan"],
        landmarks_path=inputs["landmarks"],
        output_path=out / files["head"],
        person=person,
        expression=expression,
    )
    write_mesh(out / files["head"], mesh)
    write_report(out / files["report"], doc)
    figures = dict(verdict.figures)
    figures["left_out"] = list((doc.get("landmark_check") or {}).get("inconsistent", []))
    figures["off_span"] = doc.get("off_span")
    return (DONE if verdict.ok else POOR), verdict.summary, figures, [files["head"]]


def _motion_work(spec, deps):
    from .expression import motion_file, motion_vectors

    out, person, expression = Path(spec["out"]), spec["person"], spec["expression"]
    template = _template(spec["options"]["template"])
    neutral = _read_head(out, deps[f"fit/{person}/{NEUTRAL}"])
    head = _read_head(out, deps[f"fit/{person}/{expression}"])
    mv = motion_vectors(neutral.vertices, head.vertices, template)
    rel = spec["files"]["motion"]
    write_atomic(out / rel, motion_file(mv))
    d = mv.as_dict()
    message = f"motion median {d['length_median']:.2f}, p95 {d['length_p95']:.2f}"
    return (
        DONE,
        message,
        {"length_median": d["length_median"], "length_p95": d["length_p95"]},
        [rel],
    )


def _load_motion(out: Path, dep: dict):
    import numpy as np

    with np.load(out / dep["files"]["motion"]) as f:
        return np.array(f["motion_vectors"])


def _analyse(spec, deps, person, expression, min_motion_mm):
    from .analysis import analyse_motion_of

    out = Path(spec["out"])
    neutral = _read_head(out, deps[f"fit/{person}/{NEUTRAL}"])
    motion = _load_motion(out, deps[f"motion/{person}/{expression}"])
    a = analyse_motion_of(
        neutral.vertices,
        motion,
        _template(spec["options"]["template"]),
        neutral_meta=neutral.meta,
        min_motion_mm=min_motion_mm,
    )
    a.neutral = deps[f"fit/{person}/{NEUTRAL}"]["files"]["head"]
    a.person, a.expression = person, expression
    return a


def _analysis_work(spec, deps):
    from .analysis import length_scale, write_analysis

    out, o = Path(spec["out"]), spec["options"]
    a = _analyse(spec, deps, spec["person"], spec["expression"], o["min_motion_mm"])
    folder = out / Path(spec["files"]["analysis"]).parent
    doc = write_analysis(folder, a, length_scale([a], o["length_scale_mm"]))
    face = doc["regions"].get("analysis")
    figures = {}
    message = f"{len(doc['regions'])} regions"
    if face:
        q = face["xy"]["quadrants"]
        figures = {
            "front_quadrants": q,
            "front_mean_mm": face["xy"]["length_mm"]["absolute"]["mean"],
            "side_mean_mm": face["yz"]["length_mm"]["absolute"]["mean"],
        }
        message += (
            f"; face moves {figures['front_mean_mm']:.2f} mm on the front plane, "
            f"{figures['side_mean_mm']:.2f} on the side (means)"
        )
    if a.warnings:
        message += "; " + "; ".join(a.warnings)
    return DONE, message, figures, list(spec["files"].values())


def _finished_analyses(spec, deps) -> tuple[list, list]:
    """The analyses of the finished analysis items among `deps`, recomputed from the outputs
    their records name, and the ids of those that did not finish."""
    out = Path(spec["out"])
    analyses, missing = [], []
    for d in deps.values():
        if d["status"] not in FINISHED:
            missing.append(d["id"])
            continue
        doc = json.loads((out / d["files"]["analysis"]).read_text())
        person, expression = d["person"], d["expression"]
        sub = {
            f"fit/{person}/{NEUTRAL}": {"files": {"head": doc["neutral"]}},
            f"motion/{person}/{expression}": {
                "files": {"motion": f"motion/{person}/{expression}.npz"}
            },
        }
        analysis_spec = {**spec, "options": {"template": doc["template"]}}
        analyses.append(_analyse(analysis_spec, sub, person, expression, doc["min_motion_mm"]))
    return analyses, sorted(missing)


def _comparison_work(spec, deps):
    from .analysis import compare, comparison_csv, csv_bytes, csv_rows

    out, o = Path(spec["out"]), spec["options"]
    analyses, missing = _finished_analyses(spec, deps)
    if not analyses:
        raise InputError("no expression was analysed, so there is nothing to compare")
    comparison = compare(analyses)
    comparison["missing"] = missing
    files = spec["files"]
    write_atomic(out / files["muscles"], csv_bytes([r for a in analyses for r in csv_rows(a)]))
    write_atomic(out / files["comparison"], json_bytes(comparison))
    write_atomic(out / files["comparison_csv"], comparison_csv(comparison))
    written = [files["comparison"], files["comparison_csv"], files["muscles"]]
    message = f"{len(analyses)} expressions compared, {len(comparison['conclusions'])} conclusions"
    if missing:
        message += f"; without {', '.join(missing)}, which did not finish"
    if o["figures"]:
        import importlib.util

        if importlib.util.find_spec("matplotlib") is None:
            message += "; no plots: matplotlib is not installed for this Python"
        else:
            from .analysis_plots import lengths, rose

            for expression in sorted({a.expression for a in analyses}):
                group = [a for a in analyses if a.expression == expression]
                rose(group, out / files[f"rose_{expression}"])
                lengths(comparison, out / files[f"lengths_{expression}"], expression)
                written += [files[f"rose_{expression}"], files[f"lengths_{expression}"]]
    return DONE, message, {"conclusions": comparison["conclusions"]}, written


def _sheets_work(spec, deps):
    from .analysis_sheets import neutral_in_template_axes, render_sheets
    from .mesh_io import read_mesh

    out = Path(spec["out"])
    analyses, missing = _finished_analyses(spec, deps)
    if not analyses:
        raise InputError("no expression was analysed, so there is nothing to draw")
    template = analyses[0].template
    neutrals = {}
    for a in analyses:
        if a.person not in neutrals:
            head = read_mesh(out / a.neutral)
            neutrals[a.person] = neutral_in_template_axes(head.vertices, template, head.meta)
    folder = out / Path(next(iter(spec["files"].values()))).parent
    result = render_sheets(
        {(a.person, a.expression): a for a in analyses},
        neutrals,
        template,
        folder,
        length_scale_mm=spec["options"]["length_scale_mm"],
    )
    written = [spec["files"][Path(name).stem] for name in result["sheets"]]
    message = (
        f"{len(written)} sheets of {result['people']} people and {result['expressions']} "
        f"expressions, lengths red at {result['length_scale_mm']:.1f} mm"
    )
    if missing:
        message += f"; without {', '.join(missing)}, which did not finish"
    return DONE, message, {"length_scale_mm": result["length_scale_mm"]}, written


@functools.lru_cache(maxsize=2)
def _cloner(path: str, sha: str, template: str):
    """A target's cloner, factorised once per worker for every expression cloned onto it."""
    from .expression import Cloner
    from .mesh_io import read_mesh

    mesh = read_mesh(path)
    return Cloner(mesh.vertices, _template(template)), mesh


def _clone_work(spec, deps):
    import numpy as np

    from .mesh_io import Mesh, write_mesh

    out, o = Path(spec["out"]), spec["options"]
    person, expression, target = spec["person"], spec["expression"], spec["target"]
    t = deps[f"fit/{target}/{NEUTRAL}"]
    rel_target = t["files"]["head"]
    cloner, target_mesh = _cloner(str(out / rel_target), t["outputs"][rel_target], o["template"])
    source = _read_head(out, deps[f"fit/{person}/{NEUTRAL}"])
    motion = _load_motion(out, deps[f"motion/{person}/{expression}"])
    cloned = cloner.clone_motion(source.vertices, motion, method=o["method"])
    meta = dict(target_mesh.meta)
    meta.update(person=target, expression=f"{expression}_from_{person}", clone_method=o["method"])
    rel = spec["files"]["head"]
    write_mesh(out / rel, Mesh(cloned, target_mesh.faces, meta))
    moved = np.linalg.norm(cloned - target_mesh.vertices, axis=1)
    message = f"{o['method']}: displacement median {np.median(moved):.2f}, max {moved.max():.2f}"
    return DONE, message, {"displacement_max": float(moved.max())}, [rel]


_WORK: dict[str, Callable] = {
    "fit": _fit_work,
    "motion": _motion_work,
    "analysis": _analysis_work,
    "clone": _clone_work,
    "comparison": _comparison_work,
    "sheets": _sheets_work,
}


# --- the coordinator --------------------------------------------------------------------------


class OutputLock:
    """An exclusive lock on the output folder (flock, released however the process ends), so
    that two batches never write one folder and a batch may clear temporary files left by a
    killed one."""

    def __init__(self, out: Path):
        self.path = out / LOCK_NAME
        self._file = None

    def __enter__(self):
        import fcntl

        self._file = open(self.path, "a+")
        try:
            fcntl.flock(self._file.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._file.close()
            raise InputError(
                f"another batch is writing {self.path.parent}; wait for it, or give another --out"
            ) from None
        return self

    def __exit__(self, *exc):
        self._file.close()


def clear_temporaries(out: Path) -> int:
    """Removes the temporary files a killed run left in `out`; returns how many."""
    n = 0
    for p in out.rglob(f"{TEMP_PREFIX}*"):
        with contextlib.suppress(OSError):
            p.unlink()
            n += 1
    return n


def load_records(out: Path) -> dict[str, dict]:
    """The records of earlier runs: database.json, then the journal of a run that did not end."""
    records: dict[str, dict] = {}
    try:
        doc = json.loads((out / RECORD_NAME).read_text())
        records = {r["id"]: r for r in doc.get("items", []) if isinstance(r, dict) and "id" in r}
    except (OSError, ValueError, AttributeError, TypeError):
        pass
    try:
        lines = (out / JOURNAL_NAME).read_text().splitlines()
    except OSError:
        lines = []
    for line in lines:
        try:
            r = json.loads(line)
        except ValueError:
            continue  # the line a kill cut short
        if isinstance(r, dict) and "id" in r:
            records[r["id"]] = r
    return records


class _Journal:
    def __init__(self, path: Path):
        self.path = path
        self._f = open(path, "a")

    def append(self, record: dict) -> None:
        self._f.write(json.dumps(record, sort_keys=True) + "\n")
        self._f.flush()
        os.fsync(self._f.fileno())

    def close(self, remove: bool) -> None:
        self._f.close()
        if remove:
            with contextlib.suppress(OSError):
                self.path.unlink()


def run_batch(
    database: Database,
    out: str | os.PathLike,
    options: BatchOptions | None = None,
    *,
    jobs: int = 1,
    scheduler: str | None = None,
    progress: Callable[[dict, dict], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> BatchResult:
    """Runs (or resumes) the batch of `database` into `out`. `progress(record, counts)` is told
    of every finished item; `should_stop()` is asked between items (in this process) and stops
    the run cleanly when it says so. Writes OUT/database.json and OUT/summary.md at the end, also
    when interrupted."""
    options = options or BatchOptions()
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out} is a file; give a folder")
    root = Path(database.root)
    root_dir = root if root.is_dir() else root.parent
    if out.resolve() == root_dir.resolve() or root_dir.resolve().is_relative_to(out.resolve()):
        raise InputError(f"--out {out} holds the database {root}; give a folder of its own")
    if jobs < 1:
        raise InputError(f"--jobs {jobs}: give 1 or more")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        from .errors import ResourceError, describe_os_error

        raise ResourceError(describe_os_error(e, f"creating {out}")) from e
    t0 = time.perf_counter()
    with OutputLock(out):
        cleared = clear_temporaries(out)
        previous = load_records(out)
        items = plan_items(database, out, options)
        hash_inputs(items)
        journal = _Journal(out / JOURNAL_NAME)
        records: dict[str, dict] = {}
        counts = {"total": len(items), "done": 0, "failed": 0, "up_to_date": 0, "ran": 0}

        def finished(record: dict) -> None:
            records[record["id"]] = record
            journal.append(record)
            counts["done"] += 1
            counts["failed"] += record["status"] in (FAILED, BLOCKED)
            if record.get("ran"):
                counts["ran"] += 1
            elif record["status"] in FINISHED:
                counts["up_to_date"] += 1
            if progress is not None:
                progress(record, dict(counts))

        stopped = False
        try:
            if scheduler:
                from .batch_dask import run_on_dask

                run_on_dask(scheduler, items, previous, finished, out)
            elif jobs == 1:
                for spec in items:
                    if should_stop is not None and should_stop():
                        stopped = True
                        break
                    deps = [records[d] for d in spec["deps"]]
                    finished(run_item(spec, previous.get(spec["id"]), *deps))
            else:
                stopped = _run_pool(items, previous, finished, jobs, should_stop)
        except KeyboardInterrupt:
            stopped = True
        finally:
            kept = {}
            if options.only:  # the others' items stay as they were
                kept = {k: v for k, v in previous.items() if k not in {i["id"] for i in items}}
            result = BatchResult(
                {**kept, **records},
                time.perf_counter() - t0,
                counts["ran"],
                counts["up_to_date"],
                stopped or len(records) < len(items),
            )
            write_records(out, database, options, result, cleared)
            journal.close(remove=not result.stopped)
    return result


def _run_pool(items, previous, finished, jobs, should_stop) -> bool:
    """Items on `jobs` worker processes, each started as its dependencies finish; the core's
    threads in each worker are the cores divided among the jobs."""
    import concurrent.futures as cf
    import multiprocessing

    threads = max(1, available_cores() // jobs)
    saved = os.environ.get("OMP_NUM_THREADS")
    os.environ["OMP_NUM_THREADS"] = str(threads)
    context = multiprocessing.get_context("spawn")
    if "bpy" in sys.modules:  # inside Blender, workers are plain Pythons, not more Blenders
        context.set_executable(worker_python())
    by_id = {i["id"]: i for i in items}
    waiting = {i["id"]: set(i["deps"]) for i in items}
    done: dict[str, dict] = {}
    running: dict = {}
    try:
        with cf.ProcessPoolExecutor(max_workers=jobs, mp_context=context) as pool:

            def submit_ready():
                for id_ in [k for k, deps in waiting.items() if deps <= done.keys()]:
                    spec = by_id[id_]
                    del waiting[id_]
                    deps = [done[d] for d in spec["deps"]]
                    running[pool.submit(run_item, spec, previous.get(id_), *deps)] = id_

            submit_ready()
            while running:
                ready, _ = cf.wait(list(running), return_when=cf.FIRST_COMPLETED, timeout=0.5)
                if should_stop is not None and should_stop():
                    for f in running:
                        f.cancel()
                    return True
                for f in ready:
                    id_ = running.pop(f)
                    try:
                        record = f.result()
                    except cf.process.BrokenProcessPool as e:
                        raise _WorkerDied(f"a worker process died while running {id_} ({e})") from e
                    done[id_] = record
                    finished(record)
                submit_ready()
    finally:
        if saved is None:
            os.environ.pop("OMP_NUM_THREADS", None)
        else:
            os.environ["OMP_NUM_THREADS"] = saved
    return False


class _WorkerDied(RuntimeError):
    pass


def worker_python() -> str:
    """A Python with the same standard library as the running one (Blender's own, or the
    system's it links to)."""
    import shutil

    name = f"python{sys.version_info.major}.{sys.version_info.minor}"
    for candidate in (
        os.path.join(sys.prefix, "bin", name),
        os.path.join(sys.base_prefix, "bin", name),
        shutil.which(name),
    ):
        if candidate and os.access(candidate, os.X_OK):
            return candidate
    raise InputError(f"--jobs: no {name} found to run the workers; use --jobs 1 in Blender")


# --- what the run leaves: database.json and summary.md ---------------------------------------


def write_records(
    out: Path, database: Database, options: BatchOptions, result: BatchResult, cleared: int
) -> None:
    from ._native import core

    items = [result.records[k] for k in sorted(result.records, key=_order)]
    counts = {s: len(result.of_status(s)) for s in (DONE, POOR, FAILED, BLOCKED)}
    doc = {
        "format": FORMAT,
        "mimic_version": core.__version__,
        "database": str(Path(database.root).resolve()),
        "options": asdict(options),
        "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "seconds": round(result.seconds, 3),
        "stopped": result.stopped,
        "counts": {**counts, "ran": result.ran, "up_to_date": result.up_to_date},
        "temporaries_cleared": cleared,
        "sheets_not_drawn": can_render() if options.figures else "--no-figures",
        "items": items,
    }
    write_atomic(out / RECORD_NAME, json_bytes(doc))
    write_atomic(out / SUMMARY_NAME, summary_markdown(doc).encode())


_KIND_ORDER = {"fit": 0, "motion": 1, "analysis": 2, "clone": 3, "comparison": 4, "sheets": 5}


def _order(item_id: str):
    kind, _, rest = item_id.partition("/")
    parts = rest.split("/")
    neutral_first = [p != NEUTRAL for p in parts]
    return (_KIND_ORDER.get(kind, 9), parts[:1], neutral_first[1:2], parts)


def _mm(x) -> str:
    return "" if x is None else f"{x:.2f}"


FIT_COLUMNS = (
    "person",
    "expression",
    "status",
    "landmarks used",
    "landmarks, median (mm)",
    "scan to head, median (mm)",
    "head to scan, median / p95 (mm)",
    "turned triangles",
    "left out",
    "off the model",
    "time (s)",
    "verdict",
)
#: The summary lists the first conclusions; comparison.json has them all.
SUMMARY_CONCLUSIONS = 12


def _table(columns, rows) -> list[str]:
    out = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    return out + ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]


def _fit_row(r: dict) -> list:
    f = r.get("figures") or {}
    status = {POOR: "**poor**", FAILED: "**failed**", BLOCKED: "not run"}.get(
        r["status"], r["status"]
    )
    head = r["expression"]
    if r["status"] in FINISHED:
        head = f"[{head}]({head_path(r['person'], r['expression'])})"
    return [
        r["person"],
        head,
        status,
        f.get("landmarks", ""),
        _mm(f.get("landmark_median_mm")),
        _mm(f.get("scan_to_fit_median_mm")),
        f"{_mm(f.get('fit_to_scan_median_mm'))} / {_mm(f.get('fit_to_scan_p95_mm'))}",
        f.get("flipped_triangles", ""),
        ", ".join(f.get("left_out") or []),
        "yes" if f.get("off_span") else "",
        r.get("seconds", ""),
        _cell(r["message"]),
    ]


def _analysis_row(r: dict) -> list:
    f = r.get("figures") or {}
    shares = " / ".join(f"{v:.2f}" for v in (f.get("front_quadrants") or {}).values())
    link = f"analysis/{r['person']}/{r['expression']}/analysis.json"
    return [
        r["person"],
        f"[{r['expression']}]({link})",
        shares,
        f"{_mm(f.get('front_mean_mm'))} / {_mm(f.get('side_mean_mm'))}",
    ]


def summary_markdown(doc: dict) -> str:
    items = doc["items"]
    c = doc["counts"]
    fits = [r for r in items if r["kind"] == "fit"]
    people = sorted({r["person"] for r in fits})
    ending = (
        " (it was stopped before the end; run it again to continue)." if doc["stopped"] else "."
    )
    lines = [
        "# Mimic database",
        "",
        f"`{doc['database']}`: {len(fits)} scans of {len(people)} people. "
        f"{c['done']} items done, {c['poor']} judged poor, {c['failed']} failed, "
        f"{c['blocked']} not run because what they need failed. This run computed {c['ran']} "
        f"and found {c['up_to_date']} up to date, in {doc['seconds']:.1f} s{ending}",
        "",
        "## Fits",
        "",
        *_table(FIT_COLUMNS, [_fit_row(r) for r in fits]),
    ]
    bad = [r for r in items if r["status"] in (FAILED, BLOCKED)]
    if bad:
        rows = [[r["id"], r["status"], r.get("code", ""), _cell(r["message"])] for r in bad]
        lines += ["", "## Failed", "", *_table(("item", "status", "exit status", "why"), rows)]
    analyses = [r for r in items if r["kind"] == "analysis" and r["status"] in FINISHED]
    if analyses:
        columns = (
            "person",
            "expression",
            "face, front plane: Q1 / Q2 / Q3 / Q4 / still",
            "mean length, front / side (mm)",
        )
        lines += ["", "## Analysis", "", *_table(columns, [_analysis_row(r) for r in analyses])]
    comparison = next(
        (r for r in items if r["kind"] == "comparison" and r["status"] in FINISHED), None
    )
    if comparison:
        conclusions = (comparison.get("figures") or {}).get("conclusions", [])
        lines += [
            "",
            "## Comparison",
            "",
            "[comparison.json](analysis/comparison.json), "
            "[comparison.csv](analysis/comparison.csv), [muscles.csv](analysis/muscles.csv)",
            "",
            *[f"- {s}" for s in conclusions[:SUMMARY_CONCLUSIONS]],
        ]
        if len(conclusions) > SUMMARY_CONCLUSIONS:
            lines.append(f"- and {len(conclusions) - SUMMARY_CONCLUSIONS} more in comparison.json")
        figures = sorted(p for p in comparison.get("outputs", {}) if p.startswith("figures/"))
        if figures:
            lines += ["", "## Figures", ""] + [f"![{Path(p).stem}]({p})" for p in figures]
    sheets = next((r for r in items if r["kind"] == "sheets" and r["status"] in FINISHED), None)
    if sheets:
        names = sorted(sheets.get("outputs", {}))
        lines += ["", "## Figure sheets", "", "The thesis's figures 4.5-4.26, one sheet each:", ""]
        lines += [f"- [{Path(p).stem.replace('_', ' ')}]({p})" for p in names]
        face = "figures/sheets/face_quadrants_xy.png"
        if face in names:
            lines += ["", f"![quadrants of the motion on the front plane]({face})"]
    elif doc.get("sheets_not_drawn"):
        lines += ["", f"No figure sheets: {doc['sheets_not_drawn']}."]
    clones = [r for r in items if r["kind"] == "clone"]
    if clones:
        ok = sum(r["status"] in FINISHED for r in clones)
        lines += [
            "",
            "## Exchange",
            "",
            f"{ok} of {len(clones)} expressions cloned onto another person's neutral, in "
            "`clones/TARGET/EXPRESSION_from_SOURCE.ply`.",
        ]
    return "\n".join(lines) + "\n"


def _cell(text: str) -> str:
    return (text or "").splitlines()[0].replace("|", "\\|") if text else ""


# --- progress on a terminal or in a log --------------------------------------------------------


class BatchProgress:
    """One line per item computed or failed, and on a terminal an overall bar below them:
    ``[#########-----------] 12/40 · 1 failed · 27 left · about 3 min left``."""

    def __init__(self, stream=None, width: int = 24):
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.width = width
        self.start = time.perf_counter()
        self._bar = False

    def __call__(self, record: dict, counts: dict) -> None:
        if record.get("ran") or record["status"] in (FAILED, BLOCKED):
            status = {DONE: "done", POOR: "POOR", FAILED: "FAILED", BLOCKED: "blocked"}[
                record["status"]
            ]
            seconds = f" ({record['seconds']:.1f} s)" if record.get("seconds") else ""
            message = (record.get("message") or "").splitlines()[0] if record.get("message") else ""
            self._line(f"{status:>7} {record['id']}{seconds}: {message}")
        if self.tty:
            self._draw(counts)

    def _line(self, text: str) -> None:
        if self.tty and self._bar:
            self.stream.write("\r\033[K")
        self.stream.write(text + "\n")
        self._bar = False
        self.stream.flush()

    def _draw(self, counts: dict) -> None:
        done, total = counts["done"], counts["total"]
        filled = int(round(self.width * done / max(total, 1)))
        left = total - done
        eta = ""
        if counts["ran"] and left:
            per_item = (time.perf_counter() - self.start) / done
            eta = f" · about {_duration(per_item * left)} left"
        text = (
            f"[{'#' * filled}{'-' * (self.width - filled)}] {done}/{total}"
            f" · {counts['failed']} failed · {left} left{eta}"
        )
        self.stream.write("\r\033[K" + text + ("\n" if not left else ""))
        self._bar = bool(left)
        self.stream.flush()


def _duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def describe(result: BatchResult, out: Path) -> str:
    """The run in a few lines, for the end of the command."""
    lines = []
    bad = result.of_status(FAILED, BLOCKED)
    if result.ran == 0 and not result.stopped and not bad:
        lines.append(f"{out}: all {len(result.records)} items up to date; nothing was redone")
    elif result.ran == 0 and not result.stopped:
        lines.append(
            f"{out}: nothing was redone: {result.up_to_date} items up to date, {len(bad)} failed "
            "as before (their inputs have not changed)"
        )
    else:
        lines.append(
            f"{out}: {result.ran} items computed, {result.up_to_date} up to date, in "
            f"{_duration(result.seconds)}"
        )
    for r in result.of_status(POOR):
        lines.append(f"poor: {r['id']}: {_cell(r['message'])}")
    for r in bad:
        lines.append(
            f"{r['status']}: {r['id']} (exit status {r.get('code') or '-'}): {_cell(r['message'])}"
        )
    if result.stopped:
        lines.append("stopped before the end: run the same command again to continue")
    lines.append(f"see {out / SUMMARY_NAME} and {out / RECORD_NAME}")
    return "\n".join(lines)
