#!/usr/bin/env bash
# The main job on a fresh Debian 12 machine: install the packages, build, then the whole system
# on bundled data, on this one machine (loopback):
#
#   serve   the synthetic HDR fisheye camera of data/hdri/park.exr with a sun moving across the
#           sky (--animation seam-sun), 1024 lights per frame in layers, 10 fps
#     -> relay   the studio fan-out
#          -> node-24    lightstream-client --headless --lights 24  --shadows 8  --cluster (small)
#          -> node-216   lightstream-client --headless --lights 216 --shadows 16 --cluster (big)
#          -> record     the stream to an MCAP take
#   play the take -> node-replay (the big budget again, fed from the recording)
#   reference: the take's last frame rendered with all its lights, every light shadowed
#
# It ends with one summary table (per node: fps, lights, shadow maps, bytes/s, latency p50/p99,
# error against the reference), checks it (tools/demo/demo_report.py check) and prints the paths:
# out/demo/contact-sheet.png, out/demo/<node>.mp4 (with ffmpeg), out/demo/take.mcap.
# Without a render client in the build it says so and runs the same with listen nodes.
#
# Usage: deploy/demo.sh [--no-install] [--no-build] [--frames N] [--fps F] [--out DIR]
#                       [--port BASE] [--size WxH]
#   ports BASE (serve), BASE+1 (relay), BASE+2 (play), all on 127.0.0.1; default 45555;
#   --port 0 picks three free ports (the tests do).
set -euo pipefail
cd "$(dirname "$0")/.."
install=1 build=1 frames=100 fps=10 out=out/demo port=45555 size=320x240
while [ $# -gt 0 ]; do
  case $1 in
    --no-install) install=0 ;;
    --no-build) build=0 ;;
    --frames) frames=$2; shift ;;
    --fps) fps=$2; shift ;;
    --out) out=$2; shift ;;
    --port) port=$2; shift ;;
    --size) size=$2; shift ;;
    -h|--help) sed -n '2,23p' "$0"; exit 0 ;;
    *) echo "demo.sh: unknown option '$1' (see --help)" >&2; exit 2 ;;
  esac
  shift
