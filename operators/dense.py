"""Dense adaptation (thesis 3.1.3 and beyond): every template vertex of the fitted region onto the
scan's surface. The fit's dense, snap and thesis-projection stages call these.

- ``nicp``: non-rigid ICP with a stiffness schedule on the template's own vertices, landmarks as
  soft constraints and rejection of bad matches (icp_fit); after Loop subdivision, a snap of the
  refined vertices onto the scan along its normals, unmatched parts following smoothly
  (snap_onto_scan); folds are repaired by repair.py.
- ``thesis``: cylindrical projection of the subdivided head, border smoothing and one Laplacian
  smoothing (thesis 3.1.3-3.1.4), as written (thesis_projection).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import validate
from ._native import core
from .errors import InputError
from .landmarks import Landmarks

#: Bending stiffness, relative, of the template vertices outside the fitted region (inner lips,
#: nostrils, the back of the head): they move as a piece with their surroundings instead of being
#: bent by them, which is what folds a mouth corner.
UNFITTED_BENDING = 1000.0


class ScanSurface:
    """A scan in template space with its BVH, built once and queried by every dense step."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray):
        self.vertices = validate.points("scan vertices", vertices)
        if len(faces) == 0:
            raise InputError(
                "the scan has no triangles: dense fitting needs a surface, not a point cloud"
            )
        self.faces = validate.triangles("scan faces", faces, len(self.vertices))
        self.bvh = core.TriangleBvh(self.vertices, self.faces)
        self.bvh.prepare(closest_points=True)  # the ray scene waits for a method that casts rays

    def distances(self, points: np.ndarray, max_distance: float = np.inf) -> np.ndarray:
        """Distance of each point to the surface (inf where nothing lies within max_distance)."""
        d = np.asarray(
            self.bvh.closest_points(validate.points("points", points), max_distance).distance
        )
        return np.where(np.isnan(d), np.inf, d)


@dataclass
class DenseResult:
    vertices: np.ndarray  #: (R,3) at the output level
    faces: np.ndarray  #: (RF,3)
    level: int
    matched: np.ndarray  #: (R,) vertices that lie on the scan by a match
    candidates: np.ndarray  #: (R,) vertices that were allowed to match
    rejected: dict  #: counts by reason, at the output level
    folds_removed: int = 0
    folds_left: int = 0
    unfolded_vertices: int = 0
    orientation: float = 1.0
    iterations: list = field(default_factory=list)

    def as_dict(self) -> dict:
        cand = int(self.candidates.sum())
        rejected = int(sum(self.rejected.values()))
        return {
            "level": self.level,
            "candidates": cand,
            "matched": int(self.matched.sum()),
            "rejected_fraction": rejected / max(cand, 1),
            "rejected": dict(self.rejected),
            "scan_orientation": "outward" if self.orientation > 0 else "inward (flipped)",
            "folds_removed": self.folds_removed,
            "folds_left": self.folds_left,
            "unfolded_vertices": self.unfolded_vertices,
            "iterations": list(self.iterations),
        }


def rejected_counts(rej) -> dict:
    """A core.MatchRejection's counts by reason, as the report names them."""
    return {
        "no_match": int(rej.missing),
        "too_far": int(rej.too_far),
        "normals_disagree": int(rej.normals_disagree),
        "on_scan_boundary": int(rej.on_boundary),
    }


@dataclass
class IcpFit:
    vertices: np.ndarray  #: (N,3) the template's vertices on the scan, template space
    orientation: float  #: +1 when the scan's triangles face outward
    iterations: list


