"""The fit report: JSON that records what a fit did and how well, for people and for scripts."""

from __future__ import annotations

import os
import platform
import time
from pathlib import Path

from ._native import core
from .fit import FitResult
from .mesh_io import keeps_uv
from .outputs import json_bytes, plain, write_atomic
from .quality import measure


def fit_report(
    result: FitResult,
    *,
    frame: str,
    scan=None,
    scan_path=None,
    landmarks_path=None,
    output_path=None,
    timings_ms: dict | None = None,
    quality=None,
) -> dict:
    """A JSON-ready dict. `timings_ms` adds stages timed outside fit() (file reading, writing);
    `quality`, the fit's quality.measure if the caller has it already."""
    reg = result.registration
    timings = dict(timings_ms or {})
    timings.update(result.timings_ms)
    if quality is not None:
        quality = quality.as_dict()
    elif result.scan_surface is not None:
        t0 = time.perf_counter()
        quality = measure(result).as_dict()
        timings["quality"] = (time.perf_counter() - t0) * 1e3
    timings["total"] = sum(v for k, v in timings.items() if k != "total")
    doc = {
        "mimic_version": core.__version__,
        "python": platform.python_version(),
        "method": {"name": result.method.name, "description": result.method.description},
        "plan": result.plan.as_dict(),
        "stages": list(result.stages),
        "frame": frame,
        "output_units": "mm"
        if frame == "template"
        else (reg.declared_units if reg.declared_units != "unknown" else reg.detected_units),
        "scan": {
            "path": None if scan_path is None else str(scan_path),
            "vertices": None if scan is None else scan.num_vertices,
            "faces": None if scan is None else scan.num_faces,
        },
        "landmarks_path": None if landmarks_path is None else str(landmarks_path),
        "landmarks_used": list(result.scan_landmarks.names),
        "output": {
            "path": None if output_path is None else str(output_path),
            "vertices": int(len(result.vertices)),
            "faces": int(len(result.faces)),
            "subdivision_level": result.level,
        },
        "template": {
            "name": result.template.name,
            "vertices": result.template.num_vertices,
            "path": None if result.template.path is None else str(result.template.path),
        },
        "registration": reg.as_dict(),
        "landmark_check": None
        if result.landmark_check is None
        else {
            "inconsistent": list(result.landmark_check.inconsistent),
            "threshold_mm": result.landmark_check.threshold_mm,
        },
        "sparse": None if result.sparse is None else result.sparse.as_dict(),
        "model": None if result.model_fit is None else result.model_fit.as_dict(),
        "residual_correction": None if result.correction is None else result.correction.as_dict(),
        "off_span": result.off_span,
        "rest_share": None if result.rest_share is None else result.rest_share.as_dict(),
        "expression_residual": (
            None if result.expression_residual is None else result.expression_residual.as_dict()
        ),
        "skin_tracks": None if result.tracks is None else result.tracks.as_dict(),
        "dense": None if result.dense is None else result.dense.as_dict(),
        "quality": quality,
        "landmarks": result.landmark_table(),
        "timings_ms": {k: round(v, 3) for k, v in timings.items()},
    }
    return plain(doc)


def judged_fit(
    result: FitResult,
    *,
    frame: str,
    scan,
    scan_path=None,
    landmarks_path=None,
    output_path=None,
    person: str | None = None,
    expression: str | None = None,
    timings_ms: dict | None = None,
):
    """(the head as a Mesh recording who and what it is, its report with the head's record and
    the verdict, the verdict) for a fit; the report and verdict are None when the fit stopped
    before the scan's surface was met. What the command line and the batch write. The head
    carries the template's UV layout unless `output_path` names a format that drops it."""
    from .verdict import judge

    mesh = result.mesh(frame, uv=output_path is None or keeps_uv(output_path))
    mesh.meta.update({k: v for k, v in (("person", person), ("expression", expression)) if v})
    if result.scan_surface is None:
        return mesh, None, None
    doc = fit_report(
        result,
        frame=frame,
        scan=scan,
        scan_path=scan_path,
        landmarks_path=landmarks_path,
        output_path=output_path,
        timings_ms=timings_ms,
    )
    verdict = judge(doc, expression=expression)
    doc["head"] = {"person": person, "expression": expression, **mesh.meta}
    doc["verdict"] = verdict.as_dict()
    return mesh, doc, verdict


def write_report(path: str | os.PathLike, doc: dict) -> None:
    """Writes the report as JSON, atomically (see outputs.write_atomic)."""
    write_atomic(Path(path), json_bytes(doc))
