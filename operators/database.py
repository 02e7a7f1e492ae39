"""A database of people: which scans there are, whose they are and what each shows.

Three layouts are read, all giving the same entries (person, expression, scan, landmarks, and
optionally the units and the template):
- a folder per person, ``PERSON/EXPRESSION.ply`` with ``PERSON/EXPRESSION_landmarks.json``;
- one flat folder, ``PERSON_EXPRESSION.ply`` (PERSON is the name up to its first underscore)
  with ``PERSON_EXPRESSION_landmarks.json`` beside it;
- a manifest, ``database.csv`` or ``database.json`` (given, or found in the folder), one row per
  scan with the columns ``person, expression, scan, landmarks`` and optionally ``units`` and
  ``template``; relative paths are taken from the manifest's folder.

A scan is any ``.ply`` or ``.obj`` file, optionally compressed (``.gz``, ``.xz``, ``.bz2``); other
files (truth, recipes, notes) are not scans and are left alone. ``neutral`` names each person's
neutral scan, from which every other expression of theirs is fitted.

A database that cannot be read as a whole (two scans for one person and expression, a manifest
with a missing column) is refused with InputError. A scan that cannot be used on its own (no
landmark file beside it, a person without a neutral) is an entry with a `problem`: the batch
reports it as a failed item and carries on with the rest.
"""

from __future__ import annotations

import csv
import io
import json
import re
from dataclasses import dataclass, field
from pathlib import Path

from .errors import InputError
from .landmarks import canonical_units

NEUTRAL = "neutral"
MANIFEST_NAMES = ("database.csv", "database.json")
MANIFEST_COLUMNS = ("person", "expression", "scan", "landmarks")
MANIFEST_OPTIONAL = ("units", "template")
_MESH_SUFFIXES = (".ply", ".obj")
_COMPRESSED = (".gz", ".xz", ".bz2")
#: A person's or an expression's name becomes part of output paths: letters, digits, `-`, `.`.
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9.\-]*$")
_EXPRESSION = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.\-]*$")


@dataclass(frozen=True)
class Entry:
    """One scan of the database."""

    person: str
    expression: str
    scan: Path
    landmarks: Path | None
    units: str | None = None  #: overrides the landmark file's units when given
    template: str | None = None  #: a template name or template.json path; None: the default
    problem: str | None = None  #: why this scan cannot be fitted, if it cannot

    @property
    def is_neutral(self) -> bool:
        return self.expression == NEUTRAL


@dataclass
class Database:
    root: Path  #: the folder or manifest it was read from
    entries: list[Entry] = field(default_factory=list)

    def people(self) -> dict[str, dict[str, Entry]]:
        """person -> expression -> entry, sorted by name, neutral first."""
        out: dict[str, dict[str, Entry]] = {}
        for e in sorted(
            self.entries, key=lambda e: (e.person, e.expression != NEUTRAL, e.expression)
        ):
            out.setdefault(e.person, {})[e.expression] = e
        return out

    def only(self, people: list[str]) -> Database:
        """The entries of these people; InputError naming any the database does not have."""
        known = {e.person for e in self.entries}
        unknown = [p for p in people if p not in known]
        if unknown:
            raise InputError(
                f"--only: {', '.join(unknown)} not in the database "
                f"(it has {', '.join(sorted(known))})"
            )
        return Database(self.root, [e for e in self.entries if e.person in people])


def is_scan_name(name: str) -> bool:
    lower = name.lower()
    for c in _COMPRESSED:
        if lower.endswith(c):
            lower = lower[: -len(c)]
            break
    return lower.endswith(_MESH_SUFFIXES) and not name.startswith(".")


def scan_stem(name: str) -> str:
    """The name without its mesh and compression suffixes: S1_neutral.ply.xz -> S1_neutral."""
    lower = name.lower()
    for c in _COMPRESSED:
        if lower.endswith(c):
            name, lower = name[: -len(c)], lower[: -len(c)]
            break
    for s in _MESH_SUFFIXES:
        if lower.endswith(s):
            return name[: -len(s)]
    return name


def person_and_expression(path, person: str | None = None, expression: str | None = None):
    """Who and what a scan or head shows: as given, else from its file name PERSON_EXPRESSION
    (PERSON is the name up to its first underscore; suffixes and a trailing _landmarks are
    not part of it); None where neither says."""
    stem = re.sub(r"_landmarks$", "", scan_stem(Path(path).name))
    named_person, _, named_expression = stem.partition("_")
    return person or named_person or None, expression or named_expression or None


def read_database(path: str | Path) -> Database:
    """Reads a database folder or manifest (see the module's text)."""
    path = Path(path)
    if not path.exists():
        raise InputError(f"the database {path} does not exist")
    if path.is_file():
        return read_manifest(path)
    for name in MANIFEST_NAMES:
        if (path / name).is_file():
            return read_manifest(path / name)
    return _read_folder(path)


