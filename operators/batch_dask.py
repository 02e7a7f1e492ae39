"""The batch's items on a Dask distributed cluster (``--scheduler tcp://HOST:PORT``).

The whole graph is submitted at once, each item a task whose arguments are the futures of the
items it needs, so the order (neutral, expressions, motion, clones and analysis, comparison) is the
graph's and the scheduler places the work. The workers run `batch.run_item`, read the inputs and
write the outputs at the paths the coordinator gives, which they must share with it, and return
the records, which only the coordinator writes down.

Workers need Mimic on their Python path (start them with ``PYTHONPATH=<build folder> dask worker
...``) and should run one task per core (``--nthreads 1``; the core's OpenMP threads are set by
``OMP_NUM_THREADS`` in the worker's environment, OpenBLAS's by ``OPENBLAS_NUM_THREADS=1``).
The batch gives the workers' malloc room for the fits' arrays (roomy_malloc).
"""

from __future__ import annotations

import contextlib
import importlib.util
import os
import socket
import subprocess
import sys
import uuid
from pathlib import Path

from .errors import InputError, ResourceError

CONNECT_TIMEOUT_S = 20
WORKER_WAIT_S = 60


#: glibc's mallopt parameters, and the values the batch's workers get (see roomy_malloc).
M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3
TRIM_THRESHOLD_BYTES = 64 << 20
MMAP_THRESHOLD_BYTES = 32 << 20


def roomy_malloc() -> bool:
    """Lets a Dask worker's malloc keep the memory a fit frees for the next array.

    Dask's nanny starts each worker with a low MALLOC_TRIM_THRESHOLD_, to give freed memory back
    to the system at once. Setting it also fixes glibc's mmap threshold at its smallest, so every
    array of a fit is a fresh mmap, zeroed page by page, and unmapped again: the fits ran markedly
    slower on the workers than in a process pool (bench/run database). This restores room for
    them in this worker process; memory is still given back, in larger steps."""
    import ctypes
    import ctypes.util

    name = ctypes.util.find_library("c")
    if not name:
        return False
    try:
        libc = ctypes.CDLL(name)
        return bool(
            libc.mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)
            and libc.mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES)
        )
    except (OSError, AttributeError):
        return False


def run_on_dask(address: str, items: list[dict], previous: dict, finished, out: Path) -> None:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise InputError(
            "--scheduler needs Dask distributed for this Python (Debian: python3-distributed; "
            "pip: distributed)"
        ) from None
    from .batch import BLOCKED, new_record, run_item
    from .errors import EXIT_RESOURCE

    if "://" not in address:
        address = f"tcp://{address}"
    try:
        client = Client(address, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
    except (OSError, TimeoutError) as e:
        raise InputError(
            f"--scheduler {address}: no Dask scheduler answered within {CONNECT_TIMEOUT_S} s ({e})"
        ) from None
    try:
        try:
            client.wait_for_workers(1, timeout=WORKER_WAIT_S)
        except TimeoutError:
            raise ResourceError(
                f"--scheduler {address}: the scheduler has no workers after {WORKER_WAIT_S} s"
            ) from None
        # Every worker must import Mimic and write into OUT; asked with builtins and plain
        # functions, which a worker without Mimic can still run.
        found = client.run(importlib.util.find_spec, "mimic.operators.batch")
        lacking = sorted(w for w, spec in found.items() if spec is None)
        if lacking:
            raise InputError(
                f"--scheduler {address}: the workers {', '.join(lacking)} cannot import mimic; "
                "start them with PYTHONPATH set to the folder that holds mimic/ (build/)"
            )
        writable = client.run(os.access, str(out), os.W_OK)
        blind = sorted(w for w, ok in writable.items() if not ok)
        if blind:
            raise InputError(
                f"--scheduler {address}: the workers {', '.join(blind)} cannot write {out}; "
                "give an --out on a file system every worker shares"
            )
        client.run(roomy_malloc)
        token = uuid.uuid4().hex[:8]
        futures = {}
        for spec in items:
            deps = [futures[d] for d in spec["deps"]]
            futures[spec["id"]] = client.submit(
                run_item,
                spec,
                previous.get(spec["id"]),
                *deps,
                key=f"mimic-{spec['id']}-{token}",
                pure=False,
            )
        ids = {f.key: i for i, f in futures.items()}
        for future in as_completed(list(futures.values()), loop=client.loop):
            try:
                record = future.result()
            except Exception as e:  # noqa: BLE001 - a worker died, or a dependency's did
                spec = next(s for s in items if s["id"] == ids[future.key])
                record = {
                    **new_record(spec),
                    "status": BLOCKED,
                    "code": EXIT_RESOURCE,
                    "message": f"the cluster lost it: {type(e).__name__}: {e}",
                }
            finished(record)
    finally:
        client.close()


@contextlib.contextmanager
def local_cluster(workers: int, folder: Path):
    """A Dask scheduler and `workers` one-thread workers on 127.0.0.1, as Python processes of
    this interpreter that import this Mimic, their logs and scratch in `folder`; yields the
    scheduler's address once every worker has joined, and stops them all on leaving."""
    from distributed import Client

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    env = {
        **os.environ,
        "PYTHONPATH": str(Path(__file__).resolve().parents[2]),
        "OMP_NUM_THREADS": "1",
        "OPENBLAS_NUM_THREADS": "1",
    }
    scheduler = ["distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", str(port)]
    commands = [("scheduler", scheduler)] + [
        (
            f"worker{k}",
            ["distributed.cli.dask_worker", address, "--nthreads", "1"]
            + ["--local-directory", str(folder / f"worker{k}")],
        )
        for k in range(workers)
    ]
    processes = []
    try:
        for name, args in commands:
            with open(folder / f"{name}.log", "w") as log:
                processes.append(
                    subprocess.Popen(
                        [sys.executable, "-m", *args, "--no-dashboard"],
                        env=env,
                        stdout=subprocess.DEVNULL,
                        stderr=log,
                    )
                )
        with Client(address, timeout=WORKER_WAIT_S, set_as_default=False) as client:
            client.wait_for_workers(workers, timeout=WORKER_WAIT_S)
        yield address
    finally:
        for p in reversed(processes):
            p.terminate()
        for p in processes:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
