"""Loads the compiled core, ``_core``, that the build places beside this package."""

from __future__ import annotations

import sys
from pathlib import Path

_HERE = Path(__file__).resolve().parent.parent

try:
    from .. import _core as core  # type: ignore[attr-defined]
except ImportError as e:  # pragma: no cover - exercised only on a broken install
    built = sorted(p.name for p in _HERE.glob("_core*.so"))
    running = f"{sys.implementation.cache_tag} ({sys.version.split()[0]})"
    if built:
        msg = (
            f"Mimic's native module {built[0]} could not be loaded into Python {running}: {e}. "
            "It is built for CPython 3.11; rebuild with ./setup.sh for this interpreter."
        )
    else:
        msg = (
            f"Mimic's native module is missing from {_HERE}; build it with ./setup.sh "
            f"(looked for _core*.so for Python {running})"
        )
    raise ImportError(msg) from e

__all__ = ["core"]
