"""Sparse adaptation (thesis 3.1.3): an RBF warp moves the template so that its landmarks land on
the scan's registered landmarks. One (N+4)-square system per fit, solved in the core."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import validate
from ._native import core
from .errors import InputError
from .landmarks import Landmarks
from .template import Template

KERNELS = ("thesis", "thin_plate", "biharmonic", "gaussian")

#: Landmark consistency check: a landmark is inconsistent when the warp of all the others
#: predicts its position worse than this many robust standard deviations of those errors, and
#: by at least this many millimetres: above the worst error of a landmark picked right (the
#: inner lips of an open jaw), below that of a real mis-pick (docs/architecture.md).
CONSISTENCY_SIGMAS = 5.0
CONSISTENCY_MIN_MM = 15.0
_CHI3_MEDIAN = 1.5381722544550522  # median norm of a standard normal 3-vector


@dataclass
class SparseFit:
    vertices: np.ndarray  #: (N,3) warped template, template space (mm)
    warp: object  #: core.RbfWarp
    names: list[str]  #: landmarks that drove the warp
    excluded: list[str]  #: landmarks left out (outliers)
    residuals_before: np.ndarray  #: (L,) mm, template landmark to scan landmark before the warp
    residuals_after: np.ndarray  #: (L,) mm, after the warp (non-zero only with regularisation)

    def as_dict(self) -> dict:
        return {
            "kernel": self.warp.kernel,
            "length_scale_mm": self.warp.length_scale,
            "regularization": self.warp.regularization,
            "affine": self.warp.affine,
            "landmarks_used": list(self.names),
            "landmarks_excluded": list(self.excluded),
            "rcond": float(self.warp.rcond),
        }


def sparse_fit(
    template: Template,
    targets: Landmarks,
    *,
    kernel: str = "thesis",
    length_scale: float = 1.0,
    regularization: float = 0.0,
    affine: bool = True,
    exclude=(),
    vertices: np.ndarray | None = None,
) -> SparseFit:
    """Warps `vertices` (the template's own by default) so that the template landmarks land on
    `targets`, which must already be in template space (see registration.register).

    Landmarks named in `exclude` do not drive the warp. At least 4 non-coplanar landmarks must
    remain.
    """
    kernel = validate.choice("kernel", kernel, KERNELS)
    length_scale = validate.scalar("length_scale", length_scale, positive=True)
    regularization = validate.scalar("regularization", regularization, nonnegative=True)
    validate.instance("template", template, Template)
    validate.instance("targets", targets, Landmarks)
    base = (
        template.vertices
        if vertices is None
        else validate.points("vertices", vertices, rows=template.num_vertices)
    )
    unknown = [n for n in targets.names if n not in template.landmark_names]
    if unknown:
        raise InputError(f"landmarks not defined on template {template.name}: {', '.join(unknown)}")
    excluded = [n for n in targets.names if n in set(exclude)]
    names = [n for n in targets.names if n not in set(exclude)]
    if len(names) < 4:
        raise InputError(
            f"the RBF warp needs at least 4 landmarks, got {len(names)}"
            + (f" after leaving out {', '.join(excluded)}" if excluded else "")
        )
    centres = template.landmark_positions(names, base)
    goal = targets.subset(names).positions
    try:
        warp = core.RbfWarp(
            centres, goal - centres, kernel, length_scale, regularization, bool(affine)
        )
    except ValueError as e:
        raise InputError(f"RBF warp over landmarks {', '.join(names)}: {e}") from None
    warped = np.asarray(warp.apply(base))
    all_names = list(targets.names)
    before = np.linalg.norm(
        template.landmark_positions(all_names, base) - targets.positions, axis=1
    )
    after = np.linalg.norm(
        template.landmark_positions(all_names, warped) - targets.positions, axis=1
    )
    return SparseFit(warped, warp, names, excluded, before, after)


@dataclass
class LandmarkCheck:
    names: list[str]  #: landmarks checked
    errors: np.ndarray  #: (L,) mm, leave-one-out prediction error of each (last round)
    inconsistent: list[str]  #: landmarks judged mis-placed, worst first
    threshold_mm: float


def find_inconsistent_landmarks(
    template: Template,
    targets: Landmarks,
    *,
    sigmas: float = CONSISTENCY_SIGMAS,
    min_mm: float = CONSISTENCY_MIN_MM,
    max_fraction: float = 0.25,
) -> LandmarkCheck:
    """Names landmarks that disagree with their neighbours: each one's displacement is predicted
    by a thesis-kernel warp of all the others (leave-one-out, one factorisation per round); the
    worst is dropped while its error exceeds max(sigmas * robust sigma, min_mm).

    `targets` must be in template space. A real difference in shape moves neighbouring
    landmarks together and is kept; a mis-picked point moves alone and is named.
    """
    sigmas = validate.scalar("sigmas", sigmas, positive=True)
    min_mm = validate.scalar("min_mm", min_mm, nonnegative=True)
    names = list(targets.names)
    dropped: list[str] = []
    dropped_error: dict[str, float] = {}
    errors = np.zeros(len(names))
    threshold = min_mm
    while True:
        keep = [n for n in names if n not in dropped]
        if len(keep) < 6:
            break
        centres = template.landmark_positions(keep)
        goal = targets.subset(keep).positions
        warp = core.RbfWarp(centres, goal - centres, "thesis", 1.0, 0.0)
        e = np.linalg.norm(np.asarray(warp.leave_one_out_errors()), axis=1)
        errors = np.array([dropped_error.get(n, 0.0) for n in names])
        errors[[names.index(n) for n in keep]] = e
        threshold = max(sigmas * float(np.median(e)) / _CHI3_MEDIAN, min_mm)
        worst = int(np.argmax(e))
        if e[worst] <= threshold or len(dropped) + 1 > max_fraction * len(names):
            break
        dropped.append(keep[worst])
        dropped_error[keep[worst]] = float(e[worst])
    return LandmarkCheck(names, errors, dropped, threshold)


@dataclass
class ResidualCorrection:
    vertices: np.ndarray  #: (N,3) the corrected head, template space
    names: list[str]  #: landmarks whose residuals were spread
    noise_mm: float  #: the picking noise assumed, per coordinate
    signal_mm: float  #: the residuals' spread beyond that noise, per coordinate (0: none)
    length_mm: float  #: how far one landmark's residual reaches
    residual_rms_mm: float  #: the landmarks' residual before the correction (3-D RMS)
    residual_rms_after_mm: float  #: and after it

    @property
    def applied(self) -> bool:
        return self.signal_mm > 0.0

    def as_dict(self) -> dict:
        return {
            "applied": self.applied,
            "landmarks": len(self.names),
            "noise_mm": self.noise_mm,
            "signal_mm": self.signal_mm,
            "length_mm": self.length_mm,
            "residual_rms_mm": self.residual_rms_mm,
            "residual_rms_after_mm": self.residual_rms_after_mm,
        }


def residual_correction(
    template: Template,
    vertices: np.ndarray,
    targets: Landmarks,
    *,
    noise_mm: float,
    length_mm: float,
    exclude=(),
) -> ResidualCorrection:
    """What a shape (the morphable model's fit) leaves of the landmarks, spread smoothly over the
    head: the landmarks say where the skin lies along the surface, which no surface match can.

    The residuals (targets minus the shape's landmarks) are taken as a smooth field plus picking
    noise of `noise_mm` per coordinate; the field's spread is what the residuals have beyond the
    noise. The correction is the residuals' mean, which moves the whole head (what is left of
    the pose), plus the field's most probable value at every vertex, a Gaussian process's mean:
    a Gaussian-kernel RBF warp (reach `length_mm`) with a constant part, regularised by the
    noise's share, noise^2 / signal^2. Residuals no larger than the noise (a person the shape
    already explains) give no correction at all, so the picks' noise is never spread over a
    shape that was right; residuals well above it are followed to within the noise."""
    noise_mm = validate.scalar("noise_mm", noise_mm, positive=True)
    length_mm = validate.scalar("length_mm", length_mm, positive=True)
    v = validate.points("vertices", vertices, rows=template.num_vertices)
    names = [n for n in targets.names if n not in set(exclude)]
    r = targets.subset(names).positions - template.landmark_positions(names, v)
    rms = float(np.sqrt((r**2).sum(1).mean())) if len(names) else 0.0
    signal2 = rms**2 / 3.0 - noise_mm**2
    if len(names) < 4 or signal2 <= 0.0:
        return ResidualCorrection(v, names, noise_mm, 0.0, length_mm, rms, rms)
    fitted = sparse_fit(
        template,
        targets,
        kernel="gaussian",
        length_scale=length_mm,
        regularization=noise_mm**2 / signal2,
        affine=False,
        exclude=exclude,
        vertices=v,
    )
    after = targets.subset(names).positions - template.landmark_positions(names, fitted.vertices)
    return ResidualCorrection(
        fitted.vertices,
        names,
        noise_mm,
        float(np.sqrt(signal2)),
        length_mm,
        rms,
        float(np.sqrt((after**2).sum(1).mean())),
    )
