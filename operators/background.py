"""Blender in the background, run from another Python: the benchmarks' peers, the figures and
the tests use it. No bpy here; Blender is a separate process."""

import os
import subprocess
import sys


def blender_environment() -> dict:
    """This process's environment, with the folder of the running interpreter taken off PATH:
    Blender would otherwise take its Python (without the system's numpy) from a pyenv or venv
    python3 found there."""
    env = dict(os.environ)
    own = os.path.realpath(os.path.dirname(sys.executable))
    env["PATH"] = os.pathsep.join(
        p
        for p in env.get("PATH", "").split(os.pathsep)
        if os.path.realpath(p) != own or own == "/usr/bin"
    )
    return env


def run_blender(*args, timeout=None, check=True, exit_code=True) -> subprocess.CompletedProcess:
    """`blender -b --factory-startup -noaudio [--python-exit-code 1] ARGS`, output captured as
    text. With `check`, a failure raises RuntimeError with the end of Blender's output, so that
    a script's traceback is not lost."""
    cmd = ["blender", "-b", "--factory-startup", "-noaudio"]
    if exit_code:
        cmd += ["--python-exit-code", "1"]
    r = subprocess.run(
        cmd + [str(a) for a in args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=blender_environment(),
    )
    if check and r.returncode != 0:
        tail = "\n".join((r.stdout + r.stderr).strip().splitlines()[-25:])
        raise RuntimeError(
            f"blender exited with {r.returncode}: {' '.join(cmd + list(map(str, args)))}"
            f"\n{tail}"
        )
    return r
