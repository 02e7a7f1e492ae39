"""Dense adaptation (thesis 3.1.3 and beyond): every template vertex of the fitted region onto the
scan's surface.

Two methods:
- ``nicp``: non-rigid ICP with a stiffness schedule on the template's own vertices, landmarks as
  soft constraints, rejection of bad matches, then Loop subdivision and a last snap of the refined
  vertices onto the scan along its normals; unmatched parts follow smoothly, and any fold is
  removed.
- ``thesis``: cylindrical projection of the subdivided head, border smoothing and one Laplacian
  smoothing (thesis 3.1.3-3.1.4), as written.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import validate
from ._native import core
from .landmarks import Landmarks
from .template import Template
from .errors import InputError

#: Bending stiffness, relative, of the template vertices outside the fitted region (inner lips,
#: nostrils, the back of the head): they move as a piece with their surroundings instead of being
#: bent by them, which is what folds a mouth corner.
UNFITTED_BENDING = 1000.0


@dataclass
class DenseOptions:
    """Settings of the dense stage. Distances are in template millimetres."""

    stiffness: tuple = (100.0, 30.0, 10.0, 3.0, 1.0)
    iterations_per_stage: int = 4
    landmark_weight: float = 1.0
    point_to_plane: float = 0.9
    max_distance: float = 10.0
    max_normal_angle_deg: float = 60.0
    reject_boundary: bool = True
    snap: bool = True
    diffusion_passes: int = 30
    #: thesis method: how far along the cylinder ray a hit may be.
    cylinder_max_distance: float = 20.0

    def validated(self) -> "DenseOptions":
        s = [validate.scalar("stiffness", x, nonnegative=True) for x in self.stiffness]
        if not s:
            raise InputError("`stiffness` needs at least one stage")
        self.stiffness = tuple(s)
        validate.integer("iterations_per_stage", self.iterations_per_stage, low=1, high=100)
        validate.scalar("landmark_weight", self.landmark_weight, nonnegative=True)
        validate.scalar("point_to_plane", self.point_to_plane, low=0.0, high=1.0)
        validate.scalar("max_distance", self.max_distance, positive=True)
        validate.scalar("max_normal_angle_deg", self.max_normal_angle_deg, low=0.0, high=180.0)
        validate.integer("diffusion_passes", self.diffusion_passes, low=0, high=10000)
        validate.scalar("cylinder_max_distance", self.cylinder_max_distance, positive=True)
        return self

    def rejection(self):
        return core.RejectionOptions(self.max_distance, self.max_normal_angle_deg,
                                     self.reject_boundary)


class ScanSurface:
    """A scan in template space with its BVH, built once and queried by every dense step."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray):
        self.vertices = validate.points("scan vertices", vertices)
        if len(faces) == 0:
            raise InputError("the scan has no triangles: dense fitting needs a surface, not a "
                             "point cloud")
        self.faces = validate.triangles("scan faces", faces, len(self.vertices))
        self.bvh = core.TriangleBvh(self.vertices, self.faces)
        self.bvh.prepare(closest_points=True)  # the ray scene waits for a method that casts rays

    def distances(self, points: np.ndarray, max_distance: float = np.inf) -> np.ndarray:
        """Distance of each point to the surface (inf where nothing lies within max_distance)."""
        d = np.asarray(self.bvh.closest_points(validate.points("points", points), max_distance).distance)
        return np.where(np.isnan(d), np.inf, d)


@dataclass
class DenseResult:
    vertices: np.ndarray          #: (R,3) at the output level
    faces: np.ndarray             #: (RF,3)
    level: int
    matched: np.ndarray           #: (R,) vertices that lie on the scan by a match
    candidates: np.ndarray        #: (R,) vertices that were allowed to match
    rejected: dict                #: counts by reason, at the output level
    folds_removed: int = 0
    folds_left: int = 0
    unfolded_vertices: int = 0
    orientation: float = 1.0
    iterations: list = field(default_factory=list)
    timings_ms: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        cand = int(self.candidates.sum())
        rejected = int(sum(self.rejected.values()))
        return {"level": self.level, "candidates": cand, "matched": int(self.matched.sum()),
                "rejected_fraction": rejected / max(cand, 1), "rejected": dict(self.rejected),
                "scan_orientation": "outward" if self.orientation > 0 else "inward (flipped)",
                "folds_removed": self.folds_removed, "folds_left": self.folds_left,
                "unfolded_vertices": self.unfolded_vertices,
                "iterations": list(self.iterations)}


def _rejected(rej) -> dict:
    return {"no_match": int(rej.missing), "too_far": int(rej.too_far),
            "normals_disagree": int(rej.normals_disagree), "on_scan_boundary": int(rej.on_boundary)}


def landmark_constraints(template: Template, targets: Landmarks, exclude=()):
    """(corners, weights, positions) of the template landmarks named in `targets` (template
    space), for the core's soft landmark terms."""
    names = [n for n in targets.names if n not in set(exclude)]
    rows = template.landmark_rows(names)
    return (np.ascontiguousarray(template.landmark_corners[rows], np.int32),
            np.ascontiguousarray(template.landmark_weights[rows]),
            targets.subset(names).positions)


