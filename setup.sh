#!/usr/bin/env bash
# Installs what is missing (Debian packages), builds Mimic, and runs the main job on the data the
# repository ships: the template fitted to a scan, written as .ply, .blend and a JSON report in out/.
set -euo pipefail
cd "$(dirname "$0")"
tools/install-deps
tools/build
tools/demo
