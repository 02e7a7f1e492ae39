"""Files written whole or not at all, and outputs checked before any work starts.

Every file Mimic writes goes to a temporary name in its own folder, is flushed to the disk, and
is then renamed over the real name, which the file system does in one step: a kill, a full disk
or a crash leaves either the old file or the new one, never a truncated one, and no temporary
file is left behind on failure.

``check_outputs`` is called by each command before it reads anything large: an output that is
also an input (or another output), a folder, or a place that cannot be written to is refused
then, with exit status 2, rather than after a minute of fitting.
"""

from __future__ import annotations

import io
import json
import math
import os
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from .errors import InputError, ResourceError, describe_os_error

#: Temporary files start with this, so that a person (or a batch's clean-up) can tell them.
TEMP_PREFIX = ".mimic-tmp-"


def write_atomic(
    path: str | os.PathLike, data: bytes | Callable[[io.BufferedWriter], None]
) -> Path:
    """Writes `data` (bytes, or a function that writes to a binary file) to `path` atomically,
    creating its folder if needed. Raises ResourceError (nothing left behind) when the disk is
    full, the folder is not writable, or the memory runs out."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ResourceError(describe_os_error(e, f"creating the folder {path.parent}")) from e
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=TEMP_PREFIX, suffix=path.suffix, dir=path.parent)
        with os.fdopen(fd, "wb") as f:
            if isinstance(data, (bytes, bytearray, memoryview)):
                f.write(data)
            else:
                data(f)
            f.flush()
            os.fsync(f.fileno())
        # mkstemp makes the file private; give it the permissions a plain open would.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
        tmp = None
    except OSError as e:
        raise ResourceError(describe_os_error(e, f"writing {path}")) from e
    except MemoryError as e:
        raise ResourceError(f"writing {path} failed: out of memory") from e
    finally:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
    return path


def plain(x):
    """`x` with NumPy arrays and scalars turned into Python's, and NaN and infinity into None, as
    JSON has them."""
    if isinstance(x, dict):
        return {k: plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return plain(x.tolist())
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    return x


def json_bytes(doc) -> bytes:
    """`doc` as the JSON Mimic writes: plain, indented, ending in a newline."""
    return (json.dumps(plain(doc), indent=1) + "\n").encode()


def check_outputs(
    outputs: Mapping[str, str | os.PathLike | None],
    inputs: Mapping[str, str | os.PathLike | None] = (),
) -> dict[str, Path]:
    """Checks, before any work, that each named output (say ``{"--out": ..., "--report": ...}``)
    can be written: not a folder, not the same file as any input or as another output, and in a
    folder that exists or can be made and that this process may write to. Returns the outputs
    given (None ones left out) as Paths; raises InputError naming the option otherwise."""
    outs = {k: Path(v) for k, v in outputs.items() if v is not None}
    ins = {k: Path(v) for k, v in dict(inputs).items() if v is not None}
    seen: dict[str, str] = {}
    for name, path in outs.items():
        if path.is_dir():
            raise InputError(f"{name} {path} is a folder; give a file name")
        if path.name in ("", ".", ".."):
            raise InputError(f"{name} {path} has no file name")
        key = _identity(path)
        if key in seen:
            raise InputError(
                f"{name} and {seen[key]} are the same file ({path}); give each "
                "output its own name"
            )
        seen[key] = name
        for in_name, in_path in ins.items():
            if _same_file(path, in_path):
                raise InputError(
                    f"{name} {path} is the input {in_name}: writing it would destroy "
                    "the input; give another output name"
                )
        folder = _nearest_existing(path.parent)
        if not folder.is_dir():
            raise InputError(f"{name} {path}: {folder} is not a folder")
        if not _can_create_in(folder):
            raise InputError(f"{name} {path}: the folder {folder} is not writable")
        if path.exists() and not os.access(path, os.W_OK) and not os.access(path.parent, os.W_OK):
            raise InputError(f"{name} {path} exists and cannot be replaced")
    return outs


def _can_create_in(folder: Path) -> bool:
    """Whether a file can be made in `folder`, tried for real (permission bits say nothing of a
    read-only file system, and nothing at all to root)."""
    try:
        fd, probe = tempfile.mkstemp(prefix=TEMP_PREFIX, dir=folder)
    except OSError:
        return False
    os.close(fd)
    os.unlink(probe)
    return True


def _identity(path: Path) -> str:
    return os.path.normcase(os.path.realpath(path))


def _same_file(a: Path, b: Path) -> bool:
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
    except OSError:
        pass
    return _identity(a) == _identity(b)


def _nearest_existing(folder: Path) -> Path:
    folder = folder if str(folder) else Path(".")
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    return folder
