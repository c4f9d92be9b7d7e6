#!/usr/bin/env bash
# Everything the demo does, then the whole test suite (ctest). Exit status is the suite's.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/demo.sh
jobs=$(nproc 2>/dev/null || echo 2)
ctest --test-dir build --output-on-failure -j "$jobs" --timeout 600
