#!/usr/bin/env bash
# Everything the demo does, then the whole test suite (ctest). Exit status is the suite's.
set -euo pipefail
cd "$(dirname "$0")/.."
# The test command installs and builds everything (the tests' extras too), then runs the demo
# on that build, then the suite.
bash deploy/install-deps.sh --all
bash deploy/build.sh --all
bash deploy/demo.sh --no-install --no-build
jobs=$(nproc 2>/dev/null || echo 2)
ctest --test-dir build --output-on-failure -j "$jobs" --timeout 600

# The maths core, the renderer and the render client once more under AddressSanitizer and
# UndefinedBehaviorSanitizer: the extremes (1e-8..1e8, NaN, black maps, N = 0 / 65536) must be
# clean, not only right, and so must the GL code (tests/render, tests/client on llvmpipe). Only
# those tests are built (tests-<folder> targets; the client's command-line tests bring
# lightstream-client), not the whole tree: the streams they render come from the release
# build's lightstream-server (LS_TEST_SERVER_BIN_DIR), so the server's sources are not compiled
# under ASan. Mesa leaks at exit, so the gl tests run with ASAN_OPTIONS=detect_leaks=0
# (tests/CMakeLists.txt); leaks in our code are still caught by the core tests.
werror=OFF
[ "${CI:-}" = "true" ] && werror=ON
server_bin=""
[ -x build/bin/lightstream-server ] && server_bin="$PWD/build/bin"
cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DLS_SANITIZE=ON \
  -DLS_BUILD_NETWORK=ON -DLS_BUILD_SERVER=ON -DLS_BUILD_CLIENT=ON -DLS_BUILD_BENCH=OFF \
  -DLS_TEST_SERVER_BIN_DIR="$server_bin" -DLS_WERROR="$werror"
cmake --build build-asan -j "$jobs" --target tests-core tests-sysd tests-render tests-client
UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
  ctest --test-dir build-asan --output-on-failure -j "$jobs" --timeout 900 \
  -R '^(core|sysd|render|client|hygiene)[.]'
