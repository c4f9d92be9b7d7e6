#!/bin/bash
# Measures the client's frame-time budget on a stream whose light count changes: serve (synth
# park.exr, 10 fps) on one port, restarted with 72, 648 and 216 lights while lightstream-client
# --frame-ms T stays connected; then prints per-phase numbers from --stats' budget.windows.
# Not a ctest (it takes minutes and its numbers depend on the host). Usage:
#   tests/client/measure_budget.sh [BUILD_DIR] [T_MS] [PORT] [OUT_DIR]
set -u
here=$(cd "$(dirname "$0")/../.." && pwd)
B=${1:-$here/build}/bin; T=${2:-200}; PORT=${3:-46110}; OUT=${4:-$(mktemp -d)}
EP=tcp://127.0.0.1:$PORT; PHASE_S=(40 50 40); LIGHTS=(72 648 216)
mkdir -p "$OUT"
"$B/lightstream-client" --headless --connect "$EP" --frame-ms "$T" --width 160 --height 120 \
  --shadows 16 --timeout 60 --stats "$OUT/stats.json" > "$OUT/client.log" 2>&1 &
client=$!
for i in 0 1 2; do
  "$B/lightstream-server" serve --source "synth:$here/data/hdri/park.exr" --bind "$EP" --fps 10 \
    --lights "${LIGHTS[$i]}" > "$OUT/serve-${LIGHTS[$i]}.log" 2>&1 &
  server=$!
  sleep "${PHASE_S[$i]}"
  [ "$i" = 2 ] && { kill -TERM "$client"; wait "$client"; }
  kill "$server"; wait "$server"
done
/usr/bin/python3 - "$OUT" "$T" <<'PY'
import json, re, statistics as st, sys
out, target = sys.argv[1], float(sys.argv[2])
j = json.load(open(out + "/stats.json"))
log = open(out + "/client.log").read()
starts = [0] + [int(x) for x in re.findall(r"resuming at frame (\d+)", log)] + [10**12]
w, tr = j["budget"]["windows"], j["budget"]["trace"]
print(f"frames {j['frames']}, fps {j['fps']:.2f}, frame_ms {j['frame_ms']}, latency {j['latency_ms']}, "
      f"bytes/s {j['bytes_per_second']:.0f}, gl_errors {j['gl_errors']}, rejected {j['rejected']}")
for a, b in zip(starts, starts[1:]):
    ws = [x for x in w if a < x[0] <= b]
    if not ws:
        continue
    meds = sorted(x[3] for x in ws)
    ch = [t for t in tr if a < t[0] <= b]
    lv, sh = [x[1] for x in ws], [x[2] for x in ws]
    print(f"frames {a}-{min(b, j['frames'])}: {len(ws)} windows, median {st.median(meds):.1f} ms, "
          f"p90 {meds[int(0.9 * len(meds))]:.1f} ms, over T {sum(m > target for m in meds)}, "
          f"changes {len(ch)}, lights {st.median(lv)} ({min(lv)}-{max(lv)}), "
          f"shadows {st.median(sh)} ({min(sh)}-{max(sh)})")
    print("  trace:", " ".join(f"{t[0]}:{t[1]}/{t[2]}" for t in ch))
PY
