"""The fitting pipeline: a generic head fitted to one scan, so that every head shares one mesh.

A fit is a plan (plan.py: the method's stages and their settings, resolved once) carried out
stage by stage on a small state (FitState): register, check the landmarks, sparse (the RBF warp
or the morphable model), dense (the non-rigid ICP or the thesis's projection), refine (Loop
subdivision), snap, repair (folds), as thesis 3.1 and beyond. Each stage is a function here of
(state, plan, context); the work itself lives in the stage's own module. The context times the
stages and reports progress. The result keeps every intermediate for the report.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field, replace

import numpy as np

from . import validate
from ._native import core
from .dense import (
    DenseResult,
    ScanSurface,
    icp_fit,
    matches_on_scan,
    snap_onto_scan,
    thesis_projection,
)
from .errors import InputError
from .expression import head_level
from .landmarks import UNITS_TO_MM, Landmarks, held_out_folds
from .mesh_io import Mesh
from .morphable import ModelFit, fit_model, fit_model_in_span, refit_model
from .plan import DEFAULT_METHOD, METHODS, UNTIL, FitPlan, Method, resolve_plan
from .progress import ProgressCallback, report
from .registration import Registration, register
from .repair import repair_after_snap, repair_folds
from .skin_tracking import ColouredSurface, SkinTracks, TrackingSettings, track_skin
from .sparse import (
    LandmarkCheck,
    ResidualCorrection,
    SparseFit,
    find_inconsistent_landmarks,
    residual_correction,
    sparse_fit,
)
from .template import Template, as_template

__all__ = ["DEFAULT_METHOD", "METHODS", "UNTIL", "FitOptions", "FitResult", "Method", "fit"]


@dataclass
class FitOptions:
    """What the user chooses for a fit. Everything else is the method's (see plan.py)."""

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
    until: str = UNTIL[-1]
    #: Overrides of the method's native settings: a core.NonrigidIcpOptions for the ICP, a
    #: core.ShapeModelFitOptions for the morphable model; None keeps the method's own.
    icp: object = None
    model: object = None
    #: Snap the refined head onto the scan after the ICP (nicp and model).
    snap: bool = True
    #: The person's own fitted neutral (template vertices, any frame and units): fit an
    #: expression scan from it instead of from the generic head, so that what does not move
    #: keeps its place and only the motion is solved for.
    neutral: np.ndarray | None = None
    #: When fitting from the neutral: landmark motions (expression pick minus the neutral's
    #: landmark, template mm) shorter than the first value are taken as picking noise and
    #: dropped, those longer than the second kept whole, and those between scaled linearly, so
    #: that still landmarks hold still and moving ones pull.
    landmark_motion_ramp: tuple = (1.5, 3.0)
    #: The neutral's own scan, in the frame of `neutral`: where it and the expression scan both
    #: have colour, the fit from the neutral follows the skin by it (stage "track").
    neutral_scan: Mesh | None = None
    #: How the skin is followed (a skin_tracking.TrackingSettings); None: its defaults.
    tracking: TrackingSettings | None = None

    def validated(self) -> FitOptions:
        if self.method is not None:
            validate.choice("method", self.method, METHODS)
        validate.integer("subdivisions", self.subdivisions, low=0, high=3)
        validate.choice("until", self.until, UNTIL)
        ramp = [
            validate.scalar("landmark_motion_ramp", x, nonnegative=True)
            for x in self.landmark_motion_ramp
        ]
        if len(ramp) != 2 or ramp[1] < ramp[0]:
            raise InputError(
                f"`landmark_motion_ramp` should be (start, end) with start <= end, "
                f"got {self.landmark_motion_ramp!r}"
            )
        self.landmark_motion_ramp = tuple(ramp)
        if self.neutral_scan is not None:
            validate.instance("neutral_scan", self.neutral_scan, Mesh)
            if self.neutral is None:
                raise InputError(
                    "a neutral scan is given without the neutral fitted to it (neutral): "
                    "give both, or neither"
                )
            if self.neutral_scan.num_faces == 0:
                raise InputError("the neutral scan has no triangles: its colour needs a surface")
        if self.tracking is not None:
            validate.instance("tracking", self.tracking, TrackingSettings).validated()
        return self

    def plan(self, template: Template, num_landmarks: int = 0, scan: Mesh | None = None) -> FitPlan:
        """The fit these options make on `template` with `num_landmarks` landmarks, of `scan`
        (whether it has colour decides, with the neutral's scan, whether the skin is tracked)."""
        colour = (
            self.neutral is not None
            and self.neutral_scan is not None
            and self.neutral_scan.colours is not None
            and scan is not None
            and scan.colours is not None
        )
        return resolve_plan(
            template,
            method=self.method,
            level=self.subdivisions,
            until=self.until,
            from_neutral=self.neutral is not None,
            num_landmarks=num_landmarks,
            registration_landmarks=self.registration_landmarks,
            allow_reflection=self.allow_reflection,
            kernel=self.kernel,
            length_scale=self.length_scale,
            regularization=self.regularization,
            icp=self.icp,
            model=self.model,
            snap=self.snap,
            landmark_motion_ramp=self.landmark_motion_ramp,
            colour=colour,
            tracking=self.tracking,
        )


