"""Fidelity measures against ground truth: the distance of each fitted vertex to where that
vertex really is, not only to the scan surface."""
from __future__ import annotations

import numpy as np

from . import validate


def error_stats(errors: np.ndarray) -> dict:
    """median, p95 and max of per-vertex errors (mm)."""
    e = np.asarray(errors, np.float64)
    if e.size == 0:
        raise ValueError("no vertices to measure")
    return {"median": float(np.median(e)), "p95": float(np.percentile(e, 95)),
            "max": float(e.max()), "count": int(e.size)}


def correspondence_errors(fitted: np.ndarray, truth: np.ndarray, mask: np.ndarray | None = None
                          ) -> np.ndarray:
    """|fitted_i - truth_i| for the vertices in `mask` (all by default). `fitted` may have more
    rows than `truth` (a subdivided head: its first rows are the template's vertices)."""
    truth = validate.points("truth", truth)
    fitted = validate.points("fitted", fitted, min_rows=len(truth))[: len(truth)]
    d = np.linalg.norm(fitted - truth, axis=1)
    if mask is not None:
        d = d[validate.mask("mask", mask, len(truth))]
    return d
