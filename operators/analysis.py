"""The analysis of the thesis's chapter 4: how each part of a face moves in an expression.

Motion vectors (expression minus neutral, stabilised on the still parts of the head) are taken
into the template's own axes, with the neutral's recorded pose removed and its unit turned into
millimetres, so that "up" and "toward the viewer" mean the same on every person and lengths are
the person's own. The core then gives each vertex its orientation, lengths and quadrant on the
front (x, y) and side (z, y) planes, and each region of the template (the `analysis` face and the
muscles, left and right apart and together) its statistics.

Several people's expressions are compared per region: mean lengths and quadrant shares side by
side, each with a 95% bootstrap interval over the region's vertices, and the cosine similarity of
each pair of people's motion fields on the shared mesh.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import validate
from ._native import core
from .errors import InputError
from .expression import head_level, motion_vectors
from .landmarks import UNITS_TO_MM
from .outputs import json_bytes, write_atomic
from .template import Template, as_template

#: The muscles of thesis 4.4, each a pair of the template's regions NAME_L and NAME_R.
MUSCLES = (
    "orbicularis_oris",
    "zygomaticus_major",
    "zygomaticus_minor",
    "masseter",
    "depressor_anguli_oris",
)
#: The face without the upper forehead.
FACE_REGION = "analysis"
PLANES = {"xy": "front", "yz": "side"}
QUADRANT_NAMES = ("Q1", "Q2", "Q3", "Q4", "still")
#: Thesis fig. 4.5: Q1 blue, Q2 red, Q3 green, Q4 black; still vertices grey.
QUADRANT_COLOURS = np.array(
    [[0.6, 0.6, 0.6], [0.1, 0.25, 0.95], [0.9, 0.1, 0.1], [0.1, 0.7, 0.2], [0.0, 0.0, 0.0]]
)
STILL_COLOUR = np.array([0.6, 0.6, 0.6])
#: Skin a map does not analyse (outside the region shown, or skin no scan sees): paler than still.
NOT_ANALYSED_COLOUR = STILL_COLOUR * 1.3
#: The length percentile that sets a map's full scale when none is given.
LENGTH_SCALE_PERCENTILE = 99.0
BOOTSTRAP_SAMPLES = 1000


@dataclass
class HeadPose:
    """How a head's frame relates to the template's: directions turn by `rotation` (template
    from head), lengths in its units times `mm_per_unit` are millimetres."""

    rotation: np.ndarray
    mm_per_unit: float
    unit_source: str  #: "recorded" (the head's record) or "assumed mm"
    recorded_rotation_deg: float | None = None  #: how far the record's rotation is from this one


def head_pose(neutral: np.ndarray, template: Template, meta: dict | None = None) -> HeadPose:
    """The pose of a fitted neutral. The rotation is the one that best aligns its face onto the
    template's (all of the face's vertices, so the picking noise of the landmarks that set the
    fit's registration averages out); the millimetres per unit are the head's record's
    (`mm_per_unit`, which ./mimic fit writes), else its `units`, else 1 (mm). Where the record
    has a rotation (`template_rotation`), how far it is from the measured one is kept."""
    meta = meta or {}
    n = validate.points("neutral", neutral)
    base = n[: template.num_vertices]
    face = template.regions.get("face", np.ones(template.num_vertices, bool))
    rotation = np.asarray(core.align_on_region(base, template.vertices, face, True).rotation)
    recorded = None
    if "template_rotation" in meta:
        try:
            r = np.array([float(x) for x in str(meta["template_rotation"]).split(",")]).reshape(
                3, 3
            )
        except ValueError:
            raise InputError("the head's record has a malformed template_rotation") from None
        cos = np.clip((np.trace(r.T @ rotation) - 1) / 2, -1, 1)
        recorded = float(np.degrees(np.arccos(cos)))
    if "mm_per_unit" in meta:
        try:
            mm = float(meta["mm_per_unit"])
        except ValueError:
            raise InputError("the head's record has a malformed mm_per_unit") from None
        if not (np.isfinite(mm) and mm > 0):
            raise InputError(f"the head's record has mm_per_unit {mm}, which is not positive")
        return HeadPose(rotation, mm, "recorded", recorded)
    units = meta.get("units")
    if units in UNITS_TO_MM:
        return HeadPose(rotation, UNITS_TO_MM[units], "recorded", recorded)
    return HeadPose(rotation, 1.0, "assumed mm", recorded)


def in_template_axes(motion: np.ndarray, pose: HeadPose) -> np.ndarray:
    """Motion vectors of a head's frame in the template's axes and in millimetres."""
    return validate.points("motion", motion) @ pose.rotation.T * pose.mm_per_unit


@dataclass
class ExpressionAnalysis:
    motion: np.ndarray  #: (N,3) template axes, mm
    per_vertex: object  #: core.MotionAnalysis
    regions: dict  #: name -> (N,) bool mask
    statistics: dict  #: name -> core.RegionStatistics
    symmetry: dict  #: muscle -> float
    template: Template
    level: int
    min_motion_mm: float
    quadrant_overlap_deg: float
    neutral: str | None = None
    expression: str | None = None
    person: str | None = None
    warnings: list = field(default_factory=list)
    pose: HeadPose | None = None


#: Every analysed region is taken within this region of the template (TemplateLevel.fitted):
#: the skin a scan sees. analysis.json records it, and the batch keys its analyses by it.
REGIONS_WITHIN = "fitted"


def analysed_regions(template: Template, level: int) -> dict:
    """The regions analysed: the face (`analysis`), each muscle's two sides, and each muscle
    with both sides together under its own name; each of them over the skin a scan sees (the
    template's fitted region). The rest of a region, such as the inner lips, takes no data from
    any scan: a fitted head's motion there is the fit's prior, not a measurement."""
    at_level = template.at(level)
    seen = at_level.fitted
    regions = {}
    if FACE_REGION in template.regions:
        regions[FACE_REGION] = at_level.region(FACE_REGION) & seen
    for muscle in MUSCLES:
        sides = [f"{muscle}_{s}" for s in "LR"]
        if all(s in template.regions for s in sides):
            left, right = (at_level.region(s) & seen for s in sides)
            regions[sides[0]], regions[sides[1]] = left, right
            regions[muscle] = left | right
    if not regions:
        raise InputError(
            f"template {template.name} has no region to analyse (an `analysis` "
            "region or muscles NAME_L / NAME_R)"
        )
    return regions


#: In-plane motion below this is still: the core's own default (MotionAnalysisOptions).
DEFAULT_MIN_MOTION_MM = core.MotionAnalysisOptions().min_motion_mm


def analyse_expression(
    motion: np.ndarray,
    template: Template | str | None = None,
    *,
    min_motion_mm: float | None = None,
    quadrant_overlap_deg: float | None = None,
    regions: list[str] | None = None,
) -> ExpressionAnalysis:
    """Analyses motion vectors already in the template's axes and in mm (see in_template_axes).
    `min_motion_mm` and `quadrant_overlap_deg` default to core.MotionAnalysisOptions' own."""
    template = as_template(template)
    motion = validate.points("motion", motion)
    level = head_level(template, motion, "motion")
    given = {}
    if min_motion_mm is not None:
        given["min_motion_mm"] = validate.scalar("min_motion_mm", min_motion_mm, nonnegative=True)
    if quadrant_overlap_deg is not None:
        given["quadrant_overlap_deg"] = validate.scalar(
            "quadrant_overlap_deg", quadrant_overlap_deg, low=0, high=44.999
        )
    options = core.MotionAnalysisOptions(**given)
    per_vertex = core.analyse_motion(motion, options)
    masks = analysed_regions(template, level)
    if regions is not None:
        unknown = [r for r in regions if r not in masks]
        if unknown:
            raise InputError(
                f"regions the template {template.name} does not analyse: "
                f"{', '.join(unknown)} (it has {', '.join(masks)})"
            )
        masks = {r: masks[r] for r in regions}
    stats = {name: core.region_statistics(per_vertex, m) for name, m in masks.items()}
    symmetry = {}
    mirror = template.at(level).mirror if template.mirror is not None else None
    for muscle in MUSCLES:
        if muscle in masks and mirror is not None:
            symmetry[muscle] = core.motion_symmetry(
                motion, np.asarray(mirror, np.int32), masks[f"{muscle}_L"]
            )
    warnings = []
    if not np.any(per_vertex.length_3d >= options.min_motion_mm):
        warnings.append(
            f"no vertex moves by {options.min_motion_mm:g} mm or more: the "
            "expression is the neutral (every vertex is still)"
        )
    return ExpressionAnalysis(
        motion,
        per_vertex,
        masks,
        stats,
        symmetry,
        template,
        level,
        options.min_motion_mm,
        options.quadrant_overlap_deg,
        warnings=warnings,
    )


def analyse_heads(
    neutral,
    expression,
    template: Template | str | None = None,
    *,
    neutral_meta: dict | None = None,
    **options,
) -> ExpressionAnalysis:
    """Analyses an expression head against its neutral (both fitted, one mesh, any frames)."""
    template = as_template(template)
    mv = motion_vectors(neutral, expression, template)
    return analyse_motion_of(neutral, mv.vectors, template, neutral_meta=neutral_meta, **options)


def analyse_motion_of(
    neutral,
    motion,
    template: Template | str | None = None,
    *,
    neutral_meta: dict | None = None,
    **options,
) -> ExpressionAnalysis:
    """Analyses motion vectors in a fitted neutral's frame (as ./mimic expression writes them)."""
    template = as_template(template)
    pose = head_pose(neutral, template, neutral_meta)
    motion = validate.points("motion", motion, rows=len(validate.points("neutral", neutral)))
    a = analyse_expression(in_template_axes(motion, pose), template, **options)
    a.pose = pose
    if pose.unit_source == "assumed mm":
        a.warnings.append("the neutral records no unit: its lengths are taken as millimetres")
    return a


# --- documents: analysis.json, maps.npz, muscles.csv -----------------------------------------


def _lengths(s) -> dict:
    return {"mean": s.mean, "median": s.median, "p95": s.p95}


def _plane(p) -> dict:
    return {
        "quadrants": dict(zip(QUADRANT_NAMES, p.quadrants)),
        "orientation_histogram": list(p.orientation_histogram),
        "length_mm": {
            "absolute": _lengths(p.absolute),
            "vertical": _lengths(p.vertical),
            "horizontal": _lengths(p.horizontal),
        },
    }


def analysis_doc(a: ExpressionAnalysis, length_scale_mm: float) -> dict:
    """The analysis as analysis.json holds it."""
    regions = {}
    for name, s in a.statistics.items():
        entry = {
            "vertices": int(s.vertices),
            "xy": _plane(s.front),
            "yz": _plane(s.side),
            "motion_3d_mm": _lengths(s.motion_3d),
        }
        if name in a.symmetry:
            entry["symmetry"] = a.symmetry[name]
        regions[name] = entry
    return {
        "neutral": a.neutral,
        "expression": a.expression,
        "person": a.person,
        "template": a.template.name,
        "level": a.level,
        "min_motion_mm": a.min_motion_mm,
        "quadrant_overlap_deg": a.quadrant_overlap_deg,
        "regions_within": REGIONS_WITHIN,
        "length_scale_mm": length_scale_mm,
        "frame": "template axes, mm",
        "warnings": list(a.warnings),
        "pose": None
        if a.pose is None
        else {
            "mm_per_unit": a.pose.mm_per_unit,
            "unit_source": a.pose.unit_source,
            "rotation_template_from_head": a.pose.rotation.tolist(),
            "recorded_rotation_differs_deg": a.pose.recorded_rotation_deg,
        },
        "regions": regions,
    }


def length_scale(analyses: list[ExpressionAnalysis], given: float | None = None) -> float:
    """The length maps' full scale: as given, else the 99th percentile of every in-plane and 3D
    length shown together (so that the faces of one sheet compare); 1 mm when nothing moves."""
    if given is not None:
        return validate.scalar("length_scale_mm", given, positive=True)
    values = [
        np.concatenate(
            [
                a.per_vertex.front.length_absolute[a.regions[FACE_REGION]]
                if FACE_REGION in a.regions
                else a.per_vertex.front.length_absolute,
                a.per_vertex.side.length_absolute[a.regions[FACE_REGION]]
                if FACE_REGION in a.regions
                else a.per_vertex.side.length_absolute,
            ]
        )
        for a in analyses
    ]
    scale = float(np.percentile(np.concatenate(values), LENGTH_SCALE_PERCENTILE))
    return scale if scale > 0 else 1.0


def orientation_colours(orientation_deg: np.ndarray) -> np.ndarray:
    """Thesis fig. 4.6: red at 0 and 180 degrees (horizontal motion), yellow at 90 and 270
    (vertical), linear in between; grey where still (NaN)."""
    theta = np.mod(np.asarray(orientation_deg, float), 180.0)
    t = np.where(theta <= 90.0, theta / 90.0, (180.0 - theta) / 90.0)
    rgb = np.stack([np.ones_like(t), t, np.zeros_like(t)], axis=1)
    rgb[~np.isfinite(orientation_deg)] = STILL_COLOUR
    return rgb


def length_colours(lengths: np.ndarray, scale_mm: float) -> np.ndarray:
    """Thesis figs. 4.8-4.10: yellow at 0, red at `scale_mm` and above."""
    t = np.clip(np.asarray(lengths, float) / scale_mm, 0.0, 1.0)
    return np.stack([np.ones_like(t), 1.0 - t, np.zeros_like(t)], axis=1)


def quadrant_colours(quadrant: np.ndarray) -> np.ndarray:
    """Each vertex in the colour of the quadrant its exact angle lies in; grey if still."""
    return QUADRANT_COLOURS[np.asarray(quadrant, int)]


def region_colours(rgb: np.ndarray, region: np.ndarray | None) -> np.ndarray:
    """A map's colours (N,3) within `region` (an analysed region's mask), pale grey elsewhere;
    all grey for no region. The analysed regions are over the skin a scan sees
    (analysed_regions), so a head's unseen skin, such as the inside of the lips, is grey too:
    its motion is the fit's prior, not a measurement. Blender's maps and the figure sheets
    both colour this way."""
    grey = np.broadcast_to(NOT_ANALYSED_COLOUR, (len(rgb), 3))
    if region is None:
        return grey.copy()
    return np.where(region[:, None], rgb, grey)


def maps(a: ExpressionAnalysis, length_scale_mm: float) -> dict:
    """Every per-vertex quantity and its colour (N,3 in 0..1), named for what it is."""
    out = {"motion_mm": a.motion, "length_3d_mm": np.asarray(a.per_vertex.length_3d)}
    for plane, side in PLANES.items():
        p = getattr(a.per_vertex, side)
        orientation = np.asarray(p.orientation_deg)
        out[f"orientation_deg_{plane}"] = orientation
        out[f"quadrant_{plane}"] = np.asarray(p.quadrant)
        out[f"quadrant_bits_{plane}"] = np.asarray(p.quadrant_bits)
        out[f"colour_quadrants_{plane}"] = quadrant_colours(p.quadrant)
        out[f"colour_orientation_{plane}"] = orientation_colours(orientation)
        for kind in ("absolute", "vertical", "horizontal"):
            values = np.asarray(getattr(p, f"length_{kind}"))
            out[f"length_{kind}_mm_{plane}"] = values
            out[f"colour_length_{kind}_{plane}"] = length_colours(values, length_scale_mm)
    for name, mask in a.regions.items():
        out[f"region_{name}"] = mask
    out["length_scale_mm"] = np.array(length_scale_mm)
    return out


def csv_rows(a: ExpressionAnalysis) -> list[tuple]:
    """(person, expression, region, plane, statistic, value) for every figure."""
    rows = []
    doc = analysis_doc(a, 0.0)["regions"]
    for region, entry in doc.items():
        rows.append((a.person, a.expression, region, "", "vertices", entry["vertices"]))
        for plane in PLANES:
            p = entry[plane]
            for q, v in p["quadrants"].items():
                rows.append((a.person, a.expression, region, plane, f"quadrant_{q}", v))
            for k, v in enumerate(p["orientation_histogram"]):
                rows.append(
                    (
                        a.person,
                        a.expression,
                        region,
                        plane,
                        f"orientation_{30 * k:03d}_{30 * k + 30:03d}",
                        v,
                    )
                )
            for kind, s in p["length_mm"].items():
                for stat, v in s.items():
                    rows.append(
                        (a.person, a.expression, region, plane, f"length_{kind}_{stat}_mm", v)
                    )
        for stat, v in entry["motion_3d_mm"].items():
            rows.append((a.person, a.expression, region, "3d", f"motion_{stat}_mm", v))
        if "symmetry" in entry:
            rows.append((a.person, a.expression, region, "3d", "symmetry", entry["symmetry"]))
    return rows


CSV_HEADER = ("person", "expression", "region", "plane", "statistic", "value")


def csv_bytes(rows) -> bytes:
    buffer = io.StringIO()
    w = csv.writer(buffer, lineterminator="\n")
    w.writerow(CSV_HEADER)
    for r in rows:
        w.writerow(["" if x is None else (f"{x:.6g}" if isinstance(x, float) else x) for x in r])
    return buffer.getvalue().encode()


def write_analysis(folder: Path, a: ExpressionAnalysis, length_scale_mm: float) -> dict:
    """Writes analysis.json, maps.npz and muscles.csv into `folder`, each atomically."""
    folder = Path(folder)
    doc = analysis_doc(a, length_scale_mm)
    write_atomic(folder / "analysis.json", json_bytes(doc))
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **maps(a, length_scale_mm))
    write_atomic(folder / "maps.npz", buffer.getvalue())
    write_atomic(folder / "muscles.csv", csv_bytes(csv_rows(a)))
    return doc


