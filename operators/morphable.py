"""A morphable-model prior for the fit: the template's shape space (identity modes and expression
shapes, as offsets from the template) fitted to the scan before the non-rigid ICP.

A free-form fit only sees geometry: where a smile stretches the cheeks, nothing on the surface
says how far each piece of skin slid along it, and the ICP's stiffness keeps the generic head's
spacing instead. A model of how faces differ and move knows: its coefficients are few (157 for
ICT-FaceKit), so the landmarks and the surface fix them, and with them where every vertex goes.
The ICP then fits what the model cannot, regularised toward the model's shape, not the generic
head's.

The fit solves, by Gauss-Newton, for the coefficients c (identity free, with a Gaussian prior;
expressions in [0, 1]) and a small correction of the pose (a rotation about the head's centre,
a translation and a change of scale) that together minimise
    sum over accepted matches of (n_i . (x_i - q_i))^2                     point to plane
  + landmark_weight * sum over landmarks of |l_j - p_j|^2
  + identity_prior * |c_identity|^2 + expression_prior * |c_expression|^2
with matches re-found (closest point, rejected by distance, normal angle and scan boundary) at
every step. Each step is a small bound-constrained least-squares problem (K + 7 unknowns). The
core solves it (fit_shape_model, native/include/mimic/shape_model_fit.h); this module reads and
checks the model, sets the bounds and priors, and repairs folds in the result.

Off the span (fit_model_in_span), the model is given a field of smooth detail besides its own
modes (DetailField): the part along the generic head's normals of a smooth displacement, three
columns of the same solve for each of its bumps.
"""

from __future__ import annotations

import os
import weakref
from dataclasses import dataclass, field, replace
from functools import lru_cache
from pathlib import Path

import numpy as np

from . import validate
from ._native import core
from .errors import InputError
from .landmarks import Landmarks

MODEL_FORMAT = "mimic-morphable-model"
#: A model's neutral (stored to 0.01 mm) must match its template's vertices within this (mm).
NEUTRAL_TOLERANCE_MM = 0.02


@dataclass(frozen=True, eq=False)
class MorphableModel:
    """Offsets from a template's own vertices, one (N,3) shape per component, in mm per unit of
    coefficient."""

    name: str
    basis: np.ndarray  #: (N, 3, K) float32
    names: tuple  #: (K,) component names
    is_expression: np.ndarray  #: (K,) bool: an expression (else an identity mode)
    neutral: np.ndarray  #: (N, 3) the shape the offsets are from (mm, 0.01 steps)

    @property
    def num_components(self) -> int:
        return self.basis.shape[2]

    @property
    def num_vertices(self) -> int:
        return self.basis.shape[0]

    def shape(self, base: np.ndarray, coefficients: np.ndarray) -> np.ndarray:
        """base + sum_k c_k * component_k, (N,3)."""
        c = validate.vector("coefficients", coefficients, self.num_components)
        n = self.num_vertices
        return base + (self.basis.reshape(n * 3, -1) @ c.astype(np.float32)).reshape(n, 3)


def load_model(
    path: str | os.PathLike, template_vertices: np.ndarray, template_name: str = "given"
) -> MorphableModel:
    """Reads a model file (see blend_files/build_model.py) and checks that it was built for these
    template vertices: as many, and its neutral their shape (a model of another head, or a
    template re-shaped after the model was made, is refused)."""
    model = _read_model(str(Path(path).resolve()))
    v = validate.points("template vertices", template_vertices)
    if len(v) != model.num_vertices:
        raise InputError(
            f"morphable model {model.name!r} has {model.num_vertices} vertices, the "
            f"template {len(v)}"
        )
    off = float(np.abs(model.neutral - v).max())
    if off > NEUTRAL_TOLERANCE_MM:
        raise InputError(
            f"morphable model {model.name!r} was built for another shape than "
            f"template {template_name} (vertices differ by up to {off:.3g} mm)"
        )
    return model


@lru_cache(maxsize=4)
def _read_model(path: str) -> MorphableModel:
    p = Path(path)
    try:
        with np.load(p) as f:
            if str(f["format"]) != MODEL_FORMAT:
                raise InputError(f"not a Mimic morphable model (format {str(f['format'])!r})")
            q = float(f["quantum_mm"])
            offsets, names, kinds = f["offsets"], [str(s) for s in f["names"]], f["kinds"]
            name, neutral = str(f["name"]), f["neutral"] * q
    except (OSError, KeyError, ValueError) as e:
        raise InputError(f"{p}: cannot read the morphable model ({e})") from None
    if offsets.ndim != 3 or offsets.shape[1] != 3:
        raise InputError(f"{p}: offsets should be (vertices, 3, components), got {offsets.shape}")
    if not len(names) == len(kinds) == offsets.shape[2]:
        raise InputError(
            f"{p}: {len(names)} names and {len(kinds)} kinds for " f"{offsets.shape[2]} components"
        )
    unknown = set(str(k) for k in kinds) - {"identity", "expression"}
    if unknown:
        raise InputError(f"{p}: unknown component kinds {sorted(unknown)}")
    if neutral.shape != (offsets.shape[0], 3):
        raise InputError(
            f"{p}: its neutral has {len(neutral)} vertices, its offsets " f"{offsets.shape[0]}"
        )
    # float32: the model's 0.01 mm steps need no more, and it halves what each step reads.
    return MorphableModel(
        name, offsets * np.float32(q), tuple(names), kinds == "expression", neutral
    )


