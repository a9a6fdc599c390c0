#!/usr/bin/env bash
# Configures and builds cotrans into a build folder.
#   scripts/build.sh [BUILD_DIR] [extra cmake args...]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
dir=${1:-"$root/build"}; shift || true
gen=(); command -v ninja >/dev/null && gen=(-G Ninja)
cmake -S "$root" -B "$dir" "${gen[@]}" -DCMAKE_BUILD_TYPE=Release -DCOTRANS_WERROR=ON "$@"
cmake --build "$dir" -j "$(nproc)"
