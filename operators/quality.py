"""How well a fitted head sits on its scan, without ground truth: surface distances both ways,
the rejected matches and the folds. These go into the fit report and Blender's `fit_error`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import validate
from ._native import core
from .errors import InputError
from .evaluate import error_stats

#: Distances beyond this (template mm) count as "no scan here" rather than as an error.
SEARCH_RADIUS_MM = 20.0
#: Scan-to-fit statistics are taken over at most this many scan vertices (evenly spaced).
SCAN_SAMPLES = 100_000


@dataclass
class FitQuality:
    fit_to_scan: (
        np.ndarray
    )  #: (R,) template mm from each fitted vertex to the scan (inf: none near)
    region: np.ndarray  #: (R,) the region the figures are taken over
    scan_to_fit: np.ndarray  #: (S',) template mm from each scan vertex over the region to the fit
    flipped: int
    dense: dict | None

    def as_dict(self) -> dict:
        near = self.fit_to_scan[self.region]
        finite = near[np.isfinite(near)]
        doc = {
            "units": "mm (template space)",
            "fit_to_scan": _stats(finite),
            "fit_to_scan_without_scan_nearby": int(np.sum(~np.isfinite(near))),
            "scan_to_fit": _stats(self.scan_to_fit),
            "flipped_triangles": int(self.flipped),
        }
        if self.dense is not None:
            doc["rejected_fraction"] = self.dense["rejected_fraction"]
            doc["rejected"] = self.dense["rejected"]
        return doc


def _stats(d: np.ndarray) -> dict | None:
    return error_stats(d) if len(d) else None


def measure(result, region: str = "face") -> FitQuality:
    """Quality of a FitResult whose dense stage ran (it holds the scan's surface)."""
    from .fit import FitResult  # late: fit imports this module's neighbours

    validate.instance("result", result, FitResult)
    if result.scan_surface is None:
        raise InputError(
            "the fit has no dense stage, so there is no scan surface to measure "
            "against; fit with the dense stage (the default)"
        )
    t = result.template
    mask = (
        t.at(result.level).region(region)
        if region in t.regions
        else np.ones(len(result.vertices), bool)
    )
    fit_to_scan = result.scan_surface.distances(result.vertices, SEARCH_RADIUS_MM)
    # Scan to fit: every scan vertex whose closest point on the fit lies on a triangle of the
    # region (all three corners in it), and not on the fit's edge (where the scan goes on beyond
    # the template: shoulders, the inside of the mouth).
    fitted = core.TriangleBvh(result.vertices, result.faces)
    scan_v = result.scan_surface.vertices
    step = max(1, -(-len(scan_v) // SCAN_SAMPLES))
    hits = fitted.closest_points(scan_v[::step], SEARCH_RADIUS_MM)
    tri = np.asarray(hits.triangle)
    ok = (tri >= 0) & ~np.asarray(hits.on_boundary)
    in_region = np.zeros(len(tri), bool)
    in_region[ok] = mask[result.faces[tri[ok]]].all(axis=1)
    scan_to_fit = np.asarray(hits.distance)[in_region]
    flipped = core.count_flipped_triangles(t.at(result.level).rest, result.vertices, result.faces)
    return FitQuality(
        fit_to_scan,
        mask,
        scan_to_fit,
        int(flipped),
        None if result.dense is None else result.dense.as_dict(),
    )


def error_colours(distances: np.ndarray, full_scale_mm: float = 2.0) -> np.ndarray:
    """(R,4) RGBA in [0, 1] for a distance map: blue at 0, through green and yellow, red at
    `full_scale_mm` and beyond, grey where there is no scan nearby."""
    d = validate.numbers("distances", distances, ndim=1)
    d = np.where(np.isfinite(d), d, -1.0)
    t = np.clip(d / validate.scalar("full_scale_mm", full_scale_mm, positive=True), 0.0, 1.0)
    stops = np.array([[0.1, 0.3, 0.9], [0.1, 0.8, 0.3], [0.95, 0.85, 0.1], [0.85, 0.1, 0.1]])
    x = t * (len(stops) - 1)
    k = np.minimum(x.astype(int), len(stops) - 2)
    f = (x - k)[:, None]
    rgb = stops[k] * (1 - f) + stops[k + 1] * f
    rgb[d < 0] = 0.5
    return np.concatenate([rgb, np.ones((len(d), 1))], axis=1)