#: The prior's weight on each identity mode and on each expression, relative to one
#: point-to-plane match: with thousands of matches, the data decide wherever they reach.
PRIOR_WEIGHTS = {"identity": 1.0, "expression": 1.0}
#: The identity's coefficients are in standard deviations of the model's people, so a person
#: of its span has their root mean square near one. Well above it, the fit is explaining shape
#: the model does not have by stretching modes far beyond any of its people, and each stretched
#: mode slides the skin along the surface with it (docs/fidelity.md). The identity prior is
#: then raised, round by round, until the identity is back within the model's typical people.
TYPICAL_IDENTITY_RMS = 1.1
#: Model fits at most, the first included, while the identity is being brought back.
MAX_SPAN_ROUNDS = 4


@dataclass(frozen=True)
class DetailField:
    """Shape beyond the model's people, as the part along the normals of a smooth displacement.

    Off the span, the model can only explain a shape its people do not have by stretching its
    identity modes. Each stretched mode slides the skin along the surface, and a displacement
    along the normals slides none. So the rounds of fit_model_in_span that hold the identity
    back are given this field as well, and the shape the identity no longer explains goes into
    it. The field is a smooth displacement of `centres` Gaussian bumps of `length_mm` (template
    mm), each with an amplitude in every direction, of which only the part along the generic
    head's vertex normals is kept. A bump therefore moves a vertex by as much as the
    amplitude's direction agrees with the vertex's normal: one amplitude can raise a cheek and
    leave the nose's side beside it still, which a bump of one height along every normal cannot.
    The centres are spread evenly over the fitted region, by farthest points from the vertex
    nearest its centroid. Each amplitude's three components (mm) are coefficients with a
    Gaussian prior of weight `prior`, on the scale of PRIOR_WEIGHTS, so the data decide
    wherever they reach."""

    length_mm: float = 30.0
    centres: int = 80
    prior: float = 3.0

    def validated(self, fitted_vertices: int) -> DetailField:
        """These settings, or a clear error naming the first that cannot run."""
        validate.scalar("detail length_mm", self.length_mm, positive=True)
        validate.integer("detail centres", self.centres, low=1, high=fitted_vertices)
        validate.scalar("detail prior", self.prior, positive=True)
        return self

    def as_dict(self) -> dict:
        return {"length_mm": self.length_mm, "centres": self.centres, "prior": self.prior}


#: Each model's bases with a detail field, made once per (model, field): the model's own
#: columns followed by the field's, (3N, K + M) float32.
_WITH_DETAIL: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def detail_basis(template, detail: DetailField) -> np.ndarray:
    """(N, 3, 3M) float32: the columns of `detail` on `template` (the generic head the model is
    of), in mm per mm of amplitude: column 3k + j is bump k's amplitude along axis j, projected
    onto each vertex's normal."""
    fitted = np.flatnonzero(template.at(0).fitted)
    detail.validated(len(fitted))
    v = template.vertices
    normals = np.asarray(core.vertex_normals(v, template.faces))
    p = v[fitted]
    first = int(np.argmin(((p - p.mean(axis=0)) ** 2).sum(axis=1)))
    centres = [first]
    far = ((p - p[first]) ** 2).sum(axis=1)
    for _ in range(detail.centres - 1):
        k = int(np.argmax(far))
        centres.append(k)
        np.minimum(far, ((p - p[k]) ** 2).sum(axis=1), out=far)
    c = p[centres]
    d2 = (v**2).sum(axis=1)[:, None] + (c**2).sum(axis=1)[None, :] - 2.0 * (v @ c.T)
    bumps = np.exp(-np.maximum(d2, 0.0) / (2.0 * detail.length_mm**2))
    # normals[v] * normals[v, j] * bumps[v, k], laid out as column 3k + j.
    along = (bumps[:, :, None] * normals[:, None, :]).reshape(len(v), -1)
    return (normals[:, :, None] * along[:, None, :]).astype(np.float32)


