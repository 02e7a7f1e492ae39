"""What a fit will do, decided once before it starts: the method's stages and the settings of
each, for one template, one level and whether a neutral is given.

The settings of the native stages are the core's own option structs (core.NonrigidIcpOptions,
core.ShapeModelFitOptions, core.RejectionOptions), whose defaults live in the C++ headers and
nowhere else. A method states only where it departs from them. The plan is written into the fit
report, so that a report says what was run as well as what came out.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from . import validate
from ._native import core
from .errors import InputError
from .morphable import DetailField
from .skin_tracking import TrackingSettings

#: The stages of a fit, in the order they may run. A plan lists the ones its method runs.
STAGES = ("register", "check_landmarks", "sparse", "dense", "track", "refine", "snap", "repair")
#: What `--until` may stop after. The result is always refined to the requested level.
UNTIL = ("register", "sparse", "dense")


@dataclass(frozen=True)
class Method:
    """The settings that make up a fitting method."""

    name: str
    description: str
    robust_registration: bool
    #: the leave-one-out check that names mis-picked landmarks
    check_landmarks: bool
    #: "rbf": an RBF warp of the generic head; "model": the template's morphable model fitted to
    #: landmarks and surface, whose shape the dense stage then keeps
    sparse: str
    kernel: str = "biharmonic"
    length_scale: float = 1.0
    regularization: float = 0.0
    affine: bool = False
    #: "nicp": non-rigid ICP at level 0, refined, snapped and repaired; "cylindrical": the
    #: thesis's projection of the refined head
    dense: str = "nicp"
    #: The ICP's departures from core.NonrigidIcpOptions' defaults, from the generic head (or
    #: the model's shape) and from a person's fitted neutral.
    icp: dict = field(default_factory=dict)
    icp_from_neutral: dict = field(default_factory=dict)
    #: thesis: how far along the cylinder's ray a hit may be (template mm)
    cylinder_max_distance: float = 20.0
    #: sparse == "model", from the generic head: the ICP's departures for a person the model
    #: found outside its span (see morphable.fit_model_in_span), and the landmarks' residual
    #: correction (sparse.residual_correction): the picks' noise it assumes (mm per coordinate)
    #: and how far one residual reaches (mm, the Gaussian kernel's length).
    icp_off_span: dict = field(default_factory=dict)
    #: and how much of the model's shape that ICP keeps as its rest shape, the shape its
    #: stiffness holds to: 0 the generic head's, 1 the model's. Off the span the model's shape
    #: is a start and only in part a prior: how much of its layout of the skin is this person's
    #: the fit cannot know beforehand. Given more than one share, it chooses among them for each
    #: person by the landmarks, held out in `off_span_share_folds` folds (fit.choose_rest_share).
    off_span_model_shares: tuple = (1.0,)
    off_span_share_folds: int = 2
    #: sparse == "model", from the generic head: the smooth shape beyond the model's people
    #: that the model's rounds off the span may take, along the normals (None: none)
    off_span_detail: DetailField | None = None
    #: sparse == "model", from a neutral: the ICP's departures where the model's expressions
    #: leave the moving landmarks further off than their noise (an expression the model cannot
    #: make): then the landmarks pull as in nicp, and the stiffness stays the model's, which
    #: keeps the still parts still (a free schedule let them drift: docs/fidelity.md).
    icp_off_span_from_neutral: dict = field(default_factory=dict)
    landmark_noise_mm: float = 1.0
    residual_length_mm: float = 40.0
    #: dense == "nicp", from a neutral whose scan has colour, as the expression's has: the skin
    #: followed by its colour (skin_tracking.py), then the ICP again with the tracks as soft
    #: constraints: its departures from icp_from_neutral, and each track's weight relative to
    #: a landmark of weight one.
    icp_tracked: dict = field(default_factory=lambda: {"stiffness": [3.0, 1.0]})
    track_weight: float = 3.0

    def __post_init__(self):
        shares = self.off_span_model_shares
        if not shares or not all(0.0 <= float(x) <= 1.0 for x in shares):
            raise ValueError(
                f"method {self.name}: off_span_model_shares must be one or more shares in "
                f"[0, 1], not {shares!r}"
            )
        folds = self.off_span_share_folds
        if len(shares) > 1 and not (isinstance(folds, int) and folds >= 2):
            raise ValueError(
                f"method {self.name}: choosing among shares needs off_span_share_folds of at "
                f"least 2, not {folds!r}"
            )

    @property
    def warp(self) -> dict:
        """The RBF warp's settings (sparse == "rbf"), as sparse_fit takes them."""
        return {
            "kernel": self.kernel,
            "length_scale": self.length_scale,
            "regularization": self.regularization,
            "affine": self.affine,
        }


