"""The database batch on the shipped database (9 scans of 3 people at level 0, with motion, the
exchange and the analysis, without figures), whole processes timed by the wall clock. Prints JSON
for bench/run.

- ``--jobs 1`` and ``--jobs 2`` on this machine, and a local Dask cluster of two workers (one
  thread each; the cluster is started before the clock and its start is reported apart);
- the peer: the same work as the README used to script it, one ``./mimic`` command per fit,
  motion field and clone and one ``analyse --heads``, one after another;
- a second run over finished results (nothing to redo);
- every item's own time, from database.json, to plan a bigger database.

Runs of the compared ways alternate, so that the machine's drift falls on all of them alike.
"""

import contextlib
import importlib.util
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import ROOT

MIMIC = str(ROOT / "mimic")
SCANS = ROOT / "data" / "scans"
PEOPLE = ("S1", "S2", "S3")
EXPRESSIONS = ("small_smile", "big_smile")
ROUNDS = 3


def wall(cmd, env=None) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    return time.perf_counter() - t0


def batch(out, *extra) -> float:
    return wall(
        [
            sys.executable,
            MIMIC,
            "batch",
            str(SCANS),
            "--out",
            str(out),
            "--no-figures",
            "-q",
            *extra,
        ]
    )


def scripted(out: Path) -> float:
    """The peer: one command per item, in a row."""
    heads = out / "heads"
    heads.mkdir(parents=True)
    t0 = time.perf_counter()

    def run(*args):
        subprocess.run(
            [sys.executable, MIMIC, *map(str, args)],
            check=True,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )

    for p in PEOPLE:
        run(
            "fit",
            SCANS / f"{p}_neutral.ply.xz",
            "-l",
            SCANS / f"{p}_neutral_landmarks.json",
            "-o",
            heads / f"{p}_neutral.ply",
            "-q",
        )
        for e in EXPRESSIONS:
            run(
                "fit",
                SCANS / f"{p}_{e}.ply.xz",
                "-l",
                SCANS / f"{p}_{e}_landmarks.json",
                "--neutral",
                heads / f"{p}_neutral.ply",
                "-o",
                heads / f"{p}_{e}.ply",
                "-q",
            )
    for p in PEOPLE:
        for e in EXPRESSIONS:
            run(
                "expression",
                "--neutral",
                heads / f"{p}_neutral.ply",
                "--expression",
                heads / f"{p}_{e}.ply",
                "-o",
                out / f"{p}_{e}.npz",
            )
            for q in PEOPLE:
                if q != p:
                    run(
                        "clone",
                        "--source-neutral",
                        heads / f"{p}_neutral.ply",
                        "--source-expression",
                        heads / f"{p}_{e}.ply",
                        "--target-neutral",
                        heads / f"{q}_neutral.ply",
                        "-o",
                        out / f"{e}_from_{p}_on_{q}.ply",
                    )
    run("analyse", "--heads", heads, "--out", out / "analysis", "--no-figures")
    return time.perf_counter() - t0


def item_times(out: Path) -> dict:
    doc = json.loads((out / "database.json").read_text())
    kinds: dict[str, list] = {}
    for r in doc["items"]:
        key = r["kind"]
        if key == "fit":
            key = "fit neutral" if r["expression"] == "neutral" else "fit expression"
        kinds.setdefault(key, []).append(r["seconds"])
    return {k: sorted(v)[len(v) // 2] for k, v in kinds.items()}


def main():
    times = {
        "jobs 1": [],
        "jobs 2": [],
        "dask 2 workers": [],
        "scripted": [],
        "nothing to redo": [],
    }
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        with contextlib.ExitStack() as stack:
            address = cluster_start = None
            if importlib.util.find_spec("distributed") is not None:
                from mimic.operators.batch_dask import local_cluster

                t0 = time.perf_counter()
                address = stack.enter_context(local_cluster(2, tmp / "cluster"))
                cluster_start = time.perf_counter() - t0
            for k in range(ROUNDS):
                times["jobs 2"].append(batch(tmp / f"j2_{k}", "--jobs", "2"))
                if address:
                    times["dask 2 workers"].append(batch(tmp / f"dask_{k}", "--scheduler", address))
                times["jobs 1"].append(batch(tmp / f"j1_{k}"))
                if k == 0:
                    times["scripted"].append(scripted(tmp / "scripted"))
                times["nothing to redo"].append(batch(tmp / "j1_0"))
        per_item = item_times(tmp / "j1_0")
    json.dump(
        {
            "times_s": times,
            "cluster_start_s": cluster_start,
            "per_item_s": per_item,
            "scans": len(PEOPLE) * (1 + len(EXPRESSIONS)),
        },
        sys.stdout,
    )


if __name__ == "__main__":
    main()