@dataclass
class FitResult:
    vertices: np.ndarray  #: (R,3) the fitted head, template space (mm)
    faces: np.ndarray  #: (RF,3) its triangles
    template: Template
    level: int  #: subdivision level of `vertices`
    plan: FitPlan
    registration: Registration
    landmark_check: LandmarkCheck | None
    sparse: SparseFit | None
    scan_landmarks: Landmarks
    stages: list[str]
    timings_ms: dict[str, float] = field(default_factory=dict)
    dense: DenseResult | None = None
    scan_surface: ScanSurface | None = None  #: the scan in template space, when dense ran
    model_fit: ModelFit | None = None  #: the morphable model's fit (method "model")
    #: the landmarks' residual after the model, spread over the head (method "model")
    correction: ResidualCorrection | None = None
    #: the person was found outside the model's span (see off_span)
    off_span: bool = False
    #: the skin followed by its colour from the neutral (stage "track")
    tracks: SkinTracks | None = None
    #: from a neutral (method "model"): what the model's expressions leave of the moving
    #: landmarks, which decides off_span there
    expression_residual: ExpressionResidual | None = None
    #: off the span (method "model", from the generic head): the share of the model's shape the
    #: ICP held to, and how it was chosen
    rest_share: RestShareChoice | None = None

    @property
    def method(self) -> Method:
        return self.plan.method

    def vertices_in(self, frame: str) -> np.ndarray:
        """The fitted vertices in the "template" frame (mm) or the "scan" frame (scan units)."""
        validate.choice("frame", frame, ("template", "scan"))
        return self.vertices if frame == "template" else self.registration.to_scan(self.vertices)

    def mesh(self, frame: str = "template", uv: bool = True) -> Mesh:
        """The fitted head as a Mesh, recording its template, level and frame (kept in the files
        Mimic writes, so that expressions can check what they are given), with the template's
        UV layout unless `uv` is False (an OBJ keeps it, a PLY does not, and at level 2 the
        layout takes longer to refine than the file to write)."""
        rotation, mm = self.pose_in(frame)
        return Mesh(
            self.vertices_in(frame),
            self.faces,
            {
                "template": self.template.name,
                "level": self.level,
                "frame": frame,
                "template_rotation": ",".join(f"{x:.12g}" for x in rotation.ravel()),
                "mm_per_unit": f"{mm:.12g}",
            },
            corner_uv=self.template.at(self.level).corner_uv if uv else None,
        )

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
        warped = (
            self.sparse.vertices
            if self.sparse is not None
            else self.model_fit.vertices
            if self.model_fit is not None
            else None
        )
        used = set(self.registration.names)
        excluded = set(self.landmark_check.inconsistent) if self.landmark_check else set()
        for k, name in enumerate(names):
            row = {
                "name": name,
                "registration_mm": float(after_reg[k]),
                "used_for_registration": name in used,
                "outlier": name in excluded,
            }
            if name in used:
                row["registration_weight"] = float(
                    self.registration.weights[self.registration.names.index(name)]
                )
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
    return template.with_shape(np.asarray(neutral_to_template(template, n).apply(n)))


