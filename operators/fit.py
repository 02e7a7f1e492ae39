"""The fitting pipeline: a generic head fitted to one scan, so that every head shares one mesh.

Stages (thesis 3.1): registration (Procrustes), sparse adaptation (RBF warp), dense adaptation
onto the scan with Loop subdivision, and smoothing. Each stage is a function of its own elsewhere
in this package; this module chains them, times them, reports progress and keeps every
intermediate result for the report.
"""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field, replace

import numpy as np

from . import validate
from ._native import core
from .landmarks import UNITS_TO_MM, Landmarks
from .mesh_io import Mesh
from .progress import ProgressCallback, report
from .expression import head_level
from .dense import DenseOptions, DenseResult, ScanSurface, nicp_fit, thesis_projection
from .morphable import ModelFit, ModelOptions, fit_model
from .registration import Registration, register
from .sparse import LandmarkCheck, SparseFit, find_inconsistent_landmarks, sparse_fit
from .template import Template, as_template
from .errors import InputError

#: What `--until` may stop after. The result is always subdivided to the requested level.
STAGES = ("register", "sparse", "dense")


@dataclass(frozen=True)
class Method:
    """The settings that make up a fitting method."""

    name: str
    description: str
    robust_registration: bool
    check_landmarks: bool
    kernel: str
    length_scale: float
    regularization: float
    affine: bool
    dense: str  #: "nicp" or "cylindrical"
    #: "model": the template's morphable model is fitted first, in place of the RBF warp, and
    #: the ICP keeps its shape; "none": the RBF-warped generic head is the ICP's start and rest.
    prior: str = "none"


METHODS = {
    "thesis": Method(
        "thesis", "The thesis as written: plain Procrustes, an RBF warp with the "
        "sqrt(log10(r^2+1)) kernel on millimetres and an affine part, Loop subdivision, "
        "cylindrical projection, border smoothing (two averaging passes) and one Laplacian "
        "smoothing (factor 0.5).", robust_registration=False, check_landmarks=False,
        kernel="thesis", length_scale=1.0, regularization=0.0, affine=True, dense="cylindrical"),
    "nicp": Method(
        "nicp", "Robust registration that names mis-picked landmarks, a biharmonic RBF warp "
        "without linear extrapolation, non-rigid ICP with a stiffness schedule and rejection of "
        "bad matches, Loop subdivision, a snap along the scan's normals with smooth fill of "
        "holes, and fold removal.", robust_registration=True, check_landmarks=True,
        kernel="biharmonic", length_scale=1.0, regularization=0.0, affine=False, dense="nicp"),
    "model": Method(
        "model", "As nicp, but the template's morphable model (identity modes and expression "
        "shapes) is fitted to the landmarks and the scan's surface first, in place of the RBF "
        "warp, and the non-rigid ICP keeps that shape rather than the generic head's: the model "
        "knows where skin slides in a smile, which the surface cannot show. Fitting an "
        "expression from the person's fitted neutral, only the model's expressions are fitted, "
        "on the neutral's shape.",
        robust_registration=True, check_landmarks=True, kernel="biharmonic", length_scale=1.0,
        regularization=0.0, affine=False, dense="nicp", prior="model"),
}
DEFAULT_METHOD = "model"
#: Below this many landmarks the consistency check is skipped.
MIN_LANDMARKS_TO_CHECK = 20


