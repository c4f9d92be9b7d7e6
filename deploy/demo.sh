#!/usr/bin/env bash
# The main job on a fresh Debian 12 machine: install the packages, build, and sample the bundled
# park map into 72 lights, with a preview picture. Outputs go to out/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh
bash deploy/build.sh
mkdir -p out
./build/bin/lightstream-server sample data/hdri/park.exr --lights 72 \
  --json out/park-lights.json --preview out/park-preview.png
echo "demo: lights in out/park-lights.json, preview in out/park-preview.png"