def neutral_to_template(template: Template, neutral: np.ndarray):
    """The similarity that best maps a fitted neutral's face (the template's vertices) onto the
    generic face: what person_template moves it by, and the neutral's scan with it."""
    face = template.regions.get("face", np.ones(template.num_vertices, bool))
    return core.align_on_region(neutral[: template.num_vertices], template.vertices, face, True)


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


def refine_on_rigid_region(
    reg: Registration,
    scan: Mesh,
    template: Template,
    regions=("rigid_forehead", "rigid_nose_bridge"),
    iterations: int = 6,
) -> Registration:
    """Registration refined by rigid ICP of the template's rigid regions (forehead, nose bridge,
    ears) onto the scan: for an expression scan fitted from the person's neutral, the parts that
    do not move set the pose, not the landmarks of a moving mouth."""
    present = [r for r in regions if r in template.regions]
    if not present or scan.num_faces == 0:
        return reg
    mask = np.any([template.regions[r] for r in present], axis=0) & template.at(0).fitted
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
        r = core.procrustes(
            np.asarray(hits.points)[ok] * transform.scale, points[ok], allow_scale=False
        )
        transform = core.SimilarityTransform(
            transform.scale, np.asarray(r.transform.rotation), np.asarray(r.transform.translation)
        )
    return replace(reg, transform=transform)


#: The landmarks' median distance to the scan (template mm) above which they are taken to be in
#: another frame or unit than the scan. Picks lie on the surface, within a scan's spacing.
LANDMARKS_OFF_SCAN_MM = 10.0


def check_landmarks_on_scan(
    scan: Mesh, landmarks: Landmarks, reg: Registration, surface: ScanSurface | None = None
) -> None:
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
            "unit than the scan; save both in one"
        )
    raise InputError(
        f"the landmarks lie {where} mm (median) from the scan's surface, so they "
        "are not in the scan's frame: another frame, or another scan's landmarks"
    )


class FitContext:
    """What every stage shares beside the state: the clock, which adds each timed call to
    `timings` under its name, and the progress callback."""

    def __init__(self, progress: ProgressCallback = None):
        self.timings: dict[str, float] = {}
        self.progress = progress

    def clock(self, name, fn, *args, **kwargs):
        t0 = time.perf_counter()
        out = fn(*args, **kwargs)
        self.timings[name] = self.timings.get(name, 0.0) + (time.perf_counter() - t0) * 1e3
        return out

    def report(self, stage: str, fraction: float) -> None:
        report(self.progress, stage, fraction)


@dataclass
class FitState:
    """What the stages read and write: the inputs, then each stage's result."""

    scan: Mesh
    scan_landmarks: Landmarks
    generic: Template  #: the template as given
    template: Template  #: it, or the person's neutral when fitting from one
    model: object = None  #: the morphable model (sparse == "model")
    registration: Registration | None = None
    check: LandmarkCheck | None = None
    targets: Landmarks | None = None  #: the landmarks in template space, as the fit uses them
    surface: ScanSurface | None = None
    shaped: Template | None = None  #: the template in the shape the ICP keeps
    vertices: np.ndarray | None = None  #: the head as it stands
    sparse: SparseFit | None = None
    model_fit: ModelFit | None = None
    correction: ResidualCorrection | None = None
    expression_residual: ExpressionResidual | None = None
    rest_share: RestShareChoice | None = None
    #: the person's fitted neutral as given and its scan (stage "track")
    neutral: np.ndarray | None = None
    neutral_scan: Mesh | None = None
    tracks: SkinTracks | None = None
    orientation: float = 1.0
    icp_iterations: list = field(default_factory=list)
    unsnapped: np.ndarray | None = None
    matched: np.ndarray | None = None
    rejected: dict | None = None
    dense: DenseResult | None = None
    #: the refined template's stencils, built by a helper thread while the ICP runs
    helper: threading.Thread | None = None
    helper_failed: list = field(default_factory=list)

    @property
    def excluded(self) -> tuple:
        return tuple(self.check.inconsistent) if self.check else ()


def _register(state: FitState, plan: FitPlan, ctx: FitContext, names) -> Registration:
    r = plan.registration
    return ctx.clock(
        "register",
        register,
        state.scan_landmarks,
        state.template,
        names=names,
        robust=r["robust"],
        allow_reflection=r["allow_reflection"],
    )


