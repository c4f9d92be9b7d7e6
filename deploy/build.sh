#!/usr/bin/env bash
# Configures and builds lightstream into build/ (executables in build/bin/).
#
# Usage: deploy/build.sh [--main | --all] [extra cmake -D options...]
#   --main  (default) only what the main job runs: lightstream-server and lightstream-client,
#           the server's command files compiled as unity batches (LS_UNITY_BUILD),
#           configured without the tests and benchmarks (they need packages the main job does
#           not install)
#   --all   every target: the tests (ctest) and the benchmarks as well
# ninja prints one [done/total] line per step; the configure and build times are printed at
# the end.
set -euo pipefail
cd "$(dirname "$0")/.."
what=main
case ${1:-} in
  --main) what=main; shift ;;
  --all) what=all; shift ;;
  -h | --help) sed -n '2,10p' "$0"; exit 0 ;;
esac
jobs=$(nproc 2>/dev/null || echo 2)
werror=OFF
[ "${CI:-}" = "true" ] && werror=ON
launcher=()
if command -v ccache >/dev/null; then
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
fi
log=$(mktemp)
trap 'rm -f "$log"' EXIT
start=$(date +%s)
if [ "$what" = main ]; then
  echo "build.sh: configuring (main job: server and client, no tests)"
  cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DLS_WERROR="$werror" \
    -DLS_BUILD_TESTS=OFF -DLS_BUILD_BENCH=OFF -DLS_UNITY_BUILD=ON "${launcher[@]}" "$@" > "$log" ||
    { cat "$log" >&2; exit 1; }
  targets=(lightstream-server)
  grep -q '^LS_BUILD_CLIENT:BOOL=ON' build/CMakeCache.txt && targets+=(lightstream-client)
  configured=$(date +%s)
  echo "build.sh: building ${targets[*]} with $jobs jobs"
  cmake --build build -j "$jobs" --target "${targets[@]}"
else
  echo "build.sh: configuring (everything: tests and benchmarks too)"
  cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DLS_WERROR="$werror" \
    -DLS_BUILD_TESTS=ON -DLS_BUILD_BENCH=ON -DLS_UNITY_BUILD=OFF "${launcher[@]}" "$@" > "$log" ||
    { cat "$log" >&2; exit 1; }
  configured=$(date +%s)
  echo "build.sh: building every target with $jobs jobs"
  cmake --build build -j "$jobs"
fi
grep -E '^-- (lightstream|ls_capture)' "$log" || true
end=$(date +%s)
echo "build.sh: configured in $((configured - start)) s, built in $((end - configured)) s"
