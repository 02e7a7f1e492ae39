"""The add-on package itself, without Blender: it imports in plain Python, and refuses to register
with a plain message when the native module is missing or the Python is wrong."""

import shutil
import subprocess
import sys

import pytest
from conftest import BUILD

import mimic


def test_package_imports_without_bpy():
    assert "bpy" not in sys.modules
    assert mimic.bl_info["blender"] == (3, 4, 0)
    assert (BUILD / "mimic" / "blender_manifest.toml").read_text().count('id = "mimic"') == 1


def test_wrong_python_is_refused_plainly(monkeypatch):
    monkeypatch.setattr(mimic, "REQUIRED_PYTHON", (3, 10))
    with pytest.raises(
        RuntimeError, match=r"built for Python 3.10, but this Blender runs Python 3.11"
    ):
        mimic._check_runtime()


def test_missing_native_module_is_refused_plainly(tmp_path):
    shutil.copytree(
        BUILD / "mimic",
        tmp_path / "mimic",
        ignore=shutil.ignore_patterns("_core*.so", "__pycache__"),
    )
    code = "import mimic; mimic._check_runtime()"
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode != 0
    assert "native module is missing" in r.stderr and "./setup.sh" in r.stderr
