#!/usr/bin/env bash
# Configures and builds lightstream into build/ (executables in build/bin/).
# Usage: deploy/build.sh [extra cmake -D options...]
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=$(nproc 2>/dev/null || echo 2)
werror=OFF
[ "${CI:-}" = "true" ] && werror=ON
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DLS_WERROR="$werror" "$@"
cmake --build build -j "$jobs"
