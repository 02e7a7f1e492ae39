"""Runs the Blender test tier with pytest inside Blender, after enabling the add-on the way a user
does (addon_utils, from a scripts folder that holds it).

    BLENDER_USER_SCRIPTS=build/blender_scripts \\
        blender -b --factory-startup -noaudio --python-exit-code 1 \\
        --python tests/blender/run_in_blender.py -- [pytest arguments]

The same file runs under the bpy module (``python tests/blender/run_in_blender.py ...``). With a
window (Blender started without -b, e.g. under Xvfb), it waits for the event loop and runs the
tests marked ``window`` (undo needs a window) inside that window's context.
"""

import os
import sys
from pathlib import Path

import bpy

# isort: split
# (under the bpy module, addon_utils can be imported only once bpy is)
import addon_utils

HERE = Path(__file__).resolve().parent
argv = sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else sys.argv[1:]


def _fail(message):
    print(f"run_in_blender: {message}", file=sys.stderr, flush=True)
    os._exit(1)


def _enable_addon():
    errors = []
    mod = addon_utils.enable("mimic", default_set=True, handle_error=lambda e: errors.append(e))
    if mod is None or errors or not hasattr(bpy.types.Scene, "mimic"):
        _fail(
            f"the Mimic add-on did not enable ({errors[0] if errors else 'not found'}); "
            f"scripts path {bpy.utils.script_path_user()}"
        )
    if not hasattr(mod, "operators") or not hasattr(mod.operators, "_native"):
        _fail("the add-on enabled but its native module did not load")
    return mod


def _run_pytest(extra):
    import pytest

    sys.path.insert(0, str(HERE))
    return pytest.main([str(HERE), "-p", "no:cacheprovider", *extra, *argv])


def main():
    mod = _enable_addon()
    print(
        f"run_in_blender: Blender {bpy.app.version_string}, Python {sys.version.split()[0]}, "
        f"add-on {mod.__file__}",
        flush=True,
    )
    windowed = not bpy.app.background and bpy.context.window_manager.windows
    if not windowed:
        sys.exit(_run_pytest(["-m", "not window"]))

    def in_window():
        with bpy.context.temp_override(window=bpy.context.window_manager.windows[0]):
            code = _run_pytest(["-m", "window"])
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(int(code))

    bpy.app.timers.register(in_window, first_interval=0.5)


main()