def nicp_fit(template: Template, initial: np.ndarray, scan: ScanSurface, targets: Landmarks,
             level: int, options: DenseOptions, exclude=(), clock=None, progress=None,
             before_refine=None, fold_reference: Template | None = None) -> DenseResult:
    """Non-rigid ICP of the template from `initial` (template vertices, template space) onto
    `scan`, then subdivision to `level` and a snap of the refined head onto the scan.
    `before_refine` is called before the refined template is needed (to wait for a thread that
    prepares it). The ICP keeps the shape of `template`; a fold is a triangle turned over
    against `fold_reference` (by default `template` too), which the repair takes out."""
    o = options.validated()
    clock = clock or (lambda name, fn, *a, **k: fn(*a, **k))
    initial = validate.points("initial", initial, rows=template.num_vertices)
    fitted = template.fitted_region()
    icp_options = core.NonrigidIcpOptions()
    icp_options.stiffness = list(o.stiffness)
    icp_options.iterations_per_stage = o.iterations_per_stage
    icp_options.landmark_weight = o.landmark_weight
    icp_options.point_to_plane = o.point_to_plane
    icp_options.rejection = o.rejection()
    icp_options.bending_weights = np.where(fitted, 1.0, UNFITTED_BENDING)
    corners, weights, positions = landmark_constraints(template, targets, exclude)
    icp = template.nonrigid_icp()
    res = clock("nicp", icp.fit, initial, template.vertices, scan.bvh, corners, weights, positions,
                fitted, icp_options)
    iterations = [{"stiffness": it.stiffness, "accepted": int(it.accepted),
                   "rms_distance_mm": float(it.rms_distance)} for it in res.iterations]
    x = np.asarray(res.vertices)
    reference = fold_reference or template
    if level > 0:
        # Refinement carries a fold of the coarse head (the ICP can fold a big smile's mouth
        # corner) into many small ones, more than the repair after the snap takes out: repair
        # it here, where it is one.
        x = np.asarray(clock("unfold_coarse", core.unfold, x, reference.rest_shape(0),
                             template.topology(0)).vertices)
    if progress:
        progress("subdivision", 0.7)
    if before_refine is not None:
        clock("wait_for_template", before_refine)
    loop = clock("subdivide_setup", template.subdivision, level)
    x = clock("subdivide", loop.refine, x)
    faces = np.asarray(loop.refined_faces)
    candidates = template.fitted_region(level)
    topo = template.topology(level)
    if o.snap:
        if progress:
            progress("snap onto the scan", 0.85)
        sn = clock("snap", core.snap_to_surface, x, topo, scan.bvh, res.orientation, o.rejection(),
                   candidates, o.diffusion_passes)
        unsnapped, x, matched, rej = x, np.asarray(sn.vertices), np.asarray(sn.matched), sn.rejection
    else:
        normals = core.vertex_normals(x, faces)
        hits = scan.bvh.closest_points(x, o.max_distance)
        rej = core.reject_matches(hits, normals, res.orientation, o.rejection(), candidates)
        matched = np.asarray(rej.accepted)
    rest = reference.rest_shape(level)
    uf = clock("unfold", core.unfold, x, rest, topo)
    if uf.folded_after > 0 and o.snap:
        # Folds the repair could not take out were usually made by the snap, where the scan's
        # surface creases: keep those places where the ICP left them, and repair the rest.
        kept = clock("snap_folds", core.keep_unfolded_at_folds, unsnapped, x, rest, topo)
        again = clock("unfold", core.unfold, kept, rest, topo)
        if again.folded_after < uf.folded_after:
            uf = again
    return DenseResult(np.asarray(uf.vertices), faces, level, matched, candidates, _rejected(rej),
                       folds_removed=int(uf.folded_before - uf.folded_after),
                       folds_left=int(uf.folded_after), unfolded_vertices=int(np.sum(uf.moved)),
                       orientation=float(res.orientation), iterations=iterations)


def cylinder_axis(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The thesis's projection axis: vertical (+Y in template space) through the head's centroid."""
    return np.asarray(vertices, np.float64).mean(axis=0), np.array([0.0, 1.0, 0.0])


def thesis_projection(template: Template, subdivided: np.ndarray, level: int, scan: ScanSurface,
                      options: DenseOptions, clock=None) -> DenseResult:
    """Thesis 3.1.3-3.1.4: each vertex of the subdivided head moves to the scan along the ray
    perpendicular to the vertical axis through the head's centroid (the hit nearest to it along
    that ray wins); then two averaging passes over the border where projected meets unprojected,
    and one Laplacian smoothing (factor 0.5, eq. 3.12) of the whole head."""
    o = options.validated()
    clock = clock or (lambda name, fn, *a, **k: fn(*a, **k))
    x = validate.points("subdivided", subdivided)
    point, direction = cylinder_axis(x)
    hits = clock("cylindrical_projection", core.cylindrical_projection, scan.bvh, x, point,
                 direction, o.cylinder_max_distance)
    hit = np.asarray(hits.triangle) >= 0
    x = np.where(hit[:, None], np.asarray(hits.points), x)
    topo = template.topology(level)
    x = clock("border_smooth", core.border_smooth, x, topo, hit, 2)
    x = clock("laplacian_smooth", core.laplacian_smooth, x, topo, 0.5, 1)
    faces = np.asarray(template.subdivision(level).refined_faces)
    folds = int(core.count_flipped_triangles(template.rest_shape(level), x, faces))
    n = len(x)
    return DenseResult(np.asarray(x), faces, level, hit, np.ones(n, bool),
                       {"no_match": int(n - hit.sum()), "too_far": 0, "normals_disagree": 0,
                        "on_scan_boundary": 0}, folds_left=folds)
