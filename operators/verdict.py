"""The verdict on a fit, from its own report: is the head it wrote believable?

A fit always ends with a head, even from three landmarks on a sphere. Whether that head is any
good shows in the report's own figures: how far it lies from the landmarks the user placed, how
much of the face found the scan under it, how far the scan is from it, whether triangles turned
over, whether the head is of a human size, and (for a neutral) whether the morphable model had to
pull many expressions to explain it. Each test here compares one figure with a limit; a fit that
passes every test is a success, one that fails any is poor, and the reasons say what is wrong
and what to do.

The command line, the batch and the Blender add-on all call ``judge`` on the same report, so
they give the same verdict (the command line's exit status 3, Blender's WARNING).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: Limits, each in template millimetres unless said otherwise. Picking noise on a face is about
#: a millimetre; a head whose own landmarks lie three times that from the picks was pulled off
#: them (by the model's prior, a wrong pick, or a scan that is not this face).
LANDMARK_MEDIAN_MM = 3.0
#: The scanned face: the fraction of the face that found scan within the search radius, and the
#: distances of the scan to the head, where the scan lies over the face.
MIN_FACE_COVERED = 0.5
SCAN_TO_FIT_MEDIAN_MM = 1.5
FIT_TO_SCAN_MEDIAN_MM = 1.0
#: Triangles turned over, as a fraction of the head's triangles.
MAX_FLIPPED_FRACTION = 0.001
#: The person's size against the template's (registration scale over the declared unit, or the
#: model's scale); adult heads differ by far less.
SIZE_RANGE = (0.7, 1.4)
#: On a neutral, the model's expressions: this many at half strength or more means the model
#: explained the shape by expressions, not by the person.
NEUTRAL_EXPRESSIONS_LIMIT = 10
NEUTRAL_EXPRESSION_STRENGTH = 0.5


@dataclass
class Verdict:
    ok: bool
    problems: list[str] = field(default_factory=list)  #: what is wrong, and what to do
    figures: dict = field(default_factory=dict)  #: the figures the tests looked at
    summary: str = ""  #: one line for a person

    def as_dict(self) -> dict:
        return {
            "ok": self.ok,
            "summary": self.summary,
            "problems": list(self.problems),
            "figures": dict(self.figures),
        }


def judge(report: dict, *, expression: str | None = None) -> Verdict:
    """The verdict on a fit report (``report.fit_report``). `expression` is what the scan
    shows ("neutral", "big_smile", ...; None when unknown), as the head's record says."""
    problems: list[str] = []
    figures: dict = {}
    landmarks = report.get("landmarks") or []
    final = np.array(
        [
            row["final_mm"]
            for row in landmarks
            if not row.get("outlier") and row.get("final_mm") is not None
        ],
        float,
    )
    used = len(report.get("landmarks_used") or [])
    figures["landmarks"] = used
    if len(final):
        figures["landmark_median_mm"] = float(np.median(final))
        figures["landmark_p90_mm"] = float(np.percentile(final, 90))
        if figures["landmark_median_mm"] > LANDMARK_MEDIAN_MM:
            problems.append(
                f"the fitted head lies {figures['landmark_median_mm']:.1f} mm (median) from the "
                f"{len(final)} landmarks, more than {LANDMARK_MEDIAN_MM:g} mm: check the picks "
                "(or place more, spread over the face), and that the scan is this person's face"
            )

    q = report.get("quality")
    if q:
        out = report.get("output") or {}
        covered_n = (q.get("fit_to_scan") or {}).get("count", 0)
        missing = q.get("fit_to_scan_without_scan_nearby", 0)
        covered = covered_n / max(1, covered_n + missing)
        figures["face_covered"] = covered
        if covered < MIN_FACE_COVERED:
            problems.append(
                f"only {100 * covered:.0f}% of the face found the scan under it: the "
                "scan does not show this face, or the landmarks place it elsewhere"
            )
        s2f = q.get("scan_to_fit")
        if s2f:
            figures["scan_to_fit_median_mm"] = s2f["median"]
            if s2f["median"] > SCAN_TO_FIT_MEDIAN_MM:
                problems.append(
                    f"the scan lies {s2f['median']:.1f} mm (median) from the fitted "
                    f"face, more than {SCAN_TO_FIT_MEDIAN_MM:g} mm: the head did not "
                    "reach the scan's shape"
                )
        elif covered_n:
            problems.append(
                "no part of the scan lies over the fitted face: the scan is not a "
                "face, or the landmarks are not on it"
            )
        f2s = q.get("fit_to_scan")
        if f2s:
            # The median, not a high percentile: the face's vertices over the scan's holes
            # (eyes, nostrils) lie far from it however good the fit is.
            figures["fit_to_scan_median_mm"] = f2s["median"]
            figures["fit_to_scan_p95_mm"] = f2s["p95"]
            if f2s["median"] > FIT_TO_SCAN_MEDIAN_MM:
                problems.append(
                    f"the fitted face lies {f2s['median']:.1f} mm (median) off the "
                    f"scan, more than {FIT_TO_SCAN_MEDIAN_MM:g} mm"
                )
        flipped = int(q.get("flipped_triangles", 0))
        faces = int(out.get("faces") or 0)
        figures["flipped_triangles"] = flipped
        if faces and flipped > MAX_FLIPPED_FRACTION * faces:
            problems.append(f"{flipped} triangles are turned over: the head folds")

    reg = report.get("registration") or {}
    size = _size_ratio(report)
    if size is not None:
        figures["size_vs_template"] = size
        lo, hi = SIZE_RANGE
        if not lo <= size <= hi:
            problems.append(
                f"the head comes out {size:.2f} times the template's size, outside "
                f"[{lo:g}, {hi:g}]: the landmarks' unit or placement is wrong"
            )
    for w in reg.get("warnings") or []:
        figures.setdefault("registration_warnings", []).append(w)

    model = report.get("model") or {}
    if expression == "neutral" and model.get("expressions"):
        strong = sorted(
            k for k, v in model["expressions"].items() if v >= NEUTRAL_EXPRESSION_STRENGTH
        )
        figures["neutral_expressions_at_half"] = len(strong)
        if len(strong) >= NEUTRAL_EXPRESSIONS_LIMIT:
            problems.append(
                f"on what is said to be a neutral face the model needed {len(strong)} "
                f"expression shapes at half strength or more ({', '.join(strong[:5])}, "
                "...): the head's pose or the landmarks are wrong, or the face is not "
                "neutral"
            )

    ok = not problems
    parts = []
    if "scan_to_fit_median_mm" in figures:
        parts.append(f"scan to head median {figures['scan_to_fit_median_mm']:.2f} mm")
    if "fit_to_scan_median_mm" in figures:
        parts.append(f"head to scan median {figures['fit_to_scan_median_mm']:.2f} mm")
    if "landmark_median_mm" in figures:
        parts.append(f"{used} landmarks, median {figures['landmark_median_mm']:.2f} mm")
    figures_text = "; ".join(parts)
    summary = (
        f"fitted well: {figures_text}"
        if ok
        else f"fitted, but badly: {problems[0]}"
        + (f" (and {len(problems) - 1} more)" if len(problems) > 1 else "")
    )
    return Verdict(ok, problems, figures, summary)


def _size_ratio(report: dict) -> float | None:
    """The person's size over the template's, where the landmarks' unit is declared: the
    declared millimetres per unit over the registration's (which sizes the person to the
    template). None where the unit is unknown."""
    reg = report.get("registration") or {}
    from .landmarks import UNITS_TO_MM

    units = reg.get("declared_units")
    if units in UNITS_TO_MM and reg.get("scale_mm_per_scan_unit"):
        return UNITS_TO_MM[units] / reg["scale_mm_per_scan_unit"]
    return None
