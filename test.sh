#!/usr/bin/env bash
# Runs every test tier, after installing what is missing and building:
#   1. the C++ core (GoogleTest, ctest)
#   2. the pipeline and command line under /usr/bin/python3 (pytest), and again under NumPy 2
#   3. the add-on inside Blender 3.4 (blender -b), and its undo under a virtual display (Xvfb)
#   4. the add-on inside Blender 4.5 LTS (PyPI's bpy module)
#   5. the house style (ruff over the Python, clang-format over the C++)
set -uo pipefail
cd "$(dirname "$0")"
tools/install-deps || exit 1
tools/build || exit 1
build=${MIMIC_BUILD_DIR:-build}
export BLENDER_USER_SCRIPTS=$build/blender_scripts
blender_args=(--factory-startup -noaudio --python-exit-code 1 --python tests/blender/run_in_blender.py --)

failed=()
tier() {
  local name=$1; shift
  echo "=== $name"
  local t0=$SECONDS
  if "$@"; then echo "=== $name: passed ($((SECONDS - t0)) s)"; else failed+=("$name"); echo "=== $name: FAILED"; fi
}
tier "core (ctest)" ctest --test-dir "$build" --output-on-failure -j 2
# The batch's Dask test may not skip where Dask is installed by install-deps or tools/venv.
export MIMIC_REQUIRE_DASK=1
tier "pipeline (pytest, /usr/bin/python3)" /usr/bin/python3 -m pytest tests/operators -q -p no:cacheprovider
numpy2_python=$(tools/venv numpy2) || failed+=("NumPy 2 set-up")
[ -n "${numpy2_python:-}" ] && tier "pipeline (pytest, NumPy 2)" "$numpy2_python" -m pytest tests/operators -q -p no:cacheprovider
tier "add-on in Blender 3.4 (background)" blender -b "${blender_args[@]}" -q
tier "add-on in Blender 3.4 (window, undo)" xvfb-run -a -s "-screen 0 1280x720x24" blender "${blender_args[@]}" -q
bpy_python=$(tools/venv bpy) || failed+=("bpy 4.5 set-up")
[ -n "${bpy_python:-}" ] && tier "add-on in Blender 4.5 (bpy module)" "$bpy_python" tests/blender/run_in_blender.py -q
tier "style (ruff, clang-format)" tools/lint

if [ ${#failed[@]} -gt 0 ]; then
  echo "FAILED: ${failed[*]}"
  exit 1
fi
echo "all test tiers passed"
