"""How many threads the core may use: the cores that no other Mimic process is using.

Several fits started at once (a shell loop with ``&``, a process pool, a render farm's slots)
would each start one OpenMP thread per core and then fight over them: busy-waiting threads of one
process keep the others' from running. Instead each process claims cores, one lock file per core
in a folder every Mimic process of this user shares, with ``flock`` (which the kernel releases
when the process ends, however it ends), and runs as many threads as it holds, at least one.

Only the command line and the batch runner claim (``claim_cores`` before the core is loaded);
inside Blender the core keeps OpenMP's default. ``OMP_NUM_THREADS``, when set, is obeyed as is.

This module must not import numpy or the core: it runs before they load.
"""

from __future__ import annotations

import os
import tempfile

try:
    import fcntl
except ImportError:  # pragma: no cover - not on POSIX
    fcntl = None

_held: list = []  # the open lock files: closing one gives its core back


def available_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def lock_folder() -> str:
    return os.path.join(tempfile.gettempdir(), f"mimic-cores-{os.getuid()}")


def claim_cores(limit: int | None = None) -> int:
    """Claims up to `limit` (default: all) of this machine's cores that no other Mimic process
    holds, sets OMP_NUM_THREADS to their count (at least 1) unless it is already set, and
    returns the number of threads the core will use."""
    if os.environ.get("OMP_NUM_THREADS"):
        return max(1, int(os.environ["OMP_NUM_THREADS"]))
    cores = available_cores()
    want = cores if limit is None else max(1, min(cores, limit))
    got = 0
    if fcntl is not None:
        folder = lock_folder()
        try:
            os.makedirs(folder, mode=0o700, exist_ok=True)
            for k in range(cores):
                if got == want:
                    break
                f = open(os.path.join(folder, f"core-{k}.lock"), "a+")
                try:
                    fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
                except OSError:
                    f.close()
                    continue
                _held.append(f)
                got += 1
        except OSError:
            got = want  # no shared folder to coordinate through: behave as before
    threads = max(1, got)
    os.environ["OMP_NUM_THREADS"] = str(threads)
    return threads
