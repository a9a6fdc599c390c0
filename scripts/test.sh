#!/usr/bin/env bash
# Quick start 2: installs dependencies, builds with warnings as errors and runs every test
# through ctest; then builds again with AddressSanitizer + UndefinedBehaviorSanitizer and
# runs the tests once more (tests labelled "long" are skipped there).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
jobs=$(nproc)
"$root/scripts/install-deps.sh"

echo "== Release build, -Wall -Wextra -Werror"
"$root/scripts/build.sh" "$root/build"
(cd "$root/build" && ctest --output-on-failure -j "$jobs")

if [ "${COTRANS_SKIP_SANITIZERS:-0}" != 1 ]; then
  echo "== ASan + UBSan build"
  "$root/scripts/build.sh" "$root/build-asan" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCOTRANS_SANITIZE=ON -DCOTRANS_BUILD_BENCH=OFF
  (cd "$root/build-asan" && ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 \
     UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
     ctest --output-on-failure -j "$jobs" -LE 'long|install')
fi