def _basis_with_detail(model: MorphableModel, template, detail: DetailField) -> np.ndarray:
    """The model's basis with `detail`'s columns after its own, (3N, K + M), made once. The
    field is of `template`, the generic head the model was built for (load_model checked it),
    so the model alone names it."""
    per_model = _WITH_DETAIL.setdefault(model, {})
    if detail not in per_model:
        extra = detail_basis(template, detail)
        n = model.num_vertices
        per_model[detail] = np.ascontiguousarray(
            np.concatenate([model.basis, extra], axis=2).reshape(n * 3, -1)
        )
    return per_model[detail]


@dataclass
class ModelFit:
    vertices: np.ndarray  #: (N,3) the model's shape on the scan, template space, unfolded
    coefficients: np.ndarray  #: (K,)
    model: MorphableModel
    rotation: np.ndarray  #: (3,3) turn after registration, about `centre`
    translation: np.ndarray  #: (3,)
    scale: float  #: scale correction after registration, about `centre`
    centre: np.ndarray  #: (3,)
    orientation: float  #: +1 when the scan's triangles face outward, -1 inward
    folds_removed: int = 0
    iterations: list = field(default_factory=list)
    #: the identity prior's weight, relative to PRIOR_WEIGHTS, the result was fitted with
    identity_prior: float = 1.0
    #: each model fit of fit_model_in_span: (identity prior, identity RMS)
    span_rounds: list = field(default_factory=list)
    #: the detail field the result was fitted with (None: the model's modes alone), and its
    #: bumps' amplitudes, (centres, 3) mm
    detail: DetailField | None = None
    detail_amplitudes: np.ndarray | None = None
    #: root mean square of the detail's displacement over the fitted region (mm)
    detail_rms_mm: float = 0.0

    @property
    def identity_rms(self) -> float:
        """Root mean square of the identity coefficients (standard deviations of the model's
        people; 0 with no identity modes)."""
        c = self.coefficients[~self.model.is_expression]
        return float(np.sqrt(np.mean(c**2))) if len(c) else 0.0

    @property
    def in_span(self) -> bool:
        """Whether the first fit found the person within the model's typical people."""
        rms = self.span_rounds[0][1] if self.span_rounds else self.identity_rms
        return rms <= TYPICAL_IDENTITY_RMS

    def as_dict(self) -> dict:
        c, m = self.coefficients, self.model
        expressions = {
            n: round(float(x), 3) for n, x, e in zip(m.names, c, m.is_expression) if e and x > 0.005
        }
        angle = np.degrees(np.arccos(np.clip((np.trace(self.rotation) - 1) / 2, -1.0, 1.0)))
        return {
            "model": m.name,
            "identity": [round(float(x), 3) for x in c[~m.is_expression]],
            "expressions": dict(sorted(expressions.items(), key=lambda kv: -kv[1])),
            "pose_correction": {
                "angle_deg": float(angle),
                "translation_mm": float(np.linalg.norm(self.translation)),
                "scale": float(self.scale),
            },
            "scan_orientation": "outward" if self.orientation > 0 else "inward (flipped)",
            "folds_removed": self.folds_removed,
            "iterations": list(self.iterations),
            "identity_rms": self.identity_rms,
            "identity_prior": self.identity_prior,
            "in_span": self.in_span,
            "span_rounds": [{"identity_prior": p, "identity_rms": q} for p, q in self.span_rounds],
            "detail": None
            if self.detail is None
            else {**self.detail.as_dict(), "rms_mm": self.detail_rms_mm},
        }