def icp_fit(
    template,
    initial: np.ndarray,
    scan: ScanSurface,
    targets: Landmarks,
    settings,
    exclude=(),
    clock=None,
    extra=None,
) -> IcpFit:
    """Non-rigid ICP of `template`'s vertices from `initial` (template space) onto `scan`, with
    `settings` (a core.NonrigidIcpOptions): the ICP keeps the shape of `template` (the generic
    head, the morphable model's fit or a person's neutral). `extra`: more soft constraints
    (corners, weights, positions) beside the landmarks, as SkinTracks.constraints gives them,
    each weighted relative to the landmarks."""
    clock = clock or (lambda name, fn, *a, **k: fn(*a, **k))
    initial = validate.points("initial", initial, rows=template.num_vertices)
    fitted = template.at(0).fitted
    settings = core.NonrigidIcpOptions(**{k: getattr(settings, k) for k in settings.fields})
    settings.bending_weights = np.where(fitted, 1.0, UNFITTED_BENDING)
    corners, weights, positions = template.landmark_constraints(targets, exclude)
    if extra is not None:
        corners, weights, positions = (
            np.ascontiguousarray(np.concatenate([a, b]))
            for a, b in zip((corners, weights, positions), extra)
        )
        corners = corners.astype(np.int32)
    res = clock(
        "nicp",
        template.nonrigid_icp().fit,
        initial,
        template.vertices,
        scan.bvh,
        corners,
        weights,
        positions,
        fitted,
        settings,
    )
    iterations = [
        {
            "stiffness": it.stiffness,
            "accepted": int(it.accepted),
            "rms_distance_mm": float(it.rms_distance),
        }
        for it in res.iterations
    ]
    return IcpFit(np.asarray(res.vertices), float(res.orientation), iterations)


def snap_onto_scan(
    vertices: np.ndarray, level, scan: ScanSurface, orientation: float, rejection, clock=None
):
    """The refined head's candidates (`level`: a TemplateLevel) moved onto the scan along its
    normals, the correction spread into the vertices without a match: (vertices, matched,
    rejected counts)."""
    clock = clock or (lambda name, fn, *a, **k: fn(*a, **k))
    sn = clock(
        "snap",
        core.snap_to_surface,
        vertices,
        level.topology,
        scan.bvh,
        orientation,
        rejection,
        level.fitted,
    )
    return np.asarray(sn.vertices), np.asarray(sn.matched), rejected_counts(sn.rejection)


def matches_on_scan(vertices: np.ndarray, level, scan: ScanSurface, orientation: float, rejection):
    """Without a snap: which refined candidates would match the scan, and why the others do not:
    (matched, rejected counts)."""
    normals = core.vertex_normals(vertices, level.faces)
    hits = scan.bvh.closest_points(vertices, rejection.max_distance)
    rej = core.reject_matches(hits, normals, orientation, rejection, level.fitted)
    return np.asarray(rej.accepted), rejected_counts(rej)


def cylinder_axis(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The thesis's projection axis: vertical (+Y in template space) through the head's centroid."""
    return np.asarray(vertices, np.float64).mean(axis=0), np.array([0.0, 1.0, 0.0])


def thesis_projection(
    level, subdivided: np.ndarray, scan: ScanSurface, max_distance: float, clock=None
) -> DenseResult:
    """Thesis 3.1.3-3.1.4: each vertex of the subdivided head (`level`: its TemplateLevel) moves
    to the scan along the ray perpendicular to the vertical axis through the head's centroid
    (the hit nearest to it along that ray wins, within `max_distance`); then two averaging
    passes over the border where projected meets unprojected, and one Laplacian smoothing
    (factor 0.5, eq. 3.12) of the whole head."""
    clock = clock or (lambda name, fn, *a, **k: fn(*a, **k))
    x = validate.points("subdivided", subdivided)
    point, direction = cylinder_axis(x)
    hits = clock(
        "cylindrical_projection",
        core.cylindrical_projection,
        scan.bvh,
        x,
        point,
        direction,
        max_distance,
    )
    hit = np.asarray(hits.triangle) >= 0
    x = np.where(hit[:, None], np.asarray(hits.points), x)
    topo = level.topology
    x = clock("border_smooth", core.border_smooth, x, topo, hit, 2)
    x = clock("laplacian_smooth", core.laplacian_smooth, x, topo, 0.5, 1)
    faces = level.faces
    folds = int(core.count_flipped_triangles(level.rest, x, faces))
    n = len(x)
    return DenseResult(
        np.asarray(x),
        faces,
        level.level,
        hit,
        np.ones(n, bool),
        {
            "no_match": int(n - hit.sum()),
            "too_far": 0,
            "normals_disagree": 0,
            "on_scan_boundary": 0,
        },
        folds_left=folds,
    )
