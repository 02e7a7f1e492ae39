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
