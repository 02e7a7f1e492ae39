"""Fidelity measures against ground truth: the distance of each fitted vertex to where that
vertex really is, not only to the scan surface."""

from __future__ import annotations

import numpy as np

from . import validate
from ._native import core
from .errors import InputError
from .landmarks import held_out_folds


def error_stats(errors: np.ndarray) -> dict:
    """median, p95 and max of per-vertex errors (mm)."""
    e = np.asarray(errors, np.float64)
    if e.size == 0:
        raise InputError("no vertices to measure")
    return {
        "median": float(np.median(e)),
        "p95": float(np.percentile(e, 95)),
        "max": float(e.max()),
        "count": int(e.size),
    }


def correspondence_errors(
    fitted: np.ndarray, truth: np.ndarray, mask: np.ndarray | None = None
) -> np.ndarray:
    """|fitted_i - truth_i| for the vertices in `mask` (all by default). `fitted` may have more
    rows than `truth` (a subdivided head: its first rows are the template's vertices)."""
    truth = validate.points("truth", truth)
    fitted = validate.points("fitted", fitted, min_rows=len(truth))[: len(truth)]
    d = np.linalg.norm(fitted - truth, axis=1)
    if mask is not None:
        d = d[validate.mask("mask", mask, len(truth))]
    return d


def scanned_mask(scan, truth: np.ndarray, within: float = 1.0) -> np.ndarray:
    """The vertices whose truth lies within `within` of the surface of `scan` (a Mesh in the
    truth's frame and units): the "scanned" split, for truth without a fit."""
    truth = validate.points("truth", truth)
    within = validate.scalar("within", within, positive=True)
    bvh = core.TriangleBvh(scan.vertices, scan.faces)
    return np.asarray(bvh.closest_points(truth, 10.0 * within).distance) < within


def fidelity(
    result,
    truth: np.ndarray,
    region: str = "face",
    scanned_within: float = 1.0,
    scanned: np.ndarray | None = None,
) -> dict:
    """The figures of the fidelity table for one fit against ground truth.

    `truth` (N,3): where each template vertex really is, in the scan's frame and units (mm).
    Vertices of `region` are split into *scanned* (truth within `scanned_within` of the scan
    surface) and *all*. Returns correspondence errors (|fit - truth|) and the fit's distance to
    the scan surface, in scan units, and the number of flipped triangles. `scanned` may give the
    split instead (for a damaged copy of a scan, the clean scan's split), and is returned.
    """
    if result.scan_surface is None:
        raise InputError("fidelity needs a fit whose dense stage ran")
    t = result.template
    truth = validate.points("truth", truth, rows=t.num_vertices)
    mask = t.regions[region]
    to_scan_units = 1.0 / result.registration.scale
    if scanned is None:
        truth_t = result.registration.to_template(truth)
        truth_d = result.scan_surface.distances(truth_t, 10.0 * scanned_within / to_scan_units)
        scanned = mask & (truth_d * to_scan_units < scanned_within)
    scanned = validate.mask("scanned", scanned, t.num_vertices)
    fitted = result.vertices_in("scan")[: t.num_vertices]
    e = np.linalg.norm(fitted - truth, axis=1)
    surface = result.scan_surface.distances(result.vertices[: t.num_vertices], 20.0) * to_scan_units
    flipped = int(
        core.count_flipped_triangles(t.at(result.level).rest, result.vertices, result.faces)
    )
    return {
        "scanned": {
            "count": int(scanned.sum()),
            "correspondence": error_stats(e[scanned]),
            "surface_distance": error_stats(surface[scanned]),
        },
        "all": {"count": int(mask.sum()), "correspondence": error_stats(e[mask])},
        "flipped_triangles": flipped,
        "scanned_mask": scanned,
    }


def held_out_landmark_errors(scan, landmarks, template, method: str, folds: int = 3):
    """Landmarks as a witness the fit did not see: the picks split into `folds` (every
    folds-th name), each left out of the fit in turn. Returns (errors, off_span): each held-out
    pick's distance from the fitted head's landmark vertex (mm, by the registration's scale),
    and for each fold whether the fit found the person outside the model's span."""
    from .fit import FitOptions, fit

    folds = validate.integer("folds", folds, low=2)
    names = list(landmarks.names)
    split = held_out_folds(names, folds)
    if split is None:
        raise InputError(f"{len(names)} landmarks are too few to hold out in {folds} folds")
    errors, off_span = [], []
    for held in split:
        used = [n for n in names if n not in held]
        r = fit(scan, landmarks, template, FitOptions(method=method, landmarks_used=used))
        at = template.landmark_positions(held, r.vertices_in("scan")[: template.num_vertices])
        d = np.linalg.norm(at - landmarks.subset(held).positions, axis=1)
        errors.append(d * r.registration.scale)
        off_span.append(bool(r.off_span))
    return np.concatenate(errors), off_span
