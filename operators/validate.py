"""Input checks for the pipeline: each public function validates once, here, and the core is then
handed float64 / int32 C-contiguous arrays (anything else would be copied again at the binding).

Every check raises ``ValueError`` whose message names the argument and says what it got, e.g.
``ValueError("`faces` should have shape (F,3), shape is (10, 4)")``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import numpy as np

from .errors import InputError

#: The largest coordinate the core handles (its kMaxCoordinate): far beyond any scan in any unit.
MAX_COORDINATE = 1e9


def points(name: str, value, *, rows: int | None = None, min_rows: int = 1) -> np.ndarray:
    """(N,3) finite float64 no larger in magnitude than MAX_COORDINATE, C-contiguous."""
    a = _array(name, value, np.float64)
    if a.ndim != 2 or a.shape[1] != 3:
        raise InputError(f"`{name}` should have shape (N,3), shape is {a.shape}")
    if rows is not None and a.shape[0] != rows:
        raise InputError(f"`{name}` should have {rows} rows, it has {a.shape[0]}")
    if a.shape[0] < min_rows:
        raise InputError(
            f"`{name}` is empty"
            if a.shape[0] == 0
            else f"`{name}` needs at least {min_rows} rows, it has {a.shape[0]}"
        )
    _finite(name, a)
    big = np.abs(a) > MAX_COORDINATE
    if big.any():
        row = int(np.argwhere(big)[0][0])
        raise InputError(
            f"`{name}` has a coordinate of {a[row][big[row]][0]:.3g} at row {row}, "
            f"beyond the +-{MAX_COORDINATE:.0e} Mimic handles: a stray point, or "
            "a wrong unit"
        )
    return a


def triangles(name: str, value, num_vertices: int) -> np.ndarray:
    """(F,3) int32 vertex indices in [0, num_vertices), C-contiguous."""
    a = np.asarray(value)
    if a.ndim != 2 or a.shape[1] != 3:
        raise InputError(f"`{name}` should have shape (F,3), shape is {a.shape}")
    if a.shape[0] == 0:
        raise InputError(f"`{name}` is empty: the mesh has no triangles")
    if not np.issubdtype(a.dtype, np.integer):
        if not np.issubdtype(a.dtype, np.floating) or not np.all(np.mod(a, 1) == 0):
            raise InputError(f"`{name}` should hold integer vertex indices, dtype is {a.dtype}")
    lo, hi = int(a.min()), int(a.max())
    if lo < 0 or hi >= num_vertices:
        bad = lo if lo < 0 else hi
        raise InputError(f"`{name}` refers to vertex {bad}, outside [0, {num_vertices})")
    return np.ascontiguousarray(a, np.int32)


def corner_uv(name: str, value, num_faces: int) -> np.ndarray:
    """(F,3,2) finite float64 texture coordinates, one per corner of each of `num_faces` faces."""
    a = _array(name, value, np.float64)
    if a.shape != (num_faces, 3, 2):
        raise InputError(f"`{name}` should have shape ({num_faces},3,2), shape is {a.shape}")
    _finite(name, a)
    return a


def vector(name: str, value, length: int, *, nonnegative: bool = False) -> np.ndarray:
    """(length,) finite float64."""
    a = _array(name, value, np.float64)
    if a.shape != (length,):
        raise InputError(f"`{name}` should have shape ({length},), shape is {a.shape}")
    _finite(name, a)
    if nonnegative and np.any(a < 0):
        raise InputError(f"`{name}` should be non-negative, its minimum is {a.min():g}")
    return a


def mask(name: str, value, length: int) -> np.ndarray:
    """(length,) bool."""
    a = np.asarray(value)
    if a.shape != (length,):
        raise InputError(f"`{name}` should have shape ({length},), shape is {a.shape}")
    if a.dtype != np.bool_:
        raise InputError(f"`{name}` should be a boolean mask, dtype is {a.dtype}")
    return a


def matrix4(name: str, value) -> np.ndarray:
    a = _array(name, value, np.float64)
    if a.shape != (4, 4):
        raise InputError(f"`{name}` should have shape (4,4), shape is {a.shape}")
    _finite(name, a)
    return a


def scalar(
    name: str,
    value,
    *,
    positive: bool = False,
    nonnegative: bool = False,
    low: float | None = None,
    high: float | None = None,
) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(f"`{name}` should be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise InputError(f"`{name}` should be finite, got {x}")
    if positive and not x > 0:
        raise InputError(f"`{name}` should be positive, got {x:g}")
    if nonnegative and x < 0:
        raise InputError(f"`{name}` should be non-negative, got {x:g}")
    if (low is not None and x < low) or (high is not None and x > high):
        raise InputError(f"`{name}` should lie in {_interval(low, high)}, got {x:g}")
    return x


def integer(name: str, value, *, low: int | None = None, high: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InputError(f"`{name}` should be an integer, got {value!r}")
    v = int(value)
    if (low is not None and v < low) or (high is not None and v > high):
        raise InputError(f"`{name}` should lie in {_interval(low, high)}, got {v}")
    return v


def choice(name: str, value, choices: Iterable[str]) -> str:
    options = list(choices)
    if value not in options:
        raise InputError(f"`{name}` should be one of {', '.join(options)}; got {value!r}")
    return value


def names(name: str, value: Sequence[str]) -> list[str]:
    out = [str(v) for v in value]
    seen: set[str] = set()
    dup = sorted({v for v in out if v in seen or seen.add(v)})
    if dup:
        raise InputError(f"`{name}` repeats {', '.join(dup)}")
    return out


def numbers(name: str, value, *, ndim: int) -> np.ndarray:
    """A float64 array of `ndim` dimensions, NaN and infinities allowed (they mean something to
    the caller, such as "no scan here")."""
    a = _array(name, value, np.float64)
    if a.ndim != ndim:
        raise InputError(f"`{name}` should have {ndim} dimension(s), shape is {a.shape}")
    return a


def instance(name: str, value, cls, what: str | None = None):
    """`value` itself if it is a `cls`; else InputError naming the argument and what it got."""
    if not isinstance(value, cls):
        raise InputError(
            f"`{name}` should be {what or ('a ' + cls.__name__)}, got " f"{type(value).__name__}"
        )
    return value


def path(name: str, value):
    """A path-like `value` (str or os.PathLike); else InputError naming the argument."""
    import os

    if isinstance(value, (str, os.PathLike)) and str(value):
        return value
    raise InputError(f"`{name}` should be a file path, got {value!r}")


def _interval(low, high) -> str:
    lo = "-inf" if low is None else f"{low:g}"
    hi = "inf" if high is None else f"{high:g}"
    return f"[{lo}, {hi}]"


def _array(name: str, value, dtype) -> np.ndarray:
    if value is None:
        raise InputError(f"`{name}` is missing (None)")
    try:
        return np.ascontiguousarray(value, dtype)
    except (TypeError, ValueError) as e:
        raise InputError(
            f"`{name}` could not be read as {np.dtype(dtype).name} numbers: {e}"
        ) from None


def _finite(name: str, a: np.ndarray) -> None:
    bad = ~np.isfinite(a)
    if bad.any():
        where = np.argwhere(bad)[0]
        at = f"row {where[0]}" if a.ndim == 2 else f"index {where[0]}"
        raise InputError(
            f"`{name}` contains NaN or infinity ({int(bad.sum())} values, first at {at})"
        )