@dataclass
class FitOptions:
    #: None: the best the template allows, DEFAULT_METHOD ("model") if it has a morphable model,
    #: else "nicp".
    method: str | None = None
    subdivisions: int = 0
    #: Landmark names that drive the fit (default: every landmark in the file; each must be
    #: defined on the template). Names in the file beyond these are ignored.
    landmarks_used: list[str] | None = None
    #: Landmark names to register with (default: those used). The warp uses all used ones.
    registration_landmarks: list[str] | None = None
    #: Overrides of the method's warp settings; None keeps the method's own.
    kernel: str | None = None
    length_scale: float | None = None
    regularization: float | None = None
    allow_reflection: bool = False
    #: Stop after this stage.
    until: str = STAGES[-1]
    dense: DenseOptions = field(default_factory=DenseOptions)
    #: The morphable-model fit (method "model").
    model: ModelOptions = field(default_factory=ModelOptions)
    #: The dense stage after the model fit: the model's shape is close in shape and in
    #: correspondence, so the ICP starts less stiff and the landmarks (1 mm of picking error,
    #: which the model already averaged out) barely pull. On the 9 shared scans, against the
    #: nicp schedule (stiffness 100 down to 1, landmark weight 1): scanned median 0.16-0.22 mm,
    #: was 0.39-0.44 with one fold left, and the ICP takes about 400 ms, was 740.
    dense_after_model: DenseOptions = field(default_factory=lambda: DenseOptions(
        stiffness=(10.0, 3.0, 1.0), landmark_weight=0.1))
    #: The person's own fitted neutral (template vertices, any frame and units): fit an
    #: expression scan from it instead of from the generic head, so that what does not move
    #: keeps its place and only the motion is solved for.
    neutral: np.ndarray | None = None
    #: When fitting from the neutral: landmark motions (expression pick minus the neutral's
    #: landmark, template mm) shorter than the first value are taken as picking noise and
    #: dropped, those longer than the second kept whole, and those between scaled linearly, so
    #: that still landmarks hold still and moving ones pull.
    landmark_motion_ramp: tuple = (1.5, 3.0)
    #: The dense stage when fitting from the neutral with nicp (the model method uses
    #: `dense_after_model` either way). The person's own shape is already close,
    #: so the ICP runs longer (12 iterations a stage, down to stiffness 0.3) and the landmarks
    #: that moved hold harder. Measured on the shared smiles against 4 iterations and
    #: stiffness 1: motion-vector error median 0.59-0.77 mm (was 0.62-0.87) and 1.12-1.41 mm
    #: where the face moves more than 3 mm (was 1.15-1.57).
    dense_from_neutral: DenseOptions = field(default_factory=lambda: DenseOptions(
        stiffness=(100.0, 30.0, 10.0, 3.0, 1.0, 0.3), iterations_per_stage=12,
        landmark_weight=3.0))

    def validated(self) -> "FitOptions":
        if self.method is not None:
            validate.choice("method", self.method, METHODS)
        validate.integer("subdivisions", self.subdivisions, low=0, high=3)
        validate.choice("until", self.until, STAGES)
        self.dense.validated()
        self.dense_from_neutral.validated()
        self.dense_after_model.validated()
        self.model.validated()
        ramp = [validate.scalar("landmark_motion_ramp", x, nonnegative=True)
                for x in self.landmark_motion_ramp]
        if len(ramp) != 2 or ramp[1] < ramp[0]:
            raise InputError(f"`landmark_motion_ramp` should be (start, end) with start <= end, "
                             f"got {self.landmark_motion_ramp!r}")
        self.landmark_motion_ramp = tuple(ramp)
        return self

    def for_template(self, template: Template) -> "FitOptions":
        """These options with the method decided: the one chosen, else DEFAULT_METHOD for a
        template with a morphable model and "nicp" for one without."""
        if self.method is not None:
            return self
        return replace(self, method=DEFAULT_METHOD if template.model_path else "nicp")

    def uses_model(self) -> bool:
        """Whether the fit starts from the template's morphable model (from a neutral: its
        expressions on the person's neutral)."""
        return self.resolved_method().prior == "model"

    def dense_options(self) -> DenseOptions:
        """The dense stage's settings: `dense_after_model` after a model fit, else
        `dense_from_neutral` with a neutral, else `dense`."""
        if self.uses_model():
            return self.dense_after_model
        return self.dense if self.neutral is None else self.dense_from_neutral

    def resolved_method(self) -> Method:
        if self.method is None:
            raise InputError("no fitting method chosen yet: FitOptions.for_template(template) "
                             "picks the template's default")
        m = METHODS[self.method]
        changes = {k: v for k, v in (("kernel", self.kernel), ("length_scale", self.length_scale),
                                     ("regularization", self.regularization)) if v is not None}
        return replace(m, **changes)


