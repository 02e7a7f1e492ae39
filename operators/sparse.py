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
