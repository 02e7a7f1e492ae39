"""Shared set-up for the Python test tiers: the assembled add-on on sys.path, and the data the
repository ships."""

import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BUILD = Path(os.environ.get("MIMIC_BUILD_DIR", ROOT / "build"))
DATA = ROOT / "data"
SCANS = DATA / "scans"
#: simulated people outside the morphable model's span (data/people), named O1, ...
OFF_SPAN = DATA / "people"
PEOPLE = ("S1", "S2", "S3")
EXPRESSIONS = ("neutral", "small_smile", "big_smile")
SCAN_NAMES = tuple(f"{p}_{e}" for p in PEOPLE for e in EXPRESSIONS)

if not (BUILD / "mimic" / "__init__.py").is_file():
    raise RuntimeError(f"the add-on is not assembled in {BUILD}; run ./setup.sh (or cmake --build)")
sys.path.insert(0, str(BUILD))


def run_blender(*args, timeout=300):
    """`blender -b --factory-startup -noaudio ARGS`, captured, whatever its exit status (the
    tests look at it)."""
    from mimic.operators.background import run_blender as run

    return run(*args, timeout=timeout, check=False, exit_code=False)


@pytest.fixture(scope="session")
def template():
    from mimic.operators import load_template

    return load_template()


class ScanData:
    """One shipped scan with its landmarks and truth (data/scans, or data/people for O...)."""

    def __init__(self, name):
        import numpy as np

        from mimic.operators import read_landmarks

        folder = OFF_SPAN if name.startswith("O") else SCANS
        self.name = name
        self.mesh_path = folder / f"{name}.ply.xz"
        self.landmarks_path = folder / f"{name}_landmarks.json"
        self._mesh = None
        self.landmarks = read_landmarks(self.landmarks_path)
        truth = np.load(folder / f"{name}_truth.npz")
        self.truth = truth["skin"].astype(np.float64)
        self.scan_from_model = truth["scan_from_model"]
        #: the expression's motion of the skin, model frame, mm (people of data/people only)
        self.expression_offsets = (
            truth["expression_offsets_mm"].astype(np.float64)
            if "expression_offsets_mm" in truth.files
            else None
        )

    @property
    def mesh(self):
        if self._mesh is None:
            from mimic.operators import read_mesh

            self._mesh = read_mesh(self.mesh_path)
        return self._mesh


_cache = {}


@pytest.fixture(scope="session")
def scan_data():
    """scan_data("S1_neutral") -> ScanData, loaded once per session."""

    def load(name):
        if name not in _cache:
            _cache[name] = ScanData(name)
        return _cache[name]

    return load


_fits = {}


@pytest.fixture(scope="session")
def fitted(scan_data, template):
    """fitted("S1_big_smile", from_neutral=True) -> FitResult, fitted once per session. With
    from_neutral, an expression scan is fitted from the person's own fitted neutral (scan frame),
    as a user fits expressions."""
    from mimic.operators import FitOptions, fit
    from mimic.operators.fit import DEFAULT_METHOD

    def get(name, method=DEFAULT_METHOD, from_neutral=False):
        key = (name, method, from_neutral)
        if key not in _fits:
            neutral = None
            if from_neutral:
                neutral = get(name.split("_")[0] + "_neutral", method).vertices_in("scan")
            s = scan_data(name)
            _fits[key] = fit(
                s.mesh, s.landmarks, template, FitOptions(method=method, neutral=neutral)
            )
        return _fits[key]

    return get
