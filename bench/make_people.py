"""People of the benchmarks' own, scanned by the team's simulator (shared/tools/simulate_scan.py)
from a recipe in bench/people/: each recipe's scans are made once, into build/people/NAME-HASH/,
and made again only when the recipe or the simulator changes (the hash is of both).

    bench/make_people.py [RECIPE ...]      prints the folder of each (default: every recipe)
"""

import hashlib
import os
import shutil
import sys
from pathlib import Path

from common import BUILD, ROOT, SHARED

from mimic.operators.background import run_blender

RECIPES = ROOT / "bench" / "people"
SIMULATOR = SHARED.parent / "tools" / "simulate_scan.py"


def people(recipe: Path, script: Path = SIMULATOR, inputs=()) -> Path:
    """The folder with the recipe's scans, made first (by `script` in Blender: the simulator,
    or a script that uses its scanner) if it is missing or stale: the hash is of the recipe,
    the simulator, the script and its `inputs`."""
    if not SIMULATOR.is_file():
        raise SystemExit(f"make_people: no simulator at {SIMULATOR} (the team's shared tools)")
    parts = [recipe, SIMULATOR] + ([script] if script != SIMULATOR else []) + list(inputs)
    digest = hashlib.sha256(b"".join(Path(f).read_bytes() for f in parts)).hexdigest()[:12]
    out = BUILD / "people" / f"{recipe.stem}-{digest}"
    if not out.is_dir():
        # Made in a folder of its own and renamed into place: a run that is stopped, or one
        # beside it, never leaves or reads a half-made set.
        part = out.with_name(f"{out.name}.part-{os.getpid()}")
        part.mkdir(parents=True)
        try:
            run_blender("--python", script, "--", recipe, part)
            part.rename(out)
        except BaseException:
            shutil.rmtree(part, ignore_errors=True)
            if not out.is_dir():
                raise
    return out


def main(names):
    recipes = [RECIPES / f"{n}.json" for n in names] or sorted(RECIPES.glob("*.json"))
    for r in recipes:
        print(people(r))


if __name__ == "__main__":
    main(sys.argv[1:])
