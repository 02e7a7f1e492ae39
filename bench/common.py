"""Shared helpers for the benchmarks: timing by medians, and a plain-text table."""

import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BUILD = Path(os.environ.get("MIMIC_BUILD_DIR", ROOT / "build"))
SHARED = Path(os.environ.get("MIMIC_SHARED_DATA", ROOT.parent / "shared" / "data"))
sys.path.insert(0, str(BUILD))


def median_ms(fn, runs=15, warmup=2):
    """Median wall time of fn() over `runs` calls, in ms, after `warmup` calls."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(times), runs


def table(rows, headers):
    """rows: list of tuples. Floats print with 2 decimals."""

    def fmt(x):
        return f"{x:.2f}" if isinstance(x, float) else str(x)

    cells = [[fmt(c) for c in r] for r in rows]
    widths = [max(len(h), *(len(r[i]) for r in cells)) for i, h in enumerate(headers)]
    line = "  ".join(h.ljust(w) for h, w in zip(headers, widths))
    out = [line, "  ".join("-" * w for w in widths)]
    out += [
        "  ".join(c.rjust(w) if i else c.ljust(w) for i, (c, w) in enumerate(zip(r, widths)))
        for r in cells
    ]
    return "\n".join(out)


#: Chapter 4's checks of a fitted expression against its true motion (docs/analysis.md): every
#: region and plane whose true median in-plane motion is at least MOVING_MM, its quadrant shares
#: within SHARE_MARK and its mean length within LENGTH_MARK of the true one (or LENGTH_FLOOR mm).
SHARE_MARK, LENGTH_MARK, LENGTH_FLOOR, MOVING_MM = 0.10, 0.15, 0.3, 1.0


def region_checks(got, want, **labels) -> list:
    """One row per region and plane that moves (in `want`, the true motion's analysis): how the
    fitted expression's analysis `got` agrees with it, and whether the check holds."""
    import numpy as np

    rows = []
    for region, w in want.statistics.items():
        for plane in ("front", "side"):
            wp, gp = getattr(w, plane), getattr(got.statistics[region], plane)
            if wp.absolute.median < MOVING_MM:
                continue
            share = float(np.abs(np.subtract(gp.quadrants, wp.quadrants)).max())
            allowed = max(LENGTH_MARK * wp.absolute.mean, LENGTH_FLOOR)
            rows.append(
                {
                    **labels,
                    "region": region,
                    "plane": plane,
                    "share_diff": share,
                    "length_true": wp.absolute.mean,
                    "length_fitted": gp.absolute.mean,
                    "ok": share <= SHARE_MARK
                    and abs(gp.absolute.mean - wp.absolute.mean) <= allowed,
                }
            )
    return rows