METHODS = {
    "thesis": Method(
        "thesis",
        "The thesis as written: plain Procrustes, an RBF warp with the "
        "sqrt(log10(r^2+1)) kernel on millimetres and an affine part, Loop subdivision, "
        "cylindrical projection, border smoothing (two averaging passes) and one Laplacian "
        "smoothing (factor 0.5).",
        robust_registration=False,
        check_landmarks=False,
        sparse="rbf",
        kernel="thesis",
        affine=True,
        dense="cylindrical",
    ),
    "nicp": Method(
        "nicp",
        "Robust registration that names mis-picked landmarks, a biharmonic RBF warp "
        "without linear extrapolation, non-rigid ICP with a stiffness schedule and rejection of "
        "bad matches, Loop subdivision, a snap along the scan's normals with smooth fill of "
        "holes, and fold removal.",
        robust_registration=True,
        check_landmarks=True,
        sparse="rbf",
        # From the person's own neutral the shape is already close: the ICP runs longer, down
        # to a looser stiffness, and the landmarks that moved hold harder (docs/architecture.md).
        icp_from_neutral={
            "stiffness": [100.0, 30.0, 10.0, 3.0, 1.0, 0.3],
            "iterations_per_stage": 12,
            "landmark_weight": 3.0,
        },
    ),
    "model": Method(
        "model",
        "As nicp, but the template's morphable model (identity modes and expression "
        "shapes) is fitted to the landmarks and the scan's surface first, in place of the RBF "
        "warp, and the non-rigid ICP keeps that shape rather than the generic head's: the model "
        "knows where skin slides in a smile, which the surface cannot show. Fitting an "
        "expression from the person's fitted neutral, only the model's expressions are fitted, "
        "on the neutral's shape.",
        robust_registration=True,
        check_landmarks=True,
        sparse="model",
        # The model's shape is close in shape and in correspondence: the ICP starts less stiff,
        # and the landmarks, whose picking error the model already averaged out, barely pull.
        icp={"stiffness": [10.0, 3.0, 1.0], "landmark_weight": 0.1},
        icp_from_neutral={"stiffness": [10.0, 3.0, 1.0], "landmark_weight": 0.1},
        # Outside the span the model's shape is only a start: the ICP runs the full schedule,
        # its stiffness holds mostly to the generic head's shape, and the landmarks, now the
        # best witness of where the skin lies, pull harder than in nicp (chosen on held-out
        # picks of the real scan and on people of another family: docs/fidelity.md).
        icp_off_span={"stiffness": [100.0, 30.0, 10.0, 3.0, 1.0], "landmark_weight": 3.0},
        # Chosen per person by held-out picks: a person whose skin the model lays out as its own
        # people's keeps three quarters of its shape; one whose picks its layout misses (people
        # of another family, the real scan) a quarter (docs/fidelity.md).
        off_span_model_shares=(0.25, 0.75),
        off_span_share_folds=2,
        # What the held-back identity no longer explains goes along the normals, which slides
        # no skin (chosen on the people off the span, checked on the people of another family
        # and the real scan: docs/fidelity.md).
        off_span_detail=DetailField(length_mm=30.0, centres=80, prior=3.0),
        icp_off_span_from_neutral={"landmark_weight": 1.0},
    ),
}
DEFAULT_METHOD = "model"
#: Below this many landmarks the consistency check is skipped: leave-one-out needs neighbours to
#: predict each landmark from.
MIN_LANDMARKS_TO_CHECK = 20


