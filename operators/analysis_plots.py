"""Plots the thesis lacks and a reader wants: an orientation rose per muscle (a polar histogram of
the front plane's orientations, one outline per person) and a bar chart of the mean lengths per
person per muscle with their 95% intervals. Drawn with matplotlib, without a display."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from .analysis import MUSCLES, PLANES, ExpressionAnalysis
from .errors import InputError
from .outputs import write_atomic


def _pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise InputError(
            "the plots need matplotlib (Debian: python3-matplotlib); leave them out "
            "with --no-figures"
        ) from None
    return plt


def _finish(plt, fig, title: str, path) -> Path:
    """The figure titled, written atomically as a PNG at `path`, and closed."""
    fig.suptitle(title, fontsize=10)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    path = Path(path)
    write_atomic(path, buffer.getvalue())
    return path


def rose(analyses: list[ExpressionAnalysis], path: Path, plane: str = "xy") -> Path:
    """One polar histogram per muscle (both sides apart), each person an outline."""
    plt = _pyplot()
    side = PLANES[plane]
    regions = [f"{m}_{s}" for m in MUSCLES for s in "LR" if f"{m}_{s}" in analyses[0].statistics]
    cols = 4
    rows = -(-len(regions) // cols)
    fig = plt.figure(figsize=(3.4 * cols, 3.6 * rows))
    fig.subplots_adjust(wspace=0.45, hspace=0.55)
    edges = np.radians(np.arange(0, 361, 30))
    centres = (edges[:-1] + edges[1:]) / 2
    for k, region in enumerate(regions):
        ax = fig.add_subplot(rows, cols, k + 1, projection="polar")
        for j, a in enumerate(analyses):
            h = np.asarray(getattr(a.statistics[region], side).orientation_histogram)
            ax.bar(
                centres,
                h,
                width=np.radians(30),
                fill=False,
                linewidth=1.6,
                edgecolor=f"C{j}",
                label=f"{a.person} {a.expression}",
            )
        for angle in (0, 90, 180, 270):
            ax.axvline(np.radians(angle), color="0.8", linewidth=0.6)
        ax.set_title(region.replace("_", " "), fontsize=9, pad=12)
        ax.set_yticklabels([])
        ax.set_xticks(np.radians([0, 90, 180, 270]))
        ax.tick_params(labelsize=7, pad=1)
    handles, labels = fig.axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(6, len(labels)), fontsize=8)
    return _finish(
        plt,
        fig,
        f"Orientation of the motion on the {side} plane ({plane}): share of each "
        "muscle's moving vertices per 30 degrees; 0 = toward the face's left, 90 = up",
        path,
    )


def lengths(comparison: dict, path: Path, expression: str) -> Path:
    """Mean absolute length on both planes per muscle, a bar per person, with 95% intervals."""
    plt = _pyplot()
    doc = comparison["expressions"][expression]
    regions = [m for m in ("analysis", *MUSCLES) if m in doc]
    people = list(doc[regions[0]]["people"])
    fig, axes = plt.subplots(1, 2, figsize=(12, 3.8), sharey=True)
    width = 0.8 / max(1, len(people))
    for ax, plane in zip(axes, PLANES):
        for k, person in enumerate(people):
            means = np.array([doc[r]["people"][person][plane]["mean_absolute_mm"] for r in regions])
            ci = np.array([doc[r]["people"][person][plane]["mean_absolute_ci95"] for r in regions])
            x = np.arange(len(regions)) + (k - (len(people) - 1) / 2) * width
            ax.bar(
                x, means, width, yerr=[means - ci[:, 0], ci[:, 1] - means], capsize=2, label=person
            )
        ax.set_xticks(np.arange(len(regions)))
        ax.set_xticklabels([r.replace("_", "\n") for r in regions], fontsize=8)
        ax.set_title(f"{PLANES[plane]} plane ({plane})", fontsize=10)
        ax.grid(axis="y", color="0.9")
    axes[0].set_ylabel("mean absolute length (mm)")
    axes[1].legend(fontsize=8)
    return _finish(
        plt,
        fig,
        f"{expression.replace('_', ' ')}: how far each muscle's skin moves, per person "
        "(bars: 95% bootstrap intervals over the region's vertices)",
        path,
    )
