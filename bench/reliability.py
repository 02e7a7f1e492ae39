"""Several fits at once against the same fits one after another, and the bytes of one fit at
1, 2 and 4 threads. Prints JSON for bench/run.

Four fits of the shipped S2 small smile at level 1 (the README's fit), started together, each
claiming the cores no other holds (threads.py), against the same four in a row; and once more
together with every process forced to use every core (OMP_NUM_THREADS=cores), which is what
they did before the claim.
"""

import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import ROOT

MIMIC = str(ROOT / "mimic")
SCANS = ROOT / "data" / "scans"


def fit_command(out, level=1):
    return [
        sys.executable,
        MIMIC,
        "fit",
        str(SCANS / "S2_small_smile.ply.xz"),
        "-l",
        str(SCANS / "S2_small_smile_landmarks.json"),
        "-o",
        str(out),
        "-s",
        str(level),
        "-q",
    ]


def env_with(threads=None):
    env = {k: v for k, v in os.environ.items() if k != "OMP_NUM_THREADS"}
    if threads is not None:
        env["OMP_NUM_THREADS"] = str(threads)
    return env


def at_once(tmp, n, env):
    t0 = time.perf_counter()
    procs = [
        subprocess.Popen(
            fit_command(Path(tmp) / f"at_once_{k}.ply"),
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        for k in range(n)
    ]
    codes = [p.wait() for p in procs]
    assert codes == [0] * n, codes
    return time.perf_counter() - t0


def in_a_row(tmp, n, env):
    t0 = time.perf_counter()
    for k in range(n):
        subprocess.run(
            fit_command(Path(tmp) / f"in_a_row_{k}.ply"),
            env=env,
            check=True,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    return time.perf_counter() - t0


def main():
    cores = len(os.sched_getaffinity(0))
    rounds = 3
    out = {"cores": cores, "rounds": rounds, "fits": 4}
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run(
            fit_command(Path(tmp) / "warm.ply"),
            check=True,
            env=env_with(),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        times = {
            "in a row": [],
            "at once, cores claimed": [],
            "at once, every process on every core": [],
        }
        for _ in range(rounds):
            times["in a row"].append(in_a_row(tmp, 4, env_with()))
            times["at once, cores claimed"].append(at_once(tmp, 4, env_with()))
            times["at once, every process on every core"].append(at_once(tmp, 4, env_with(cores)))
        out["seconds"] = {k: sorted(v)[len(v) // 2] for k, v in times.items()}
        digests = {}
        for threads in (1, 2, 4):
            path = Path(tmp) / f"threads_{threads}.ply"
            subprocess.run(
                fit_command(path, level=2),
                check=True,
                env=env_with(threads),
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
            digests[threads] = hashlib.sha256(path.read_bytes()).hexdigest()[:16]
        out["sha256_by_threads"] = digests
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main()