@dataclass
class FitPlan:
    """The stages of one fit and their settings, resolved from the options, the template and
    whether a neutral is given (see resolve_plan)."""

    method: Method
    level: int
    from_neutral: bool
    stages: tuple
    #: registration: landmark names (None: all used), robust, allow_reflection
    registration: dict
    #: the morphable-model fit's settings (sparse == "model")
    model: object = None
    #: the ICP's settings (dense == "nicp"), and for a person outside the model's span
    #: (sparse == "model" from the generic head; None otherwise)
    icp: object = None
    icp_off_span: object = None
    #: what the snap and the match counts refuse (the ICP's own rejection)
    rejection: object = None
    #: from a neutral: landmark motions below the first length are dropped, above the second
    #: kept whole (template mm)
    landmark_motion_ramp: tuple | None = None
    #: the skin followed by colour (stage "track"): how, and the ICP after it
    tracking: object = None
    icp_tracked: object = None
    #: the same after an off-span ICP: its departures applied to that ICP's settings
    icp_tracked_off_span: object = None

    def runs(self, stage: str) -> bool:
        return stage in self.stages

    @property
    def corrects_residuals(self) -> bool:
        """Whether the model's fit is followed by the landmarks' residual correction (from the
        generic head only: from a neutral, the landmarks' motion is as small as their noise)."""
        return self.method.sparse == "model" and not self.from_neutral

    def as_dict(self) -> dict:
        m = self.method
        doc = {
            "method": m.name,
            "level": self.level,
            "from_neutral": self.from_neutral,
            "stages": list(self.stages),
            "registration": dict(self.registration),
        }
        if self.runs("sparse"):
            doc["sparse"] = (
                {"kind": "model", **self.model.as_dict()}
                if m.sparse == "model"
                else {"kind": "rbf", **m.warp}
            )
            if self.corrects_residuals:
                doc["sparse"]["residual_correction"] = {
                    "noise_mm": m.landmark_noise_mm,
                    "length_mm": m.residual_length_mm,
                }
                if m.off_span_detail is not None:
                    doc["sparse"]["off_span_detail"] = m.off_span_detail.as_dict()
        if self.runs("dense"):
            doc["dense"] = (
                {"kind": "nicp", **_plain_options(self.icp)}
                | (
                    {
                        "off_span": _plain_options(self.icp_off_span)
                        | (
                            {}
                            if self.from_neutral
                            else {
                                "model_shares_of_rest_shape": list(m.off_span_model_shares),
                                "share_folds": m.off_span_share_folds,
                            }
                        )
                    }
                    if self.icp_off_span is not None
                    else {}
                )
                if m.dense == "nicp"
                else {"kind": "cylindrical", "cylinder_max_distance_mm": m.cylinder_max_distance}
            )
        if self.from_neutral:
            doc["landmark_motion_ramp_mm"] = list(self.landmark_motion_ramp)
        if self.runs("track"):
            doc["track"] = {
                **self.tracking.as_dict(),
                "track_weight": self.method.track_weight,
                "icp": _plain_options(self.icp_tracked),
            }
            if self.icp_tracked_off_span is not None:
                doc["track"]["off_span_icp"] = _plain_options(self.icp_tracked_off_span)
        if self.runs("snap"):
            doc["snap"] = {"rejection": self.rejection.as_dict()}
        return doc


def _departing(options, changes: dict):
    """A copy of ICP `options` with the settings in `changes` replaced."""
    return core.NonrigidIcpOptions(
        **{**{k: getattr(options, k) for k in options.fields}, **changes}
    )


def _plain_options(options) -> dict:
    """An options object's fields for a report, per-vertex arrays summarised by their size."""
    out = {}
    for k, v in options.as_dict().items():
        if hasattr(v, "shape") and getattr(v, "ndim", 0) >= 1:
            v = f"{len(v)} per-vertex values" if len(v) else "none"
        out[k] = v
    return out


