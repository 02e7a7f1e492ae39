"""Figure sheets after the thesis's figures 4.5-4.10 (quadrants, orientation, absolute, vertical
and horizontal length, on the front and the side plane) and 4.12-4.26 (the same cropped to each
muscle): people by rows, expressions by columns, each face in a front and two side views, with
the legend (the orientation colour wheel of fig. 4.6, the length scale in mm, the quadrants).

The heads are rendered by Blender in the background (Workbench, the add-on's render_sheets.py),
once for all sheets; the titles and legends are drawn around the renders with matplotlib. Used by
the database batch and by ``tools/figure_analysis.py``.
"""

from __future__ import annotations

import json
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from .analysis import (
    FACE_REGION,
    MUSCLES,
    QUADRANT_COLOURS,
    STILL_COLOUR,
    ExpressionAnalysis,
    head_pose,
    length_colours,
    length_scale,
    maps,
    orientation_colours,
    region_colours,
)
from .background import run_blender
from .errors import InputError
from .outputs import write_atomic

VIEWS = ("front", "left", "right")
KINDS = [
    ("quadrants", "quadrants"),
    ("orientation", "orientation"),
    ("length_absolute", "absolute length"),
    ("length_vertical", "vertical length"),
    ("length_horizontal", "horizontal length"),
]
PLANE_NAMES = {"xy": "front plane (x, y)", "yz": "side plane (z, y)"}
RENDER_SCRIPT = Path(__file__).resolve().parents[1] / "render_sheets.py"


def can_render() -> str | None:
    """Why sheets cannot be rendered here (no Blender, no matplotlib), or None when they can."""
    import importlib.util

    if importlib.util.find_spec("matplotlib") is None:
        return "matplotlib is not installed for this Python"
    if shutil.which("blender") is None:
        return "Blender is not on PATH"
    if not RENDER_SCRIPT.is_file():
        return f"the render script {RENDER_SCRIPT} is missing"
    return None


def neutral_in_template_axes(vertices: np.ndarray, template, meta: dict) -> np.ndarray:
    """A fitted neutral centred and turned into the template's axes, in mm, for rendering."""
    pose = head_pose(vertices, template, meta)
    return (vertices - vertices.mean(axis=0)) @ pose.rotation.T * pose.mm_per_unit


def sheet_names(muscles: bool = True) -> list[tuple[str, str | None, str, str, str]]:
    """(stem, muscle or None, map key, map name, plane) of every sheet."""
    out = []
    regions = [("face", None)] + ([(m, m) for m in MUSCLES] if muscles else [])
    for region, muscle in regions:
        for key, name in KINDS:
            for plane in ("xy", "yz"):
                if muscle and (plane == "yz" or key in ("length_vertical", "length_horizontal")):
                    continue  # per muscle: quadrants, orientation and length, front plane
                out.append((f"{region}_{key}_{plane}", muscle, key, name, plane))
    return out


def sheet_colours(
    a: ExpressionAnalysis | None, colours: dict | None, key: str, plane: str, muscle, n: int
) -> np.ndarray:
    """One head's colours (n,3) on a sheet: map `key` on `plane` of the analysis `a` (its
    `colours` as analysis.maps makes them) over the region analysed, the muscle's or the
    face's, and pale grey elsewhere (analysis.region_colours), all of it for a person without
    the expression."""
    region = muscle if muscle else FACE_REGION
    if a is None or region not in a.regions:
        return region_colours(np.zeros((n, 3)), None)
    return region_colours(colours[f"colour_{key}_{plane}"], a.regions[region])