def stage_register(state: FitState, plan: FitPlan, ctx: FitContext) -> None:
    """Registration (Procrustes) of the scan's landmarks onto the template's."""
    ctx.report("registration", 0.0)
    state.registration = _register(state, plan, ctx, plan.registration["landmarks"])


def stage_check_landmarks(state: FitState, plan: FitPlan, ctx: FitContext) -> None:
    """The landmarks judged: a mis-picked one is named and left out of the registration and the
    fit (when the method checks and there are enough to check); then they must lie on the scan.
    The scan's search structure is built here when a later stage needs the surface."""
    r = plan.registration
    reg = state.registration
    if r["check_landmarks"]:
        state.check = ctx.clock(
            "check_landmarks",
            find_inconsistent_landmarks,
            state.template,
            state.scan_landmarks.transformed(reg.matrix, "mm"),
        )
        if state.check.inconsistent:
            keep = [n for n in reg.names if n not in state.check.inconsistent]
            reg = _register(state, plan, ctx, keep)
    if plan.from_neutral:
        reg = ctx.clock(
            "register_rigid_regions", refine_on_rigid_region, reg, state.scan, state.template
        )
    state.registration = reg
    targets = state.scan_landmarks.transformed(reg.matrix, "mm")
    if plan.from_neutral:
        targets = shrink_landmark_motion(state.template, targets, plan.landmark_motion_ramp)
    state.targets = targets
    if state.model is not None or plan.runs("dense"):
        ctx.report("scan search structure", 0.2)
        state.surface = ctx.clock(
            "scan_bvh", ScanSurface, reg.to_template(state.scan.vertices), state.scan.faces
        )
    check_landmarks_on_scan(state.scan, state.scan_landmarks, reg, state.surface)


def stage_sparse(state: FitState, plan: FitPlan, ctx: FitContext) -> None:
    """Sparse adaptation: the RBF warp of the generic head onto the landmarks, or the morphable
    model fitted to landmarks and surface (its folds repaired before the ICP keeps its shape)."""
    t = state.template
    if plan.method.sparse == "model":
        ctx.report("morphable model", 0.25)
        # From a neutral, the person is known: only the model's expressions are fitted, on the
        # neutral's shape (the model's offsets add to any identity). The model's own scale
        # undoes the registration's, which sized the person to the template (or, from a
        # neutral, took the landmarks' scale, which moves with the expression).
        reg = state.registration
        if plan.from_neutral:
            mf = ctx.clock(
                "model",
                fit_model,
                state.model,
                t,
                state.surface,
                state.targets,
                plan.model,
                state.excluded,
                expressions_only=True,
                expression_scale=reg.size_ratio,
            )
        else:
            mf = ctx.clock(
                "model",
                fit_model_in_span,
                state.model,
                t,
                state.surface,
                state.targets,
                plan.model,
                state.excluded,
                plan.method.off_span_detail,
            )
        repaired = repair_folds(mf.vertices, t.at(0))
        state.model_fit = replace(mf, vertices=repaired.vertices, folds_removed=repaired.removed)
        state.vertices = repaired.vertices
        if plan.from_neutral:
            state.expression_residual = expression_residual(
                t, state.vertices, state.targets, plan.method.landmark_noise_mm, state.excluded
            )
        if plan.corrects_residuals:
            state.correction, state.vertices = corrected_by_landmarks(
                t, plan, state.vertices, state.targets, state.excluded, ctx.clock
            )
        state.shaped = t.with_shape(state.vertices)
    else:
        ctx.report("rbf warp", 0.25)
        m = plan.method
        state.sparse = ctx.clock(
            "rbf", sparse_fit, t, state.targets, **m.warp, exclude=state.excluded
        )
        state.vertices = state.sparse.vertices