def method_for(template, method: str | None) -> Method:
    """The method named, or the best the template allows: DEFAULT_METHOD with a morphable
    model, else "nicp"."""
    if method is None:
        method = DEFAULT_METHOD if template.model_path else "nicp"
    validate.choice("method", method, METHODS)
    return METHODS[method]


def resolve_plan(
    template,
    *,
    method: str | None = None,
    level: int = 0,
    until: str = UNTIL[-1],
    from_neutral: bool = False,
    num_landmarks: int = 0,
    registration_landmarks=None,
    allow_reflection: bool = False,
    kernel=None,
    length_scale=None,
    regularization=None,
    icp=None,
    model=None,
    snap: bool = True,
    landmark_motion_ramp=None,
    colour: bool = False,
    tracking=None,
) -> FitPlan:
    """The plan of a fit. `icp` and `model` replace the method's own settings (a
    core.NonrigidIcpOptions, a core.ShapeModelFitOptions); `kernel`, `length_scale` and
    `regularization` its warp's. From a neutral, `landmark_motion_ramp` (see
    FitOptions) says which landmark motions are picking noise. `colour`: the expression scan
    and the neutral's scan both have colour, so an nicp-kind fit from the neutral follows the
    skin by it (stage "track", with `tracking`, a skin_tracking.TrackingSettings, or its
    defaults)."""
    m = method_for(template, method)
    changes = {
        k: v
        for k, v in (
            ("kernel", kernel),
            ("length_scale", length_scale),
            ("regularization", regularization),
        )
        if v is not None
    }
    m = replace(m, **changes)
    level = validate.integer("subdivisions", level, low=0, high=3)
    validate.choice("until", until, UNTIL)
    last = UNTIL.index(until)
    stages = ["register"]
    stages.append("check_landmarks")
    if last >= UNTIL.index("sparse"):
        stages.append("sparse")
    if last >= UNTIL.index("dense"):
        if m.dense == "nicp":
            track = ["track"] if from_neutral and colour else []
            stages += ["dense"] + track + ["refine"] + (["snap"] if snap else []) + ["repair"]
        else:
            stages += ["refine", "dense"]
    else:
        stages.append("refine")
    if m.sparse == "model" and "sparse" in stages and template.model_path is None:
        raise InputError(
            f"template {template.name} has no morphable model: fit it with the "
            "nicp method (--method nicp), which needs none"
        )
    plan = FitPlan(
        m,
        level,
        bool(from_neutral),
        tuple(stages),
        {
            "landmarks": None if registration_landmarks is None else list(registration_landmarks),
            "robust": m.robust_registration,
            "allow_reflection": bool(allow_reflection),
            "check_landmarks": m.check_landmarks and num_landmarks >= MIN_LANDMARKS_TO_CHECK,
        },
    )
    if from_neutral:
        if landmark_motion_ramp is None:
            raise InputError("a fit from a neutral needs its landmark_motion_ramp")
        plan.landmark_motion_ramp = tuple(landmark_motion_ramp)
    if m.sparse == "model":
        plan.model = (
            validate.instance("model", model, core.ShapeModelFitOptions)
            if model is not None
            else core.ShapeModelFitOptions()
        )
    if m.dense == "nicp":
        plan.icp = (
            validate.instance("icp", icp, core.NonrigidIcpOptions)
            if icp is not None
            else core.NonrigidIcpOptions(**(m.icp_from_neutral if from_neutral else m.icp))
        )
        plan.rejection = plan.icp.rejection
        if "track" in stages:
            plan.tracking = tracking if tracking is not None else TrackingSettings()
            plan.icp_tracked = _departing(plan.icp, m.icp_tracked)
        off = m.icp_off_span_from_neutral if from_neutral else m.icp_off_span
        if m.sparse == "model" and off:
            # An override of the ICP is the user's, in or out of the span.
            base = m.icp_from_neutral if from_neutral else m.icp
            plan.icp_off_span = (
                plan.icp if icp is not None else core.NonrigidIcpOptions(**{**base, **off})
            )
            if "track" in stages:
                plan.icp_tracked_off_span = _departing(plan.icp_off_span, m.icp_tracked)
    return plan