def _read_folder(root: Path) -> Database:
    found: dict[tuple[str, str], list[Path]] = {}
    unnamed: list[Path] = []
    for p in sorted(root.rglob("*")):
        rel = p.relative_to(root)
        if any(part.startswith(".") for part in rel.parts) or not p.is_file():
            continue
        if not is_scan_name(p.name) or len(rel.parts) > 2:
            continue
        if len(rel.parts) == 2:
            person, expression = rel.parts[0], scan_stem(p.name)
        else:
            person, expression = person_and_expression(p)
        if not person or not expression:
            unnamed.append(p)
            continue
        found.setdefault((person, expression), []).append(p)
    entries = []
    for (person, expression), paths in sorted(found.items()):
        if len(paths) > 1:
            raise InputError(
                f"the database has {len(paths)} scans of {person} {expression} "
                f"({', '.join(str(p.relative_to(root)) for p in paths)}); keep one"
            )
        scan = paths[0]
        landmarks = scan.with_name(f"{scan_stem(scan.name)}_landmarks.json")
        problem = _name_problem(person, expression)
        if problem is None and not landmarks.is_file():
            problem = f"no landmark file {landmarks.name} beside the scan {scan.name}"
        entries.append(
            Entry(
                person,
                expression,
                scan,
                landmarks if landmarks.is_file() else None,
                problem=problem,
            )
        )
    if not entries:
        hint = (
            f" ({len(unnamed)} scan(s) without a PERSON_EXPRESSION name: "
            f"{', '.join(p.name for p in unnamed[:3])})"
            if unnamed
            else ""
        )
        raise InputError(
            f"the database {root} holds no scans: expected PERSON/EXPRESSION.ply, "
            f"PERSON_EXPRESSION.ply or a database.csv manifest{hint}"
        )
    return _with_neutral_problems(Database(root, entries))


def read_manifest(path: Path) -> Database:
    """A database.csv or database.json manifest (see the module's text)."""
    try:
        text = path.read_bytes().decode("utf-8-sig")
    except OSError as e:
        raise InputError(f"reading the manifest {path} failed: {e.strerror or e}") from None
    except UnicodeDecodeError:
        raise InputError(f"{path.name}: the manifest is not UTF-8 text") from None
    suffix = path.suffix.lower()
    if suffix == ".csv":
        reader = csv.DictReader(io.StringIO(text))
        columns = [c.strip() for c in (reader.fieldnames or [])]
        rows = [{(k or "").strip(): (v or "").strip() for k, v in r.items()} for r in reader]
    elif suffix == ".json":
        try:
            doc = json.loads(text)
        except json.JSONDecodeError as e:
            raise InputError(f"{path.name}: not valid JSON ({e})") from None
        rows = doc.get("scans") if isinstance(doc, dict) else doc
        if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
            raise InputError(
                f"{path.name}: expected a list of scans, or an object with a 'scans' list, each "
                f"an object with {', '.join(MANIFEST_COLUMNS)}"
            )
        columns = sorted({k for r in rows for k in r})
        rows = [{k: "" if v is None else str(v).strip() for k, v in r.items()} for r in rows]
    else:
        raise InputError(f"{path.name}: a manifest is a .csv or a .json file")
    missing = [c for c in MANIFEST_COLUMNS if c not in columns]
    unknown = [c for c in columns if c not in MANIFEST_COLUMNS + MANIFEST_OPTIONAL]
    if missing:
        raise InputError(f"{path.name}: the manifest has no column {', '.join(missing)}")
    if unknown:
        raise InputError(
            f"{path.name}: unknown column {', '.join(unknown)} (known: "
            f"{', '.join(MANIFEST_COLUMNS + MANIFEST_OPTIONAL)})"
        )
    if not rows:
        raise InputError(f"{path.name}: the manifest lists no scans")
    base = path.parent
    entries, seen = [], {}
    for k, r in enumerate(rows, start=2 if suffix == ".csv" else 1):
        where = f"{path.name} {'line' if suffix == '.csv' else 'entry'} {k}"
        person, expression = r.get("person", ""), r.get("expression", "")
        for column in MANIFEST_COLUMNS:
            if not r.get(column):
                raise InputError(f"{where}: no {column}")
        problem = _name_problem(person, expression)
        if problem is not None:
            raise InputError(f"{where}: {problem}")
        if (person, expression) in seen:
            raise InputError(
                f"{where}: {person} {expression} is listed again "
                f"(first at {seen[person, expression]})"
            )
        seen[person, expression] = where
        units = r.get("units") or None
        if units is not None:
            try:
                units = canonical_units(units)
            except InputError as e:
                raise InputError(f"{where}: {e}") from None
        scan, landmarks = (base / r["scan"]), (base / r["landmarks"])
        problem = None
        if not scan.is_file():
            problem = f"the scan {scan} does not exist"
        elif not landmarks.is_file():
            problem = f"the landmark file {landmarks} does not exist"
        entries.append(
            Entry(person, expression, scan, landmarks, units, r.get("template") or None, problem)
        )
    return _with_neutral_problems(Database(path, entries))


def _name_problem(person: str, expression: str) -> str | None:
    if not _NAME.match(person):
        return f"the person's name {person!r} is not letters, digits, '-' and '.'"
    if not _EXPRESSION.match(expression):
        return f"the expression's name {expression!r} is not letters, digits, '_', '-' and '.'"
    return None


def _with_neutral_problems(db: Database) -> Database:
    """Marks the expressions of a person who has no neutral scan."""
    neutral_of = {e.person for e in db.entries if e.is_neutral}
    out = []
    for e in db.entries:
        if not e.is_neutral and e.person not in neutral_of and e.problem is None:
            e = Entry(
                e.person,
                e.expression,
                e.scan,
                e.landmarks,
                e.units,
                e.template,
                f"{e.person} has no neutral scan ({NEUTRAL}) to fit the {e.expression} from",
            )
        out.append(e)
    db.entries = out
    return db
