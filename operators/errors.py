"""Mimic's errors, one class per way a command can end, each with its exit status.

| status | class | meaning |
|---|---|---|
| 0 | | done |
| 2 | InputError (a ValueError) | the input was wrong; nothing was written; the message names the file, object or argument and what to do |
| 3 | PoorResult | done, but the result's own figures say it is poor: written and flagged (0 with ``--accept-poor``) |
| 4 | ResourceError (an OSError) | an I/O or resource failure: disk full, unwritable, out of memory; nothing half-written |
| 5 | BatchFailed | a batch finished with some items failed, each named with its own status |
| 1 | anything else | a bug: the traceback is printed |

The core's own refusals (``_core.InvalidInput``, a ValueError) count as input errors, and its
numerical failures (``_core.SolverError``, a RuntimeError: a singular system from degenerate
input) too. A plain ValueError, TypeError or RuntimeError from NumPy or Python is not one of
these: it is a bug and is reported as one.
"""

from __future__ import annotations

import errno

EXIT_OK = 0
EXIT_BUG = 1
EXIT_INPUT = 2
EXIT_POOR = 3
EXIT_RESOURCE = 4
EXIT_BATCH = 5


class MimicError(Exception):
    """The base of every error Mimic raises on purpose."""

    exit_code = EXIT_BUG


class InputError(MimicError, ValueError):
    """The input cannot be used: a wrong shape, NaN, a missing or unreadable file, too few or
    degenerate landmarks, mismatched topology, an output that would overwrite an input."""

    exit_code = EXIT_INPUT


class PoorResult(MimicError):
    """The work was done and written, but its own figures say it is wrong. `verdict` holds them."""

    exit_code = EXIT_POOR

    def __init__(self, message: str, verdict=None):
        super().__init__(message)
        self.verdict = verdict


class ResourceError(MimicError, OSError):
    """Writing or reading failed for a reason outside the input: the disk is full, a folder is
    not writable, the memory ran out. Nothing half-written is left behind."""

    exit_code = EXIT_RESOURCE


class BatchFailed(MimicError):
    """A batch finished, but some of its items failed; `failed` maps each to its error."""

    exit_code = EXIT_BATCH

    def __init__(self, message: str, failed: dict | None = None):
        super().__init__(message)
        self.failed = dict(failed or {})


def core_errors() -> tuple[type, ...]:
    """The core's refusal and solver-failure classes (imported late: this module loads first)."""
    from ._native import core

    return core.InvalidInput, core.SolverError


def expected_errors() -> tuple[type, ...]:
    """What a front end (the add-on, the batch) catches and reports as the user's problem or the
    machine's; anything else is a bug, to be reported with its traceback."""
    return (MimicError, *core_errors(), OSError, MemoryError)


def classify(e: BaseException) -> int:
    """The exit status for an exception; EXIT_BUG for anything that is not Mimic's own."""
    if isinstance(e, MimicError):
        return e.exit_code
    if isinstance(e, core_errors()):
        return EXIT_INPUT
    if isinstance(e, MemoryError):
        return EXIT_RESOURCE
    if isinstance(e, (FileNotFoundError, IsADirectoryError, NotADirectoryError)):
        return EXIT_INPUT
    if isinstance(e, OSError):
        return EXIT_RESOURCE
    return EXIT_BUG


def describe_os_error(e: OSError, doing: str) -> str:
    """A sentence for an OSError met while `doing` (for example "writing out/head.ply")."""
    reasons = {
        errno.ENOSPC: "the disk is full",
        errno.EDQUOT: "the disk quota is used up",
        errno.EFBIG: "the file is larger than this process may write",
        errno.EACCES: "permission denied",
        errno.EPERM: "permission denied",
        errno.EROFS: "the file system is read-only",
        errno.EISDIR: "it is a folder",
        errno.ENOTDIR: "a part of the path is not a folder",
        errno.ENOENT: "no such file or folder",
    }
    why = reasons.get(e.errno, e.strerror or str(e))
    return f"{doing} failed: {why}"