done
case $frames$fps$port in *[!0-9.]*) echo "demo.sh: --frames, --fps, --port take numbers" >&2; exit 2 ;; esac
width=${size%x*} height=${size#*x}

# The main job installs and builds only what it runs (install-deps.sh --main, build.sh --main:
# the server and the client, no tests); deploy/test.sh installs and builds the rest.
t0=$(date +%s)
if [ "$install" = 1 ]; then
  echo "demo: [1/3] packages"
  bash deploy/install-deps.sh --main
fi
t1=$(date +%s)
if [ "$build" = 1 ]; then
  echo "demo: [2/3] build"
  bash deploy/build.sh --main
fi
t2=$(date +%s)
echo "demo: [3/3] the demo (packages $((t1 - t0)) s, build $((t2 - t1)) s so far)"

bin=$PWD/build/bin
server=$bin/lightstream-server
client=$bin/lightstream-client
[ -x "$server" ] || { echo "demo.sh: $server is missing: build first (deploy/build.sh)" >&2; exit 1; }
have_client=1
if [ ! -x "$client" ]; then
  have_client=0
  echo "demo: this build has no render client ($client): the nodes are listen clients" \
       "(light lists only; no frames, contact sheet or MP4)"
fi

map=data/hdri/park.exr animation=seam-sun stream_lights=1024
# One fixed exposure for every render, so that the nodes' frames and the reference compare.
exposure=-1
if [ "$port" = 0 ]; then
  read -r p0 p1 p2 < <(/usr/bin/python3 -c '
import socket
s = [socket.socket() for _ in range(3)]
for x in s: x.bind(("127.0.0.1", 0))
print(*[x.getsockname()[1] for x in s])')
else
  p0=$port p1=$((port + 1)) p2=$((port + 2))
fi
up=tcp://127.0.0.1:$p0 relayed=tcp://127.0.0.1:$p1 replayed=tcp://127.0.0.1:$p2
rm -rf "$out"
mkdir -p "$out"
out=$(cd "$out" && pwd)
start=$(date +%s)

pids=()
cleanup() {
  local p
  for p in "${pids[@]}"; do kill "$p" 2> /dev/null || true; done
}
trap cleanup EXIT

# A node: NAME ENDPOINT BUDGET-ARGS... (background; its pid in $node_pid).
node() {
  local name=$1 endpoint=$2
  shift 2
  mkdir -p "$out/$name/frames"
  if [ "$have_client" = 1 ]; then
    "$client" --connect "$endpoint" --headless "$@" --width "$width" --height "$height" \
      --exposure "$exposure" --out "$out/$name/frames" --stats "$out/$name/stats.json" \
      --timeout 60 > "$out/$name/log" 2>&1 &
  else
    local budget=()
    [ "$1" = --lights ] && budget=(--lights "$2")
    "$server" listen --connect "$endpoint" "${budget[@]}" --timeout 60 --quiet \
      --json "$out/$name/lights.json" > "$out/$name/log" 2>&1 &
  fi
  node_pid=$!
  pids+=("$node_pid")
}

# Ends a background process with SIGTERM (or the signal given) and waits for it; its status is
# reported, not fatal.
finish() {
  local pid=$1 what=$2 sig=${3:-TERM} rc=0
  kill -"$sig" "$pid" 2> /dev/null || true
  wait "$pid" || rc=$?
  [ "$rc" = 0 ] || echo "demo: $what exited with status $rc (log in $out)"
}

count_frames() { find "$out/$1/frames" -name 'frame-*' 2> /dev/null | wc -l; }
progress() {  # the one progress line while PID runs
  local pid=$1 label=$2 line
  while kill -0 "$pid" 2> /dev/null; do
    line="demo $(($(date +%s) - start))s: $label"
    if [ "$have_client" = 1 ]; then
      for n in "${@:3}"; do line+=" | $n $(count_frames "$n") frames"; done
    fi
    [ -f "$out/take.mcap" ] && line+=" | take $(($(stat -c %s "$out/take.mcap") / 1024)) KiB"
    if [ -t 1 ]; then printf '\r%-110s' "$line"; else echo "$line"; fi
    sleep "$([ -t 1 ] && echo 0.5 || echo 5)"
  done
  [ -t 1 ] && printf '\r%-110s\r' ""
  return 0
}

echo "demo: serve $map ($animation, $stream_lights lights, $fps fps, $frames frames) -> relay ->" \
     "node-24, node-216, record; then play -> node-replay; outputs in $out"
"$server" relay --connect "$up" --bind "$relayed" > "$out/relay.log" 2>&1 &
relay=$!
pids+=("$relay")
"$server" record --connect "$relayed" -o "$out/take.mcap" > "$out/record.log" 2>&1 &
recorder=$!
pids+=("$recorder")
node node-24 "$relayed" --lights 24 --shadows 8 --cluster
small=$node_pid
node node-216 "$relayed" --lights 216 --shadows 16 --cluster
big=$node_pid
sleep 2  # the subscriptions travel through the relay before the first frame
"$server" serve --source "synth:$map" --animation "$animation" --lights "$stream_lights" \
  --fps "$fps" --frames "$frames" --bind "$up" > "$out/serve.log" 2>&1 &
serve=$!
pids+=("$serve")
progress "$serve" "live: serve -> relay -> nodes + record" node-24 node-216
wait "$serve" || { tail -n 5 "$out/serve.log"; echo "demo: serve failed" >&2; exit 1; }
sleep 1  # the last frames through the relay
finish "$small" node-24
finish "$big" node-216
finish "$recorder" record INT
finish "$relay" relay
"$server" inspect "$out/take.mcap" --format json > "$out/take.mcap.json"

# The replay: the take, at its own pace, into a third node with the big budget.
node node-replay "$replayed" --lights 216 --shadows 16 --cluster
replay=$node_pid
"$server" play "$out/take.mcap" --bind "$replayed" --wait-subscriber 20 > "$out/play.log" 2>&1 &
player=$!
pids+=("$player")
progress "$player" "replay: play take.mcap -> node-replay" node-replay
wait "$player" || { tail -n 5 "$out/play.log"; echo "demo: play failed" >&2; exit 1; }
sleep 1
finish "$replay" node-replay

reference=""
if [ "$have_client" = 1 ]; then
  # The reference: the take's last frame (the largest level, export's default), the full
  # computation: every light, each with its own shadow map, no light sets.
  "$server" export "$out/take.mcap" --json "$out/take-lights.json" > "$out/export.log" 2>&1
  /usr/bin/python3 -c '
import json, sys
frames = json.load(open(sys.argv[1]))["frames"]
json.dump({"lights": frames[-1]["lights"]}, open(sys.argv[2], "w"))' \
    "$out/take-lights.json" "$out/reference-lights.json"
  mkdir -p "$out/reference"
  "$client" --lights-json "$out/reference-lights.json" --headless --frames 1 \
    --shadows "$stream_lights" --no-glossy-sets --width "$width" --height "$height" --exposure "$exposure" \
    --out "$out/reference" --stats "$out/reference/stats.json" > "$out/reference/log" 2>&1
  reference=$out/reference/frame-000000.png
fi

kind=client
small_budget="--lights 24 --shadows 8 --cluster" big_budget="--lights 216 --shadows 16 --cluster"
[ "$have_client" = 1 ] || { kind=listen small_budget="--lights 24" big_budget="--lights 216"; }
cat > "$out/manifest.json" << EOF
{
  "source": "synth:$map", "animation": "$animation", "stream_lights": $stream_lights,
  "fps": $fps, "frames": $frames, "client_built": $([ "$have_client" = 1 ] && echo true || echo false),
  "take": "$out/take.mcap", "reference": "$reference",
  "replay_node": "node-replay", "replay_of": "node-216",
  "nodes": [
    {"name": "node-24", "kind": "$kind", "input": "relay", "budget": "$small_budget"},
    {"name": "node-216", "kind": "$kind", "input": "relay", "budget": "$big_budget"},
    {"name": "node-replay", "kind": "$kind", "input": "play", "budget": "$big_budget"}
  ]
}
EOF
/usr/bin/python3 tools/demo/demo_report.py report "$out"
status=0
/usr/bin/python3 tools/demo/demo_report.py check "$out/summary.json" || status=1
echo "demo: $(($(date +%s) - start)) s after the build ($(($(date +%s) - t0)) s in all). Outputs:"
[ -f "$out/contact-sheet.png" ] && echo "  contact sheet  $out/contact-sheet.png"
for f in "$out"/*.mp4; do [ -f "$f" ] && echo "  video          $f"; done
command -v ffmpeg >/dev/null || echo "  videos         none: ffmpeg is not installed (deploy/install-deps.sh --all installs it)"
echo "  take (MCAP)    $out/take.mcap  (lightstream-server inspect|play|export it)"
echo "  summary        $out/summary.json, $out/summary.md; logs and frames in $out/<node>/"
exit $status