def corrected_by_landmarks(template, plan, vertices, targets, exclude, clock):
    """(correction, vertices): the landmarks' residual on the model's shape `vertices` spread
    over the head (sparse.residual_correction), and the shape corrected and unfolded, or as it
    was when the residual is within the picks' noise."""
    m = plan.method
    correction = clock(
        "residual_correction",
        residual_correction,
        template,
        vertices,
        targets,
        noise_mm=m.landmark_noise_mm,
        length_mm=m.residual_length_mm,
        exclude=exclude,
    )
    if correction.applied:
        vertices = clock(
            "unfold_correction", repair_folds, correction.vertices, template.at(0)
        ).vertices
    return correction, vertices


@dataclass
class RestShareChoice:
    """Off the span: how much of the model's shape the ICP's stiffness held to, chosen for this
    person by the landmarks it was not given (choose_rest_share)."""

    shares: tuple  #: the method's candidates
    folds: int
    #: for each share, the mean distance (template mm) from the held-out picks to the landmarks
    #: of the heads fitted without them; None when there were too few landmarks to hold out
    held_out_mm: tuple | None
    chosen: float

    def as_dict(self) -> dict:
        return {
            "shares": list(self.shares),
            "folds": self.folds,
            "held_out_mean_mm": None if self.held_out_mm is None else list(self.held_out_mm),
            "chosen": self.chosen,
        }


def choose_rest_share(state: FitState, plan: FitPlan, progress=None) -> RestShareChoice:
    """Off the span, the share of the model's shape that the ICP keeps as its rest shape, chosen
    among the method's candidates for this person. The model lays out the skin as its own
    people's: right for a person who resembles them, wrong for one of another family, and
    nothing on the surface says which. The landmarks do. They are split into folds (every
    folds-th name). Each fold in turn is left out of the model's last fit (at the identity
    prior and with the detail field the person's rounds ended with), of the landmarks'
    correction and of one ICP per candidate. The share whose heads land nearest the picks they
    were not given (mean distance) is kept. With too few landmarks to split, the first
    candidate is. `progress`, if given, is called with the fraction done after each ICP."""
    m, t = plan.method, state.template
    shares, folds = tuple(m.off_span_model_shares), m.off_span_share_folds
    split = held_out_folds([n for n in state.targets.names if n not in set(state.excluded)], folds)
    if split is None:
        return RestShareChoice(shares, folds, None, shares[0])
    settings = icp_options(state, plan)
    untimed = FitContext().clock
    errors: list[list[np.ndarray]] = [[] for _ in shares]
    done, total = 0, folds * len(shares)
    for held in split:
        exclude = tuple(state.excluded) + tuple(held)
        fold_fit = refit_model(
            state.model_fit, t, state.surface, state.targets, plan.model, exclude
        )
        shape = repair_folds(fold_fit.vertices, t.at(0)).vertices
        if plan.corrects_residuals:
            _, shape = corrected_by_landmarks(t, plan, shape, state.targets, exclude, untimed)
        want = state.targets.subset(held).positions
        for i, share in enumerate(shares):
            rest = _toward(t, shape, share)
            icp = icp_fit(rest, shape, state.surface, state.targets, settings, exclude)
            errors[i].append(
                np.linalg.norm(t.landmark_positions(held, icp.vertices) - want, axis=1)
            )
            done += 1
            if progress is not None:
                progress(done / total)
    means = tuple(float(np.mean(np.concatenate(e))) for e in errors)
    return RestShareChoice(shares, folds, means, shares[int(np.argmin(means))])


def _rest_shape(state: FitState, plan: FitPlan, ctx: FitContext) -> Template:
    """The shape the ICP's stiffness holds to: the model's (or the person's neutral, or the
    generic head's), and off the span one between the generic head's and the model's."""
    shares = plan.method.off_span_model_shares
    if state.shaped is None or plan.from_neutral or shares == (1.0,) or not off_span(state):
        return state.shaped or state.template
    share = shares[0]
    if len(shares) > 1:
        label = "choosing the rest shape by held-out landmarks"
        ctx.report(label, 0.3)
        state.rest_share = ctx.clock(
            "rest_share",
            choose_rest_share,
            state,
            plan,
            lambda done: ctx.report(label, 0.3 + 0.1 * done),
        )
        share = state.rest_share.chosen
    return _toward(state.template, state.vertices, share)


def _toward(template: Template, shape: np.ndarray, share: float) -> Template:
    """`template` in the shape `share` of the way from its own to `shape`."""
    return template.with_shape(template.vertices + share * (shape - template.vertices))