@dataclass
class FitResult:
    vertices: np.ndarray            #: (R,3) the fitted head, template space (mm)
    faces: np.ndarray               #: (RF,3) its triangles
    template: Template
    level: int                      #: subdivision level of `vertices`
    method: Method
    registration: Registration
    landmark_check: LandmarkCheck | None
    sparse: SparseFit | None
    scan_landmarks: Landmarks
    stages: list[str]
    timings_ms: dict[str, float] = field(default_factory=dict)
    dense: DenseResult | None = None
    scan_surface: ScanSurface | None = None  #: the scan in template space, when dense ran
    model_fit: ModelFit | None = None  #: the morphable model's fit (method "model")

    def vertices_in(self, frame: str) -> np.ndarray:
        """The fitted vertices in the "template" frame (mm) or the "scan" frame (scan units)."""
        validate.choice("frame", frame, ("template", "scan"))
        return self.vertices if frame == "template" else self.registration.to_scan(self.vertices)

    def mesh(self, frame: str = "template") -> Mesh:
        """The fitted head as a Mesh, recording its template, level and frame (kept in the files
        Mimic writes, so that expressions can check what they are given)."""
        rotation, mm = self.pose_in(frame)
        return Mesh(self.vertices_in(frame), self.faces,
                    {"template": self.template.name, "level": self.level, "frame": frame,
                     "template_rotation": ",".join(f"{x:.12g}" for x in rotation.ravel()),
                     "mm_per_unit": f"{mm:.12g}"})

    def pose_in(self, frame: str) -> tuple[np.ndarray, float]:
        """How the head's `frame` relates to the template's: the rotation that turns its
        directions into the template's axes, and the millimetres of one of its units (for a scan
        in unknown units, the registration's scale, which sizes the person to the template)."""
        validate.choice("frame", frame, ("template", "scan"))
        if frame == "template":
            return np.eye(3), 1.0
        reg = self.registration
        units = reg.declared_units if reg.declared_units in UNITS_TO_MM else reg.detected_units
        return np.asarray(reg.transform.rotation), UNITS_TO_MM.get(units, reg.scale)

    def landmark_table(self) -> list[dict]:
        """Per scan landmark: its distance to the template's landmark after registration, after
        the warp and on the final head (mm, template space)."""
        lm = self.scan_landmarks
        names = [n for n in lm.names if n in self.template.landmark_names]
        targets = self.registration.to_template(lm.subset(names).positions)
        after_reg = np.linalg.norm(self.template.landmark_positions(names) - targets, axis=1)
        final_base = self.vertices[: self.template.num_vertices]
        rows = []
        warped = (self.sparse.vertices if self.sparse is not None else
                  self.model_fit.vertices if self.model_fit is not None else None)
        used = set(self.registration.names)
        excluded = set(self.landmark_check.inconsistent) if self.landmark_check else set()
        for k, name in enumerate(names):
            row = {"name": name, "registration_mm": float(after_reg[k]),
                   "used_for_registration": name in used, "outlier": name in excluded}
            if name in used:
                row["registration_weight"] = float(self.registration.weights[self.registration.names.index(name)])
            if warped is not None:
                p = self.template.landmark_positions([name], warped)[0]
                row["warp_mm"] = float(np.linalg.norm(p - targets[k]))
            p = self.template.landmark_positions([name], final_base)[0]
            row["final_mm"] = float(np.linalg.norm(p - targets[k]))
            rows.append(row)
        return rows


def person_template(template: Template, neutral: np.ndarray) -> Template:
    """The template in the shape of a person's fitted neutral, brought into template space by
    the similarity that best maps its face onto the generic face."""
    n = validate.points("neutral", neutral)
    # A subdivided fit keeps the template's vertices first (on the scan, where it was fitted).
    n = n[: template.num_vertices] if head_level(template, n, "neutral") else n
    face = template.regions.get("face", np.ones(template.num_vertices, bool))
    to_template = core.align_on_region(n, template.vertices, face, True)
    return template.with_shape(np.asarray(to_template.apply(n)))