# --- comparing people -------------------------------------------------------------------------


def bootstrap_interval(
    values: np.ndarray, samples: int = BOOTSTRAP_SAMPLES, seed: int = 0
) -> tuple[float, float]:
    """The 95% percentile-bootstrap interval of the mean of `values`, over resamples of the
    region's vertices (seeded: the same interval every run). For 0/1 values (a quadrant's
    membership) a resample's mean is a binomial count over n, drawn as such."""
    values = np.asarray(values, float)
    n = len(values)
    if n == 0:
        return (0.0, 0.0)
    rng = np.random.default_rng(seed)
    if np.all((values == 0) | (values == 1)):
        means = rng.binomial(n, values.mean(), size=samples) / n
    else:
        chunk = max(1, 2_000_000 // n)
        means = np.concatenate(
            [
                values[rng.integers(0, n, size=(min(chunk, samples - k), n))].mean(axis=1)
                for k in range(0, samples, chunk)
            ]
        )
    lo, hi = np.percentile(means, [2.5, 97.5])
    return float(lo), float(hi)


def compare(analyses: list[ExpressionAnalysis]) -> dict:
    """People side by side, per expression and region: mean lengths and quadrant shares with
    95% bootstrap intervals over the region's vertices, the pairwise cosine similarity of their
    motion fields, and sentences that state what the figures show."""
    by_expression: dict[str, list[ExpressionAnalysis]] = {}
    for a in analyses:
        by_expression.setdefault(a.expression or "expression", []).append(a)
    out: dict = {"expressions": {}, "conclusions": []}
    for expression, group in sorted(by_expression.items()):
        regions = [r for r in group[0].regions if all(r in g.regions for g in group)]
        doc = {}
        for region in regions:
            people = {}
            for a in group:
                m = a.regions[region]
                entry = {}
                for plane, side in PLANES.items():
                    p = getattr(a.per_vertex, side)
                    lengths = np.asarray(p.length_absolute)[m]
                    bits = np.asarray(p.quadrant_bits)[m]
                    quadrants = {}
                    for k, q in enumerate(QUADRANT_NAMES[:4]):
                        inside = (bits >> k) & 1
                        quadrants[q] = {
                            "share": float(inside.mean()) if len(inside) else 0.0,
                            "ci95": bootstrap_interval(inside, seed=k),
                        }
                    still = (bits == 0).astype(float)
                    quadrants["still"] = {
                        "share": float(still.mean()) if len(still) else 0.0,
                        "ci95": bootstrap_interval(still, seed=4),
                    }
                    entry[plane] = {
                        "mean_absolute_mm": float(lengths.mean()) if len(lengths) else 0.0,
                        "mean_absolute_ci95": bootstrap_interval(lengths),
                        "quadrants": quadrants,
                    }
                people[a.person or "?"] = entry
            similarity = {}
            for i, a in enumerate(group):
                for b in group[i + 1 :]:
                    m = a.regions[region]
                    u, v = a.motion[m].ravel(), b.motion[m].ravel()
                    nu, nv = np.linalg.norm(u), np.linalg.norm(v)
                    similarity[f"{a.person}~{b.person}"] = (
                        float(u @ v / (nu * nv)) if nu and nv else None
                    )
            doc[region] = {"people": people, "cosine_similarity": similarity}
        out["expressions"][expression] = doc
        out["conclusions"] += _conclusions(expression, doc)
    return out


def _conclusions(expression: str, doc: dict) -> list[str]:
    """What the figures say, in words, only where the intervals do not overlap."""
    lines = []
    for region, entry in doc.items():
        people = entry["people"]
        for plane in PLANES:
            # The dominant quadrant, over everyone.
            shares = {
                q: np.mean([p[plane]["quadrants"][q]["share"] for p in people.values()])
                for q in QUADRANT_NAMES[:4]
            }
            top = max(shares, key=shares.get)
            lines.append(
                f"{expression}, {region}, {plane}: most motion vectors lie in {top} "
                f"({shares[top]:.2f} of the vertices on average)"
            )
        if len(people) > 1:
            means = {name: p["xy"]["mean_absolute_mm"] for name, p in people.items()}
            least = min(means, key=means.get)
            others = [p for n, p in people.items() if n != least]
            separated = all(
                people[least]["xy"]["mean_absolute_ci95"][1] < o["xy"]["mean_absolute_ci95"][0]
                for o in others
            )
            lines.append(
                f"{expression}, {region}: {least}'s moves least on the front plane "
                f"({means[least]:.2f} mm mean)"
                + (
                    ", clearly (the 95% intervals do not overlap)"
                    if separated
                    else ", within the noise of the others (the 95% intervals overlap)"
                )
            )
    return lines


def comparison_rows(comparison: dict) -> list[tuple]:
    rows = []
    for expression, doc in comparison["expressions"].items():
        for region, entry in doc.items():
            for person, p in entry["people"].items():
                for plane in PLANES:
                    e = p[plane]
                    lo, hi = e["mean_absolute_ci95"]
                    rows.append(
                        (
                            person,
                            expression,
                            region,
                            plane,
                            "mean_absolute_mm",
                            e["mean_absolute_mm"],
                            lo,
                            hi,
                        )
                    )
                    for q, s in e["quadrants"].items():
                        rows.append(
                            (
                                person,
                                expression,
                                region,
                                plane,
                                f"quadrant_{q}",
                                s["share"],
                                *s["ci95"],
                            )
                        )
            for pair, value in entry["cosine_similarity"].items():
                rows.append(
                    (pair, expression, region, "3d", "cosine_similarity", value, None, None)
                )
    return rows


def comparison_csv(comparison: dict) -> bytes:
    buffer = io.StringIO()
    w = csv.writer(buffer, lineterminator="\n")
    w.writerow(
        ("person", "expression", "region", "plane", "statistic", "value", "ci95_low", "ci95_high")
    )
    for r in comparison_rows(comparison):
        w.writerow(["" if x is None else (f"{x:.6g}" if isinstance(x, float) else x) for x in r])
    return buffer.getvalue().encode()
