#!/usr/bin/env bash
# Everything the demo does, then the whole test suite (ctest). Exit status is the suite's.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/demo.sh
jobs=$(nproc 2>/dev/null || echo 2)
ctest --test-dir build --output-on-failure -j "$jobs" --timeout 600

# The maths core once more under AddressSanitizer and UndefinedBehaviorSanitizer: the extremes
# (1e-8..1e8, NaN, black maps, N = 0 / 65536) must be clean, not only right.
werror=OFF
[ "${CI:-}" = "true" ] && werror=ON
cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DLS_SANITIZE=ON \
  -DLS_BUILD_SERVER=OFF -DLS_BUILD_CLIENT=OFF -DLS_BUILD_BENCH=OFF -DLS_BUILD_NETWORK=OFF \
  -DLS_WERROR="$werror"
cmake --build build-asan -j "$jobs"
UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
  ctest --test-dir build-asan --output-on-failure -j "$jobs" --timeout 900