def shrink_landmark_motion(template: Template, targets: Landmarks, ramp=(1.5, 3.0)) -> Landmarks:
    """Targets moved toward the template's own landmarks: a motion m (target minus the
    template's landmark) of length |m| is kept in the proportion clip((|m| - a) / (b - a), 0, 1)
    for ramp (a, b). Two picks of a landmark that did not move differ by picking noise (about
    1 mm on the shared scans); this keeps that noise out of an expression fit."""
    a, b = (validate.scalar("landmark_motion_ramp", x, nonnegative=True) for x in ramp)
    base = template.landmark_positions(targets.names)
    m = targets.positions - base
    length = np.linalg.norm(m, axis=1, keepdims=True)
    keep = (length > a).astype(float) if b <= a else np.clip((length - a) / (b - a), 0.0, 1.0)
    return Landmarks(list(targets.names), base + m * keep, targets.units, dict(targets.meta))


def refine_on_rigid_region(reg: Registration, scan: Mesh, template: Template,
                           regions=("rigid_forehead", "rigid_nose_bridge"),
                           iterations: int = 6) -> Registration:
    """Registration refined by rigid ICP of the template's rigid regions (forehead, nose bridge,
    ears) onto the scan: for an expression scan fitted from the person's neutral, the parts that
    do not move set the pose, not the landmarks of a moving mouth."""
    present = [r for r in regions if r in template.regions]
    if not present or scan.num_faces == 0:
        return reg
    mask = np.any([template.regions[r] for r in present], axis=0) & template.fitted_region()
    if mask.sum() < 10:
        return reg
    points = template.vertices[mask]
    bvh = core.TriangleBvh(scan.vertices, scan.faces)
    transform = reg.transform
    for _ in range(iterations):
        in_scan = np.asarray(transform.inverse().apply(points))
        hits = bvh.closest_points(in_scan, 5.0 / transform.scale)
        ok = (np.asarray(hits.triangle) >= 0) & ~np.asarray(hits.on_boundary)
        if ok.sum() < 10:
            return reg
        # Scan points onto the template's, keeping the landmarks' scale (one person, one size).
        r = core.procrustes(np.asarray(hits.points)[ok] * transform.scale, points[ok],
                            allow_scale=False)
        transform = core.SimilarityTransform(transform.scale, np.asarray(r.transform.rotation),
                                             np.asarray(r.transform.translation))
    return replace(reg, transform=transform)


#: The landmarks' median distance to the scan (template mm) above which they are taken to be in
#: another frame or unit than the scan. Picks lie on the surface, within a scan's spacing.
LANDMARKS_OFF_SCAN_MM = 10.0


def check_landmarks_on_scan(scan: Mesh, landmarks: Landmarks, reg: Registration,
                            surface: ScanSurface | None = None) -> None:
    """Refuses landmarks that do not lie on their scan (another frame, another unit, another
    scan's file), with a message that says which it looks like."""
    if scan.num_vertices == 0 or len(landmarks) == 0:
        return
    picks = reg.to_template(landmarks.positions)
    if surface is not None:
        d = surface.distances(picks, 5 * LANDMARKS_OFF_SCAN_MM)
    else:
        tree = core.KdTree(reg.to_template(scan.vertices))
        d = np.asarray(tree.nearest(picks)[1])
    off = float(np.median(np.where(np.isfinite(d), d, np.inf)))
    if off <= LANDMARKS_OFF_SCAN_MM:
        return
    # Landmarks saved in another unit than the scan sit at the scan's points times a unit's
    # ratio (the same origin, another scale): look for the ratio that puts them back on it.
    tree = core.KdTree(scan.vertices)
    best = None
    for factor in (10, 0.1, 25.4, 1 / 25.4, 100, 0.01, 1000, 0.001):
        d = np.asarray(tree.nearest(landmarks.positions * factor)[1])
        mm = float(np.median(d)) * reg.scale / factor  # scan units to template mm
        if mm <= LANDMARKS_OFF_SCAN_MM and (best is None or mm < best[0]):
            best = (mm, factor)
    where = "more than 50" if not np.isfinite(off) else f"{off:.0f}"
    if best is not None:
        raise InputError(
            f"the landmarks lie {where} mm (median) from the scan's surface, but times "
            f"{best[1]:.4g} they lie on it ({best[0]:.1f} mm): the landmark file is in another "
            "unit than the scan; save both in one")
    raise InputError(f"the landmarks lie {where} mm (median) from the scan's surface, so they "
                     "are not in the scan's frame: another frame, or another scan's landmarks")


