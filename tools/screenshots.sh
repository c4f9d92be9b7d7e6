#!/usr/bin/env bash
# Regenerates the README's render-node pictures (docs/img/client-park.png, client-studio.png):
# the built-in scene at 640x480 through `serve --source synth:MAP` (648 lights, the defaults) ->
# `lightstream-client --headless` (the defaults: the largest cell level, 16 shadow maps,
# clustering, Reinhard with adaptation, the stream's environment image behind the scene). Usage: tools/screenshots.sh [OUTDIR] (default docs/img).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-docs/img}
bin=build/bin
[ -x "$bin/lightstream-client" ] || { echo "screenshots.sh: build the client first" >&2; exit 1; }
tmp=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$tmp"' EXIT
port=$((47000 + RANDOM % 900))
for map in park studio; do
  "$bin/lightstream-server" serve --source "synth:data/hdri/$map.exr" --fps 10 \
    --bind "tcp://127.0.0.1:$port" > "$tmp/serve-$map.log" 2>&1 &
  serve=$!
  "$bin/lightstream-client" --connect "tcp://127.0.0.1:$port" --headless --frames 2 \
    --width 640 --height 480 --out "$tmp/$map" > "$tmp/client-$map.log" 2>&1 \
    || { cat "$tmp/client-$map.log" >&2; exit 1; }
  kill "$serve"; wait "$serve" 2>/dev/null || true
  cp "$tmp/$map/frame-000001.png" "$out/client-$map.png"
  echo "screenshots.sh: $out/client-$map.png ($(grep -o 'taking level [^:]*' "$tmp/client-$map.log" | head -1))"
  port=$((port + 1))
done
