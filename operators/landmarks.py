"""Landmark files: JSON ``{"units": "mm", "landmarks": [{"name": "...", "position": [x, y, z]}]}``.

``units`` may be a length unit (mm, cm, m, in, ...) or ``"unknown"`` when the scan's scale is to be
found by registration. Any other string is refused, so that a typo cannot silently rescale a head.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import validate
from .errors import InputError, describe_os_error
from .outputs import write_atomic

#: millimetres per unit, for the units a landmark file may declare.
UNITS_TO_MM = {"um": 1e-3, "mm": 1.0, "cm": 10.0, "dm": 100.0, "m": 1000.0, "in": 25.4, "ft": 304.8}
UNKNOWN_UNITS = "unknown"
_UNIT_ALIASES = {
    "millimetre": "mm",
    "millimeter": "mm",
    "millimetres": "mm",
    "millimeters": "mm",
    "centimetre": "cm",
    "centimeter": "cm",
    "centimetres": "cm",
    "centimeters": "cm",
    "metre": "m",
    "meter": "m",
    "metres": "m",
    "meters": "m",
    "inch": "in",
    "inches": "in",
    "micron": "um",
    "µm": "um",
    "arbitrary": UNKNOWN_UNITS,
}


def canonical_units(units: str | None) -> str:
    """The canonical spelling of a unit, or ``"unknown"``; ValueError for anything else."""
    if units is None:
        return UNKNOWN_UNITS
    u = str(units).strip().lower()
    u = _UNIT_ALIASES.get(u, u)
    if u == UNKNOWN_UNITS or u in UNITS_TO_MM:
        return u
    raise InputError(
        f"unknown units {units!r}; use one of {', '.join(UNITS_TO_MM)} or "
        f"'{UNKNOWN_UNITS}' to let registration find the scale"
    )


def nearest_units(mm_per_unit: float) -> tuple[str, float]:
    """The declared unit closest to a measured scale (log ratio), and that ratio."""
    best = min(UNITS_TO_MM, key=lambda u: abs(np.log(mm_per_unit / UNITS_TO_MM[u])))
    return best, mm_per_unit / UNITS_TO_MM[best]


@dataclass
class Landmarks:
    """Named 3-D points in one frame. ``positions`` (L,3) float64."""

    names: list[str]
    positions: np.ndarray
    units: str = UNKNOWN_UNITS
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        if isinstance(self.names, (str, bytes)) or not hasattr(self.names, "__iter__"):
            raise InputError(
                f"`names` should be a list of landmark names, got " f"{type(self.names).__name__}"
            )
        self.names = validate.names("landmark names", self.names)
        self.positions = validate.points(
            "landmark positions", self.positions, rows=len(self.names), min_rows=0
        )
        self.units = canonical_units(self.units)

    def __len__(self) -> int:
        return len(self.names)

    def subset(self, names) -> Landmarks:
        index = {n: i for i, n in enumerate(self.names)}
        missing = [n for n in names if n not in index]
        if missing:
            raise InputError(f"no landmarks named {', '.join(missing)}")
        rows = [index[n] for n in names]
        return Landmarks(list(names), self.positions[rows], self.units, dict(self.meta))

    def transformed(self, matrix: np.ndarray, units: str | None = None) -> Landmarks:
        m = validate.matrix4("matrix", matrix)
        p = self.positions @ m[:3, :3].T + m[:3, 3]
        return Landmarks(
            list(self.names), p, self.units if units is None else units, dict(self.meta)
        )


def held_out_folds(names, folds: int) -> list[list[str]] | None:
    """The landmark `names` split into `folds` folds to hold out in turn: every folds-th name,
    so that each fold spreads over the face as the names do. None when there are too few to
    leave each fit at least as many as it holds out (fewer than 2 * folds)."""
    names = list(names)
    if len(names) < 2 * folds:
        return None
    return [names[k::folds] for k in range(folds)]


def read_landmarks(path: str | os.PathLike) -> Landmarks:
    """Reads a landmark JSON file. ValueError names the file and the entry that is wrong."""
    path = Path(validate.path("path", path))
    if path.is_dir():
        raise InputError(f"{path} is a folder, not a landmark file")
    if not path.is_file():
        raise FileNotFoundError(f"no landmark file at {path}")
    try:
        doc = json.loads(path.read_bytes().decode("utf-8"))
    except OSError as e:
        raise InputError(describe_os_error(e, f"reading {path}")) from e
    except UnicodeDecodeError:
        raise InputError(
            f"{path.name}: not a landmark file (not UTF-8 text; expected JSON like "
            '{"units": "mm", "landmarks": [{"name": ..., "position": [x, y, z]}]})'
        ) from None
    except json.JSONDecodeError as e:
        raise InputError(f"{path.name}: not valid JSON ({e})") from None
    try:
        return landmarks_from_dict(doc)
    except InputError as e:
        raise InputError(f"{path.name}: {e}") from None


def landmarks_from_dict(doc) -> Landmarks:
    if not isinstance(doc, dict) or not isinstance(doc.get("landmarks"), list):
        raise InputError("expected an object with a 'landmarks' list")
    names, positions = [], []
    for k, entry in enumerate(doc["landmarks"]):
        if not isinstance(entry, dict) or "name" not in entry or "position" not in entry:
            raise InputError(f"landmark {k} needs a 'name' and a 'position'")
        p = entry["position"]
        if not isinstance(p, (list, tuple)) or len(p) != 3:
            raise InputError(f"landmark {entry['name']!r}: position should be [x, y, z], got {p!r}")
        try:
            p = [float(x) for x in p]
        except (TypeError, ValueError):
            raise InputError(f"landmark {entry['name']!r}: position {p!r} is not numeric") from None
        if not np.all(np.isfinite(p)):
            raise InputError(f"landmark {entry['name']!r}: position contains NaN or infinity")
        names.append(str(entry["name"]))
        positions.append(p)
    meta = {k: v for k, v in doc.items() if k not in ("landmarks", "units")}
    return Landmarks(
        names,
        np.asarray(positions, np.float64).reshape(-1, 3),
        doc.get("units", UNKNOWN_UNITS),
        meta,
    )


def landmarks_to_dict(lm: Landmarks) -> dict:
    doc = {"units": lm.units}
    doc.update({k: v for k, v in lm.meta.items() if k not in ("units", "landmarks")})
    doc["landmarks"] = [
        {"name": n, "position": [round(float(x), 6) for x in p]}
        for n, p in zip(lm.names, lm.positions)
    ]
    return doc


def write_landmarks(path: str | os.PathLike, lm: Landmarks) -> None:
    validate.instance("lm", lm, Landmarks)
    write_atomic(
        Path(validate.path("path", path)),
        (json.dumps(landmarks_to_dict(lm), indent=1) + "\n").encode(),
    )


def choose_frame(
    landmarks: Landmarks, surface_points: np.ndarray, frames: dict
) -> tuple[str, float]:
    """Which of several candidate frames puts the landmarks on a scan.

    `frames` maps a name to a 4x4 matrix taking landmark-file coordinates into the scan's; the
    one with the smallest median landmark-to-nearest-scan-point distance wins. Returns its name
    and that distance (scan units). Picked landmarks lie on the scan, so the right frame gives a
    distance near the scan's point spacing and a wrong one a distance near the head's size.
    """
    from ._native import core  # local: keeps this module importable for file handling alone

    pts = validate.points("surface_points", surface_points)
    if len(landmarks) == 0:
        raise InputError("the landmark file has no landmarks")
    tree = core.KdTree(pts)
    best, best_d = None, np.inf
    for name, m in frames.items():
        _, d = tree.nearest(landmarks.transformed(m).positions)
        med = float(np.median(d))
        if med < best_d:
            best, best_d = name, med
    return best, best_d