def fit(scan: Mesh, scan_landmarks: Landmarks, template: Template | None = None,
        options: FitOptions | None = None, progress: ProgressCallback = None) -> FitResult:
    """Fits `template` (the default ICT skin if None) to `scan` guided by `scan_landmarks`.

    The scan and its landmarks are in the scan's own frame and units; the result is in template
    space, with `FitResult.vertices_in("scan")` for the scan's frame.
    """
    template = as_template(template)
    options = validate.instance("options", FitOptions() if options is None else options,
                                FitOptions).validated().for_template(template)
    generic = template
    if options.neutral is not None:
        template = person_template(template, options.neutral)
    if not isinstance(scan, Mesh):
        raise InputError(f"`scan` should be a Mesh, got {type(scan).__name__}")
    if not isinstance(scan_landmarks, Landmarks):
        raise InputError(f"`scan_landmarks` should be Landmarks, got {type(scan_landmarks).__name__}")
    if options.landmarks_used is not None:
        absent = [n for n in options.landmarks_used if n not in scan_landmarks.names]
        if absent:
            raise InputError(f"landmarks to use that the landmark file does not have: "
                             f"{', '.join(absent)}")
        scan_landmarks = scan_landmarks.subset(list(options.landmarks_used))
    unknown = [n for n in scan_landmarks.names if n not in template.landmark_names]
    if unknown:
        raise InputError(f"landmarks not defined on template {template.name}: {', '.join(unknown)}"
                         " (choose the ones to use with landmarks_used / --landmarks-used)")
    method = options.resolved_method()
    timings: dict[str, float] = {}
    stages: list[str] = []
    last = STAGES.index(options.until)
    wants_model = options.uses_model() and last >= STAGES.index("sparse")
    if scan.num_faces == 0 and (last >= STAGES.index("dense") or wants_model):
        raise InputError("the scan has no triangles: dense fitting and the morphable model need "
                         "a surface, not a point cloud (for a landmark-only fit use --method nicp "
                         "--until sparse)")

    def clock(name, fn, *args, **kwargs):
        t0 = time.perf_counter()
        out = fn(*args, **kwargs)
        timings[name] = timings.get(name, 0.0) + (time.perf_counter() - t0) * 1e3
        return out

    # Read once per template and process (64-98 ms in `./mimic fit` on S1dense), before anything
    # else can fail late.
    model = clock("load_model", generic.morphable_model) if wants_model else None

    # 1. Registration, then the landmarks' consistency; a mis-picked point is left out of both.
    report(progress, "registration", 0.0)
    reg = clock("register", register, scan_landmarks, template, names=options.registration_landmarks,
                robust=method.robust_registration, allow_reflection=options.allow_reflection)
    check = None
    warp_landmarks = scan_landmarks
    # Leave-one-out needs neighbours to predict from: with few landmarks each one is alone.
    if method.check_landmarks and len(warp_landmarks) >= MIN_LANDMARKS_TO_CHECK:
        check = clock("check_landmarks", find_inconsistent_landmarks, template,
                      warp_landmarks.transformed(reg.matrix, "mm"))
        if check.inconsistent:
            keep = [n for n in reg.names if n not in check.inconsistent]
            reg = clock("register", register, scan_landmarks, template, names=keep,
                        robust=method.robust_registration, allow_reflection=options.allow_reflection)
    stages.append("register")
    vertices, faces, level, sp = template.vertices, template.faces, 0, None

    if options.neutral is not None:
        reg = clock("register_rigid_regions", refine_on_rigid_region, reg, scan, template)

    # 2. Sparse adaptation: the RBF warp, or the morphable model fitted to landmarks and surface.
    targets = warp_landmarks.transformed(reg.matrix, "mm")
    if options.neutral is not None:
        targets = shrink_landmark_motion(template, targets, options.landmark_motion_ramp)
    excluded = check.inconsistent if check else ()
    dense = surface = model_fit = None
    if model is not None or last >= STAGES.index("dense"):
        report(progress, "scan search structure", 0.2)
        surface = clock("scan_bvh", ScanSurface, reg.to_template(scan.vertices), scan.faces)
    check_landmarks_on_scan(scan, warp_landmarks, reg, surface)
    shaped = template  #: the template in the shape the dense stage keeps
    if model is not None:
        report(progress, "morphable model", 0.25)
        # From a neutral, the person is known: only the model's expressions are fitted, on the
        # neutral's shape (the model's offsets add to any identity). The model's own scale
        # undoes the registration's, which sized the person to the template (or, from a
        # neutral, took the landmarks' scale, which moves with the expression: by 1.3% on S3's
        # big smile, about 1 mm across the face).
        from_neutral = options.neutral is not None
        model_fit = clock("model", fit_model, model, template, surface, targets,
                          options.dense_after_model.rejection(), options.model, excluded,
                          expressions_only=from_neutral,
                          expression_scale=reg.size_ratio if from_neutral else 1.0)
        vertices = model_fit.vertices
        shaped = template.with_shape(vertices)
        stages.append("sparse")
    elif last >= STAGES.index("sparse"):
        report(progress, "rbf warp", 0.25)
        sp = clock("rbf", sparse_fit, template, targets, kernel=method.kernel,
                   length_scale=method.length_scale, regularization=method.regularization,
                   affine=method.affine, exclude=excluded)
        vertices = sp.vertices
        stages.append("sparse")

    # 3. Dense adaptation, and Loop subdivision with stencils cached on the template.
    if last >= STAGES.index("dense"):
        if method.dense == "nicp":
            report(progress, "non-rigid ICP", 0.35)
            # The refined template's stencils and topology do not depend on the scan: build them
            # beside the ICP, which runs on the template's own vertices.
            failed: list[BaseException] = []

            def prepare(level=options.subdivisions):
                try:
                    shaped.prepare(level)
                    template.rest_shape(level)  # what a fold is measured against
                except BaseException as e:  # noqa: BLE001 - raised again in this thread
                    failed.append(e)

            def ready():
                helper.join()
                if failed:
                    raise failed[0]
            helper = threading.Thread(target=prepare)
            helper.start()
            try:
                dense = nicp_fit(shaped, vertices, surface, targets, options.subdivisions,
                                 options.dense_options(), excluded, clock, progress,
                                 before_refine=ready, fold_reference=template)
            finally:
                helper.join()
            if failed:
                raise failed[0]
        else:
            report(progress, "loop subdivision", 0.4)
            loop = clock("subdivide_setup", template.subdivision, options.subdivisions)
            refined = clock("subdivide", loop.refine, vertices)
            report(progress, "cylindrical projection", 0.6)
            dense = thesis_projection(template, refined, options.subdivisions, surface,
                                      options.dense_options(), clock)
        vertices, faces, level = dense.vertices, dense.faces, dense.level
        stages.append("dense")
    else:
        report(progress, "loop subdivision", 0.4)
        loop = clock("subdivide_setup", template.subdivision, options.subdivisions)
        vertices = clock("subdivide", loop.refine, vertices)
        faces, level = np.asarray(loop.refined_faces), options.subdivisions
    stages.append("subdivide")

    report(progress, "done", 1.0)
    return FitResult(np.asarray(vertices), np.asarray(faces), template, level, method, reg, check,
                     sp, scan_landmarks, stages, timings, dense, surface, model_fit)
