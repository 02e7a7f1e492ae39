"""Registration (thesis 3.1.2): the similarity transform that maps a scan's landmarks onto the
template's, by Procrustes analysis (Umeyama). By default it is robust: a mis-picked landmark is
down-weighted to zero and named, instead of tilting the whole head.

The scan may be in any units: the similarity's scale is the number of template millimetres per
scan unit, and is reported with the unit it is closest to.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import validate
from ._native import core
from .errors import InputError
from .landmarks import UNITS_TO_MM, UNKNOWN_UNITS, Landmarks, nearest_units
from .template import Template

#: A landmark is an outlier when its registration residual exceeds this many robust standard
#: deviations of all residuals and at least this many millimetres. People differ from the
#: template by several millimetres at the jaw and brows, so the floor keeps real shape differences
#: from being thrown away; a mis-picked point is usually off by more.
OUTLIER_SIGMAS = 4.0
MIN_OUTLIER_MM = 10.0


@dataclass
class Registration:
    """Scan-to-template similarity. ``transform`` maps scan coordinates to template mm."""

    transform: object  # core.SimilarityTransform
    names: list[str]
    residuals: np.ndarray
    weights: np.ndarray
    outliers: list[str]
    declared_units: str
    robust: bool
    reflected: bool = False
    warnings: list[str] = field(default_factory=list)

    @property
    def scale(self) -> float:
        """Template millimetres per scan unit (includes the person's size relative to the
        template)."""
        return float(self.transform.scale)

    @property
    def detected_units(self) -> str:
        """The unit the scale is nearest to, or "unknown" when it is near none (heads differ
        in size by some 15%, so a scan in mm measures 0.85-1.15 mm per unit)."""
        unit, ratio = nearest_units(self.scale)
        return unit if 0.75 < ratio < 1.33 else UNKNOWN_UNITS

    @property
    def size_ratio(self) -> float:
        """Template millimetres per real millimetre: how much registration resized the person
        to the template's size. From the declared units, or those the scale suggests; 1 when
        neither is known."""
        units = self.declared_units if self.declared_units in UNITS_TO_MM else self.detected_units
        return self.scale / UNITS_TO_MM[units] if units in UNITS_TO_MM else 1.0

    @property
    def matrix(self) -> np.ndarray:
        """4x4 template_from_scan."""
        return np.asarray(self.transform.matrix())

    def to_template(self, points: np.ndarray) -> np.ndarray:
        return np.asarray(self.transform.apply(validate.points("points", points, min_rows=0)))

    def to_scan(self, points: np.ndarray) -> np.ndarray:
        return np.asarray(
            self.transform.inverse().apply(validate.points("points", points, min_rows=0))
        )

    def as_dict(self) -> dict:
        return {
            "scale_mm_per_scan_unit": self.scale,
            "detected_units": self.detected_units,
            "declared_units": self.declared_units,
            "rotation": np.asarray(self.transform.rotation).tolist(),
            "translation_mm": np.asarray(self.transform.translation).tolist(),
            "template_from_scan": self.matrix.tolist(),
            "reflected": self.reflected,
            "robust": self.robust,
            "landmarks_used": list(self.names),
            "rms_mm": float(
                np.sqrt(np.average(self.residuals**2, weights=np.maximum(self.weights, 1e-12)))
            ),
            "outliers": [
                {"name": n, "residual_mm": float(self.residuals[self.names.index(n)])}
                for n in self.outliers
            ],
            "warnings": list(self.warnings),
        }


def match_landmarks(scan_landmarks: Landmarks, template: Template, names=None) -> list[str]:
    """The landmark names to use: `names` if given, else every scan landmark. Each must exist in
    both; the error lists the ones that do not."""
    wanted = list(scan_landmarks.names) if names is None else list(names)
    unknown = [n for n in wanted if n not in template.landmark_names]
    if unknown:
        raise InputError(f"landmarks not defined on template {template.name}: {', '.join(unknown)}")
    absent = [n for n in wanted if n not in scan_landmarks.names]
    if absent:
        raise InputError(f"landmarks missing from the scan's landmark file: {', '.join(absent)}")
    return wanted


#: The fewest landmarks a registration takes (README: at least 4, not coplanar).
MIN_LANDMARKS = 4
#: Their spread out of their best plane, over their widest spread, at the least. A face's
#: landmark sets lie far above it; four corners of the eyes and mouth lie on it.
MIN_DEPTH_RATIO = 0.05


def planarity(points: np.ndarray) -> float:
    """The smallest singular value of the centred points over the largest: 0 for points in one
    plane, about 0.3-0.6 for the landmarks of a face."""
    c = points - points.mean(axis=0)
    s = np.linalg.svd(c, compute_uv=False)
    return float(s[-1] / s[0]) if len(s) == 3 and s[0] > 0 else 0.0


def register(
    scan_landmarks: Landmarks,
    template: Template,
    *,
    names=None,
    robust: bool = True,
    allow_scale: bool = True,
    allow_reflection: bool = False,
    weights=None,
    outlier_sigmas: float = OUTLIER_SIGMAS,
    min_outlier_mm: float = MIN_OUTLIER_MM,
) -> Registration:
    """Similarity from the scan's landmarks to the template's.

    `names` restricts the landmarks used (default: every landmark in the file); `weights` gives
    each used landmark a prior weight. With `robust`, Tukey-reweighted Procrustes names outliers.
    """
    if not isinstance(scan_landmarks, Landmarks):
        raise InputError(
            f"`scan_landmarks` should be Landmarks, got {type(scan_landmarks).__name__}"
        )
    validate.instance("template", template, Template)
    used = match_landmarks(scan_landmarks, template, names)
    if len(used) < MIN_LANDMARKS:
        raise InputError(
            f"registration needs at least {MIN_LANDMARKS} landmarks that are not all "
            f"in one plane, got {len(used)}"
            + (f" ({', '.join(used)})" if used else "")
            + ": three fix a pose only up to a mirror and nothing else; place more, "
            "spread over the face"
        )
    source = scan_landmarks.subset(used).positions
    depth = planarity(source)
    if depth < MIN_DEPTH_RATIO:
        raise InputError(
            f"the {len(used)} landmarks lie nearly in one plane (their spread out of "
            f"it is {100 * depth:.1f}% of their width, at least "
            f"{100 * MIN_DEPTH_RATIO:.0f}% is needed), so they do not fix the head's "
            "pose and shape in depth; add one off that plane, such as the nose tip "
            "(ibug68_30)"
        )
    target = template.landmark_positions(used)
    w = (
        None
        if weights is None
        else validate.vector("weights", weights, len(used), nonnegative=True)
    )
    try:
        if robust:
            r = core.robust_procrustes(
                source,
                target,
                w,
                allow_scale=allow_scale,
                allow_reflection=allow_reflection,
                outlier_sigmas=validate.scalar("outlier_sigmas", outlier_sigmas, positive=True),
                min_outlier_distance=validate.scalar(
                    "min_outlier_mm", min_outlier_mm, nonnegative=True
                ),
                min_scale=0.05,
            )
            fitted_w, outliers = np.asarray(r.weights), [used[i] for i in r.outliers]
        else:
            r = core.procrustes(
                source, target, w, allow_scale=allow_scale, allow_reflection=allow_reflection
            )
            fitted_w, outliers = (np.ones(len(used)) if w is None else w), []
    except ValueError as e:
        msg = str(e)
        if "collinear" in msg:
            raise InputError(
                f"the {len(used)} landmarks are collinear (or coincide), so the head's "
                f"rotation is undetermined: {', '.join(used)}"
            ) from None
        raise InputError(f"registration: {msg}") from None
    reg = Registration(
        r.transform,
        used,
        np.asarray(r.residuals),
        fitted_w,
        outliers,
        scan_landmarks.units,
        robust,
        bool(r.reflected),
    )
    if scan_landmarks.units != UNKNOWN_UNITS:
        declared = UNITS_TO_MM[scan_landmarks.units]
        if not 0.6 < reg.scale / declared < 1.6:
            reg.warnings.append(
                f"the landmark file says {scan_landmarks.units}, but the head "
                f"measures as {reg.detected_units} ({reg.scale:.4g} mm per unit); "
                "the fit uses the measured scale"
            )
    return reg


def mirrored_landmarks(scan_landmarks: Landmarks, template: Template) -> dict[str, np.ndarray]:
    """Where the missing partners of the given landmarks lie on the scan, roughly: each landmark
    reflected across the face's midline plane. The plane passes through the given midline
    landmarks (nose, chin, ...), not through the registration's midline: a registration of one
    side of a face alone shifts it toward that side. Its normal is the template's x axis carried
    onto the scan by that registration, averaged with the midline landmarks' own plane where they
    span one. Returns {partner name: (3,) scan point}, empty while the landmarks are too few or
    too flat to fix the plane, or none lies on the midline. (A face is not exactly symmetric:
    snap the points to the scan and check them.)"""
    partners = template.landmark_partners
    missing = {
        partners[n]: n
        for n in scan_landmarks.names
        if n in partners and partners[n] not in scan_landmarks.names
    }
    known = [n for n in scan_landmarks.names if n in template.landmark_names]
    midline = [n for n in known if n not in partners]
    if not missing or not midline or len(known) < MIN_LANDMARKS:
        return {}
    lm = scan_landmarks.subset(known)
    if planarity(lm.positions) < MIN_DEPTH_RATIO:
        return {}
    try:
        reg = register(lm, template, names=known, robust=False)
    except InputError:
        return {}
    normal = np.asarray(reg.transform.rotation).T @ [1.0, 0.0, 0.0]
    normal /= np.linalg.norm(normal)
    on_midline = scan_landmarks.subset(midline).positions
    centre = on_midline.mean(axis=0)
    if len(midline) >= 3:
        # The midline landmarks span the plane itself (nose to chin, bridge to tip): where they
        # are spread in two directions, their plane and the registration's are two estimates of
        # it with errors of their own, and their mean is better than either.
        _, sv, vt = np.linalg.svd(on_midline - centre)
        if sv[1] > 0.1 * sv[0]:
            normal = normal + (vt[2] if vt[2] @ normal > 0 else -vt[2])
            normal /= np.linalg.norm(normal)
    out = {}
    for partner, name in missing.items():
        p = scan_landmarks.positions[scan_landmarks.names.index(name)]
        out[partner] = p - 2.0 * float((p - centre) @ normal) * normal
    return out