def stage_dense(state: FitState, plan: FitPlan, ctx: FitContext) -> None:
    """Dense adaptation onto the scan: the non-rigid ICP at level 0 (then refined, snapped and
    repaired by the stages after it), or the thesis's cylindrical projection of the refined
    head."""
    if plan.method.dense == "cylindrical":
        ctx.report("cylindrical projection", 0.6)
        state.dense = thesis_projection(
            state.template.at(plan.level),
            state.vertices,
            state.surface,
            plan.method.cylinder_max_distance,
            ctx.clock,
        )
        state.vertices = state.dense.vertices
        return
    # The refined template's stencils, topology and rest shape (what a fold is measured against)
    # do not depend on the scan: build them beside the ICP, which runs on level 0.
    refined = state.template.at(plan.level)

    def prepare():
        try:
            refined.prepare()
        except BaseException as e:  # noqa: BLE001 - raised again in the fit's thread
            state.helper_failed.append(e)

    state.helper = threading.Thread(target=prepare)
    state.helper.start()
    try:
        shaped = _rest_shape(state, plan, ctx)
        ctx.report("non-rigid ICP", 0.4)
        icp = icp_fit(
            shaped,
            state.vertices,
            state.surface,
            state.targets,
            icp_options(state, plan),
            state.excluded,
            ctx.clock,
        )
    except BaseException:
        state.helper.join()
        raise
    state.orientation, state.icp_iterations = icp.orientation, icp.iterations
    state.vertices = icp.vertices
    if plan.level > 0:
        # Refinement carries a fold of the coarse head (the ICP can fold a big smile's mouth
        # corner) into many small ones, more than the repair after the snap takes out: repair
        # it here, where it is one.
        state.vertices = ctx.clock(
            "unfold_coarse",
            repair_folds,
            state.vertices,
            state.template.at(0),
        ).vertices


@dataclass
class ExpressionResidual:
    """From a neutral: how far the model's expressions leave the landmarks that moved (their
    targets further than the motion ramp's start from the neutral's landmarks)."""

    moving: int  #: the landmarks that moved
    rms_mm: float  #: their residual's RMS (3-D)
    noise_mm: float  #: the picks' noise, per coordinate

    @property
    def beyond_noise(self) -> bool:
        """Whether the residual is more than picking noise can make it: the model cannot make
        this expression, and the ICP must follow the landmarks. Noise alone makes the sum of
        the squared residuals over noise^2 a chi-squared of 3n degrees of freedom (mean 3n,
        spread sqrt(6n)); beyond three spreads above its mean is more than noise."""
        n = self.moving
        if n < 4:
            return False
        return bool(n * self.rms_mm**2 / self.noise_mm**2 > 3 * n + 3 * np.sqrt(6 * n))

    def as_dict(self) -> dict:
        return {
            "moving_landmarks": self.moving,
            "rms_mm": self.rms_mm,
            "beyond_noise": self.beyond_noise,
        }


def expression_residual(template, vertices, targets, noise_mm, exclude=()) -> ExpressionResidual:
    """What the shape `vertices` (the model's expressions on the neutral `template`) leaves of
    the landmarks that moved: those whose target is not the neutral's own landmark."""
    names = [n for n in targets.names if n not in set(exclude)]
    if not names:
        return ExpressionResidual(0, 0.0, noise_mm)
    want = targets.subset(names).positions
    moved = np.linalg.norm(want - template.landmark_positions(names), axis=1) > 1e-9
    r = want[moved] - template.landmark_positions(names, vertices)[moved]
    rms = float(np.sqrt((r**2).sum(axis=1).mean())) if len(r) else 0.0
    return ExpressionResidual(int(moved.sum()), rms, noise_mm)


def off_span(state: FitState) -> bool:
    """Whether the person was found outside the morphable model's span: its identity had to be
    held back to the model's typical people, or the landmarks disagree with its shape by more
    than their noise."""
    mf, c, e = state.model_fit, state.correction, state.expression_residual
    if e is not None:
        return e.beyond_noise
    return (mf is not None and not mf.in_span) or (c is not None and c.applied)


