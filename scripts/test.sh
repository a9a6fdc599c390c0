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
echo "== Release build done after ${SECONDS} s"
(cd "$root/build" && ctest --output-on-failure -j "$jobs")
echo "== Release tests done after ${SECONDS} s"

if [ "${COTRANS_SKIP_SANITIZERS:-0}" != 1 ]; then
  echo "== ASan + UBSan build"
  # -O1 -g1: half the compile time of -O2 -g, line numbers kept in the reports.
  "$root/scripts/build.sh" "$root/build-asan" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" \
    -DCOTRANS_SANITIZE=ON -DCOTRANS_BUILD_BENCH=OFF
  echo "== ASan + UBSan build done after ${SECONDS} s"
  (cd "$root/build-asan" && ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 \
     UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
     ctest --output-on-failure -j "$jobs" -LE 'long|install')
  echo "== ASan + UBSan tests done after ${SECONDS} s"
fi
