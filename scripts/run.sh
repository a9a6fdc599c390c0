#!/usr/bin/env bash
# Quick start 1: installs dependencies, builds, and runs the main job (cotrans run with no
# arguments: the paper's scenario). Extra arguments are passed to `cotrans run`.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh" "$root/build"
exec "$root/build/cotrans" run "$@"