def icp_options(state: FitState, plan: FitPlan):
    """The ICP's settings for this person: the plan's, or its off-span ones."""
    return plan.icp_off_span if plan.icp_off_span is not None and off_span(state) else plan.icp


def tracked_icp_options(state: FitState, plan: FitPlan):
    """The tracked ICP's settings: the departures of the plan's from the ICP it follows."""
    off = plan.icp_tracked_off_span is not None and off_span(state)
    return plan.icp_tracked_off_span if off else plan.icp_tracked


def stage_track(state: FitState, plan: FitPlan, ctx: FitContext) -> None:
    """The skin followed by its colour from the neutral's scan to this one (skin_tracking.py),
    and the ICP run again, the tracks pulling each followed vertex to where its skin went; in
    rounds, each following the skin from the fit the last one left."""
    ctx.report("following the skin by its colour", 0.55)
    t = state.template
    neutral_scan = state.neutral_scan
    to_template = neutral_to_template(state.generic, state.neutral)
    neutral = ColouredSurface(
        ctx.clock(
            "neutral_scan_bvh",
            ScanSurface,
            np.asarray(to_template.apply(neutral_scan.vertices)),
            neutral_scan.faces,
        ),
        neutral_scan.colours,
    )
    expression = ColouredSurface(state.surface, state.scan.colours)
    face = t.regions.get("face", np.ones(t.num_vertices, bool))
    options = tracked_icp_options(state, plan)
    # The stiffness holds to the shape the ICP before it kept (the model's expression on the
    # neutral), not to the neutral: where no track and no scan say where the skin went (a hole
    # at a mouth corner), the smile stays as the model made it rather than falling back.
    rest = state.shaped or t
    # Each round's ICP starts from the fit before any tracking: a round's tracks, found from a
    # closer fit, are better than the last round's, but an ICP started from the last round's
    # result inherits its mistakes (where a cheek lagged, it lagged further).
    start = state.vertices
    for _ in range(plan.tracking.rounds):
        state.tracks = ctx.clock(
            "track_skin",
            track_skin,
            neutral,
            t.vertices,
            expression,
            state.vertices,
            t.faces,
            t.at(0).fitted & face,
            plan.tracking,
        )
        icp = icp_fit(
            rest,
            start,
            state.surface,
            state.targets,
            options,
            state.excluded,
            ctx.clock,
            extra=state.tracks.constraints(plan.method.track_weight / options.landmark_weight),
        )
        state.icp_iterations = state.icp_iterations + icp.iterations
        state.vertices = icp.vertices
    if plan.level > 0:
        state.vertices = ctx.clock(
            "unfold_coarse",
            repair_folds,
            state.vertices,
            state.template.at(0),
        ).vertices


def wait_for_helper(state: FitState, ctx: FitContext) -> None:
    if state.helper is not None:
        ctx.clock("wait_for_template", state.helper.join)
        state.helper = None
        if state.helper_failed:
            raise state.helper_failed[0]


def stage_refine(state: FitState, plan: FitPlan, ctx: FitContext) -> None:
    """Loop subdivision to the plan's level, with the stencils kept on the template."""
    ctx.report("subdivision", 0.7 if plan.runs("dense") else 0.4)
    wait_for_helper(state, ctx)
    # (The stencils depend on the topology alone: a shaped copy shares them.)
    loop = ctx.clock("subdivide_setup", lambda: state.template.at(plan.level).subdivision)
    state.vertices = np.asarray(ctx.clock("subdivide", loop.refine, state.vertices))


def stage_snap(state: FitState, plan: FitPlan, ctx: FitContext) -> None:
    """The refined head's fitted region moved onto the scan along its normals."""
    ctx.report("snap onto the scan", 0.85)
    level = state.template.at(plan.level)
    state.unsnapped = state.vertices
    state.vertices, state.matched, state.rejected = snap_onto_scan(
        state.vertices, level, state.surface, state.orientation, plan.rejection, ctx.clock
    )


