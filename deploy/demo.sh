#!/usr/bin/env bash
# The main job on a fresh Debian 12 machine: install the packages, build, sample the bundled
# park map into 72 lights with a preview picture, then serve the synthetic camera of that map
# live and receive it with a listen client. Outputs go to out/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh
bash deploy/build.sh
mkdir -p out
./build/bin/lightstream-server sample data/hdri/park.exr --lights 72 \
  --json out/park-lights.json --preview out/park-preview.png
# The streaming product: the synthetic HDR fisheye camera of the same map, served live, and the
# smallest client taking the 72 lights it needs.
./build/bin/lightstream-server serve --source synth:data/hdri/park.exr \
  --bind tcp://127.0.0.1:45555 --frames 84 &
server=$!
./build/bin/lightstream-server listen --connect tcp://127.0.0.1:45555 --lights 72 --frames 20 \
  --json out/stream-lights.json
wait "$server"
echo "demo: lights in out/park-lights.json, preview in out/park-preview.png,"
echo "      20 streamed frames of 72 lights in out/stream-lights.json"