def fit_model(
    model: MorphableModel,
    template,
    scan,
    targets: Landmarks,
    settings,
    exclude=(),
    expressions_only: bool = False,
    expression_scale: float = 1.0,
    identity_prior: float = 1.0,
    expression_prior: float = 1.0,
    detail: DetailField | None = None,
) -> ModelFit:
    """Fits `model` (offsets from `template`'s vertices) to `scan` (a ScanSurface in template
    space) and the landmark `targets` (template space), by the core's fit_shape_model with
    `settings` (a core.ShapeModelFitOptions). (That the model is of this template was checked
    when it was loaded: see load_model.) With `expressions_only`, `template` is a person's
    neutral (the model's template in another shape, see Template.with_shape): the identity stays
    at zero and only the expressions (and the pose) are fitted, as offsets from that shape.
    `expression_scale`: template-space units per real millimetre, which the expressions' offsets
    (real millimetres of motion) are scaled by: template space holds a person scaled to the
    template's size. The shape may fold (expression shapes combined can fold the inner lips, as
    the model's own people do): the caller repairs it (see repair.py). `identity_prior` and
    `expression_prior` multiply the priors' weights (PRIOR_WEIGHTS). `detail` (from the generic
    head only) adds a field of smooth shape beyond the model's modes: see DetailField."""
    identity_prior = validate.scalar("identity_prior", identity_prior, positive=True)
    expression_prior = validate.scalar("expression_prior", expression_prior, positive=True)
    if detail is not None and expressions_only:
        raise InputError("a detail field is for a person's shape, not for an expression")
    base = template.vertices
    e = model.is_expression
    lower = np.where(e, 0.0, -np.inf)
    upper = np.where(e, 1.0, np.inf)
    if expressions_only:
        # One person: the neutral's identity stays. (Its size is measured again: the neutral may
        # come in another frame's units, and the landmarks' scale moves with the expression.)
        lower[~e] = upper[~e] = 0.0
    prior = np.where(
        e,
        PRIOR_WEIGHTS["expression"] * expression_prior,
        PRIOR_WEIGHTS["identity"] * identity_prior,
    )
    scale = np.where(e, float(expression_scale), 1.0)
    basis = model.basis.reshape(model.num_vertices * 3, -1)
    k = model.num_components
    if detail is not None:
        basis = _basis_with_detail(model, template, detail)
        m = basis.shape[1] - k
        lower = np.concatenate([lower, np.full(m, -np.inf)])
        upper = np.concatenate([upper, np.full(m, np.inf)])
        prior = np.concatenate([prior, np.full(m, float(detail.prior))])
        scale = np.concatenate([scale, np.ones(m)])
    corners, weights, positions = template.landmark_constraints(targets, exclude)
    r = core.fit_shape_model(
        base,
        basis,
        scale,
        prior,
        lower,
        upper,
        template.faces,
        template.at(0).fitted,
        scan.bvh,
        corners,
        weights,
        positions,
        settings,
    )
    log = [
        {
            "matched": int(it.matched),
            "rms_plane_mm": float(it.rms_plane),
            "landmark_rms_mm": float(it.landmark_rms),
            "step_mm": float(it.step),
        }
        for it in r.iterations
    ]
    c = np.asarray(r.coefficients)
    result = ModelFit(
        np.asarray(r.vertices),
        c[:k],
        model,
        np.asarray(r.rotation),
        np.asarray(r.translation),
        float(r.scale),
        np.asarray(r.centre),
        float(r.orientation),
        0,
        log,
        identity_prior,
    )
    if detail is not None:
        amplitudes = c[k:]
        shift = (basis[:, k:] @ amplitudes.astype(np.float32)).reshape(-1, 3)
        seen = template.at(0).fitted
        result.detail, result.detail_amplitudes = detail, amplitudes.reshape(-1, 3)
        result.detail_rms_mm = float(np.sqrt((shift[seen].astype(np.float64) ** 2).sum(1).mean()))
    return result


def _round_priors(identity_prior: float) -> dict:
    """fit_model's priors for a round of fit_model_in_span at this identity prior: the
    expressions' rises with it, by its square."""
    return {"identity_prior": identity_prior, "expression_prior": identity_prior**2}


def refit_model(
    previous: ModelFit, template, scan, targets: Landmarks, settings, exclude=()
) -> ModelFit:
    """fit_model again as `previous` (fit_model_in_span's result) ended: at the identity prior
    and with the detail field of its last round, here without the landmarks in `exclude`."""
    return fit_model(
        previous.model,
        template,
        scan,
        targets,
        settings,
        exclude,
        **_round_priors(previous.identity_prior),
        detail=previous.detail,
    )


def fit_model_in_span(
    model: MorphableModel,
    template,
    scan,
    targets: Landmarks,
    settings,
    exclude=(),
    detail: DetailField | None = None,
) -> ModelFit:
    """fit_model of a person's identity and expressions, with the identity kept within the
    model's typical people: while the identity's RMS exceeds TYPICAL_IDENTITY_RMS, the fit is
    run again with its prior raised by the RMS's fourth power (the prior's pull grows with the
    square of the coefficients, and the data's with their square too). A person of the span is
    fitted once, as by fit_model; one outside it gets the model's nearest typical person, and
    what the model cannot explain is left to the stages after it.

    The expressions' prior rises with the identity's, by its square: they are the model's other
    way of explaining a shape it does not have (a brow raised, an eye narrowed, on a neutral
    face), and each slides the skin as a stretched identity mode does (docs/fidelity.md).

    The rounds after the first are given `detail` (a DetailField, or None for none): the shape
    the held-back identity no longer explains is then taken along the normals, where it slides
    no skin, rather than left to the ICP from a shape that lacks it."""
    prior, rounds = 1.0, []
    while True:
        mf = fit_model(
            model,
            template,
            scan,
            targets,
            settings,
            exclude,
            **_round_priors(prior),
            detail=detail if rounds else None,
        )
        rounds.append((prior, mf.identity_rms))
        if mf.identity_rms <= TYPICAL_IDENTITY_RMS or len(rounds) >= MAX_SPAN_ROUNDS:
            return replace(mf, span_rounds=rounds)
        prior *= (mf.identity_rms / TYPICAL_IDENTITY_RMS) ** 4