def stage_repair(state: FitState, plan: FitPlan, ctx: FitContext) -> None:
    """Folds against the template taken out, by the least change (repair_folds); the dense
    stage's result assembled. From a neutral the template is the person's neutral and the head
    is that face in motion."""
    level = state.template.at(plan.level)  # its rest shape is what a fold is measured against
    if state.unsnapped is not None:
        r = repair_after_snap(state.unsnapped, state.vertices, level, ctx.clock)
    else:
        state.matched, state.rejected = matches_on_scan(
            state.vertices, level, state.surface, state.orientation, plan.rejection
        )
        r = ctx.clock("unfold", repair_folds, state.vertices, level)
    state.vertices = r.vertices
    state.dense = DenseResult(
        r.vertices,
        level.faces,
        plan.level,
        state.matched,
        level.fitted,
        state.rejected,
        folds_removed=r.removed,
        folds_left=r.folded_after,
        unfolded_vertices=r.moved,
        orientation=state.orientation,
        iterations=state.icp_iterations,
    )


STAGE_FUNCTIONS = {
    "register": stage_register,
    "check_landmarks": stage_check_landmarks,
    "sparse": stage_sparse,
    "dense": stage_dense,
    "track": stage_track,
    "refine": stage_refine,
    "snap": stage_snap,
    "repair": stage_repair,
}


def fit(
    scan: Mesh,
    scan_landmarks: Landmarks,
    template: Template | None = None,
    options: FitOptions | None = None,
    progress: ProgressCallback = None,
) -> FitResult:
    """Fits `template` (the default ICT skin if None) to `scan` guided by `scan_landmarks`.

    The scan and its landmarks are in the scan's own frame and units; the result is in template
    space, with `FitResult.vertices_in("scan")` for the scan's frame.
    """
    generic = as_template(template)
    options = validate.instance(
        "options", FitOptions() if options is None else options, FitOptions
    ).validated()
    if not isinstance(scan, Mesh):
        raise InputError(f"`scan` should be a Mesh, got {type(scan).__name__}")
    if not isinstance(scan_landmarks, Landmarks):
        raise InputError(
            f"`scan_landmarks` should be Landmarks, got {type(scan_landmarks).__name__}"
        )
    if options.landmarks_used is not None:
        absent = [n for n in options.landmarks_used if n not in scan_landmarks.names]
        if absent:
            raise InputError(
                f"landmarks to use that the landmark file does not have: " f"{', '.join(absent)}"
            )
        scan_landmarks = scan_landmarks.subset(list(options.landmarks_used))
    unknown = [n for n in scan_landmarks.names if n not in generic.landmark_names]
    if unknown:
        raise InputError(
            f"landmarks not defined on template {generic.name}: {', '.join(unknown)}"
            " (choose the ones to use with landmarks_used / --landmarks-used)"
        )
    plan = options.plan(generic, len(scan_landmarks), scan)
    uses_surface = plan.runs("dense") or (plan.runs("sparse") and plan.method.sparse == "model")
    if scan.num_faces == 0 and uses_surface:
        raise InputError(
            "the scan has no triangles: dense fitting and the morphable model need "
            "a surface, not a point cloud (for a landmark-only fit use --method nicp "
            "--until sparse)"
        )
    template = generic if options.neutral is None else person_template(generic, options.neutral)
    ctx = FitContext(progress)
    state = FitState(
        scan,
        scan_landmarks,
        generic,
        template,
        vertices=template.vertices,
        neutral=None if options.neutral is None else validate.points("neutral", options.neutral),
        neutral_scan=options.neutral_scan,
    )
    if plan.runs("sparse") and plan.method.sparse == "model":
        # Read once per template and process, before anything else can fail late.
        state.model = ctx.clock("load_model", generic.morphable_model)
    try:
        for stage in plan.stages:
            STAGE_FUNCTIONS[stage](state, plan, ctx)
    finally:
        if state.helper is not None:
            state.helper.join()
    ctx.report("done", 1.0)
    faces = state.dense.faces if state.dense is not None else template.at(plan.level).faces
    return FitResult(
        np.asarray(state.vertices),
        np.asarray(faces),
        template,
        plan.level,
        plan,
        state.registration,
        state.check,
        state.sparse,
        scan_landmarks,
        list(plan.stages),
        ctx.timings,
        state.dense,
        state.surface,
        state.model_fit,
        state.correction,
        off_span(state),
        state.tracks,
        state.expression_residual,
        state.rest_share,
    )