def render_sheets(
    analyses: dict[tuple[str, str], ExpressionAnalysis],
    neutrals: dict[str, np.ndarray],
    template,
    out: Path,
    *,
    muscles: bool = True,
    only: list[str] | None = None,
    length_scale_mm: float | None = None,
) -> dict:
    """Renders the sheets of `analyses` ((person, expression) -> analysis) on the people's
    `neutrals` (person -> vertices in template axes, mm) into `out`/STEM.png, each written
    atomically. Returns what was made and how long each part took."""
    why = can_render()
    if why is not None:
        raise InputError(f"the figure sheets cannot be rendered: {why}")
    if not analyses:
        raise InputError("no analysed expression to draw")
    t0 = time.perf_counter()
    people = sorted(neutrals)
    expressions = sorted({e for _, e in analyses})
    scale = length_scale(list(analyses.values()), length_scale_mm)
    level = next(iter(analyses.values())).level
    face = template.at(level).region("analysis")
    faces = np.asarray(template.at(level).subdivision.refined_faces)
    faces = faces[face[faces].all(axis=1)]
    out = Path(out)
    colour_maps = {k: maps(a, scale) for k, a in analyses.items()}
    made = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        np.save(tmp / "faces.npy", faces)
        spec = {"meshes": [], "panels": [], "sheets": [], "cell_width": 260}
        for person in people:
            np.save(tmp / f"{person}.npy", neutrals[person])
            spec["meshes"].append(
                {"vertices": str(tmp / f"{person}.npy"), "faces": str(tmp / "faces.npy")}
            )
        cells = []
        for r, person in enumerate(people):
            for c, e in enumerate(expressions):
                for k, view in enumerate(VIEWS):
                    spec["panels"].append(
                        {"mesh": r, "view": view, "row": r, "col": c * len(VIEWS) + k}
                    )
                    cells.append((person, e))
        sheets = []
        for stem, muscle, key, name, plane in sheet_names(muscles):
            if only and stem not in only:
                continue
            paths = []
            for i, cell in enumerate(cells):
                a = analyses.get(cell)
                colours = None if a is None else colour_maps[cell]
                rgb = sheet_colours(a, colours, key, plane, muscle, len(face))
                p = tmp / f"c_{stem}_{i}.npy"
                np.save(p, rgb)
                paths.append(str(p))
            spec["sheets"].append({"out": str(tmp / f"{stem}.png"), "colours": paths})
            legend = (
                "wheel" if key == "orientation" else ("quadrants" if key == "quadrants" else "bar")
            )
            where = "the face" if muscle is None else muscle.replace("_", " ")
            sheets.append(
                (
                    stem,
                    f"{name.capitalize()} of the motion on the {PLANE_NAMES[plane]}, {where}",
                    legend,
                )
            )
        (tmp / "spec.json").write_text(json.dumps(spec))
        t1 = time.perf_counter()
        run_blender("--python", RENDER_SCRIPT, "--", tmp / "spec.json")
        t2 = time.perf_counter()
        for stem, title, legend in sheets:
            composed = tmp / f"{stem}_sheet.png"
            compose(tmp / f"{stem}.png", composed, people, expressions, title, legend, scale)
            write_atomic(out / f"{stem}.png", composed.read_bytes())
            made.append(f"{stem}.png")
    t3 = time.perf_counter()
    return {
        "sheets": made,
        "people": len(people),
        "expressions": len(expressions),
        "views": len(VIEWS),
        "length_scale_mm": scale,
        "seconds": {
            "analysis": round(t1 - t0, 2),
            "render": round(t2 - t1, 2),
            "compose": round(t3 - t2, 2),
            "total": round(t3 - t0, 2),
        },
    }


def compose(render: Path, out: Path, people, expressions, title, legend, scale_mm):
    """The rendered grid with its column and row labels, title and legend, as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    image = plt.imread(render)
    h, w = image.shape[:2]
    fig = plt.figure(figsize=(w / 100 + 1.2, h / 100 + 1.9), dpi=100)
    ax = fig.add_axes(
        [
            1.0 / (w / 100 + 1.2),
            1.3 / (h / 100 + 1.9),
            w / 100 / (w / 100 + 1.2),
            h / 100 / (h / 100 + 1.9),
        ]
    )
    ax.imshow(image)
    ax.set_axis_off()
    cols = len(expressions) * len(VIEWS)
    for c in range(cols):
        e, v = expressions[c // len(VIEWS)], VIEWS[c % len(VIEWS)]
        label = f"{e.replace('_', ' ')}\n{v}" if v == "front" else v
        ax.text((c + 0.5) * w / cols, -8, label, ha="center", va="bottom", fontsize=9)
    for r, person in enumerate(people):
        ax.text(-10, (r + 0.5) * h / len(people), person, ha="right", va="center", fontsize=11)
    fig.suptitle(title, fontsize=11, y=0.995)
    # The legend, bottom left.
    lg = fig.add_axes(
        [0.03, 0.06, 0.16, 0.9 / (h / 100 + 1.9)], projection="polar" if legend == "wheel" else None
    )
    if legend == "wheel":
        theta = np.radians(np.arange(0, 360, 2))
        lg.bar(
            theta,
            np.ones_like(theta),
            width=np.radians(2.2),
            color=orientation_colours(np.degrees(theta)),
            bottom=0.4,
        )
        lg.set_yticklabels([])
        lg.set_xticks(np.radians([0, 90, 180, 270]))
        lg.tick_params(labelsize=7, pad=-2)
        lg.set_title("orientation", fontsize=8)
    elif legend == "bar":
        x = np.linspace(0, 1, 200)
        lg.imshow(length_colours(x, 1.0)[None, :, :], aspect="auto", extent=(0, scale_mm, 0, 1))
        lg.set_yticks([])
        lg.set_xlabel(f"mm (red: {scale_mm:.1f} mm and above)", fontsize=8)
        lg.tick_params(labelsize=7)
    else:
        names = ["Q1", "Q2", "Q3", "Q4", "still"]
        colours = [QUADRANT_COLOURS[k] for k in (1, 2, 3, 4)] + [STILL_COLOUR]
        for k, (n, c) in enumerate(zip(names, colours)):
            lg.add_patch(matplotlib.patches.Rectangle((k * 1.1, 0), 1, 1, color=c))
            lg.text(k * 1.1 + 0.5, -0.15, n, ha="center", va="top", fontsize=8)
        lg.set_xlim(-0.1, 5.6)
        lg.set_ylim(-0.8, 1.1)
        lg.set_axis_off()
    fig.text(
        0.03,
        0.012,
        "pale grey: not analysed (outside the region, or skin no scan sees)",
        fontsize=8,
        color="0.3",
    )
    fig.savefig(out, dpi=100)
    plt.close(fig)
