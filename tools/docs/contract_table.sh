#!/usr/bin/env bash
# The contract table of the closing note and docs/usage.md: each command's answer to bad input
# (exit status, stderr lines, the first line), for the programs in BIN_DIR.
# Usage: tools/docs/contract_table.sh BIN_DIR [DATA_DIR]
set -uo pipefail
bin=${1:?usage: contract_table.sh BIN_DIR [DATA_DIR]}
data=${2:-$(cd "$(dirname "$0")/../.." && pwd)/data}
park=$data/hdri/park.exr
tmp=$(mktemp -d)
printf 'x' > "$tmp/tiny.png"
head -c 30 /dev/urandom > "$tmp/30bytes.mcap"
/usr/bin/python3 -c "
import struct, zlib
w, h = 100, 37
raw = b''.join(b'\x00' + bytes([128, 128, 128]) * w for _ in range(h))
def chunk(t, d): return struct.pack('>I', len(d)) + t + d + struct.pack('>I', zlib.crc32(t + d) & 0xffffffff)
png = b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', struct.pack('>IIBBBBB', w, h, 8, 2, 0, 0, 0)) + chunk(b'IDAT', zlib.compress(raw)) + chunk(b'IEND', b'')
open('$tmp/8bit.png', 'wb').write(png)"
printf '[serve]\nlihgts = 72\nframes = 1\n' > "$tmp/typo.toml"
S="$bin/lightstream-server"
C="$bin/lightstream-client"
# A live server for the readers' rows (listen, the client, record, play's take).
"$S" serve --source "synth:$park" --fps 10 --lights 648 --bind tcp://127.0.0.1:45792 > "$tmp/serve.log" 2>&1 &
serve_pid=$!
trap 'kill $serve_pid 2>/dev/null; rm -rf "$tmp"' EXIT
for _ in $(seq 100); do grep -q "^serving" "$tmp/serve.log" && break; sleep 0.2; done
"$S" record --connect tcp://127.0.0.1:45792 --out "$tmp/take.mcap" --duration 3 > "$tmp/record.log" 2>&1 ||
  { echo "contract_table.sh: the take for play's rows was not recorded:" >&2; cat "$tmp/record.log" >&2; }
rows=(
  "S|(no command)|"
  "S|sample --lights abc|sample --lights abc $park"
  "S|sample --lights -5|sample --lights -5 $park"
  "S|sample --lights 0|sample --lights 0 $park"
  "S|sample 8-bit PNG|sample $tmp/8bit.png"
  "S|serve --bind tcp://127.0.0.1:99999|serve --source synth:$park --frames 1 --bind tcp://127.0.0.1:99999"
  "S|serve --bind tcp://nonsense|serve --source synth:$park --frames 1 --bind tcp://nonsense"
  "S|serve --bind tcp://localhost:PORT|serve --source synth:$park --frames 1 --bind tcp://localhost:45791"
  "S|serve config typo lihgts|serve --source synth:$park --bind tcp://127.0.0.1:* --config $tmp/typo.toml"
  "S|listen --lights -5|listen --connect tcp://127.0.0.1:45792 --lights -5 --frames 2 -q"
  "S|listen --layers -3|listen --connect tcp://127.0.0.1:45792 --layers -3 --frames 2 -q"
  "S|listen --level 9 (5 levels)|listen --connect tcp://127.0.0.1:45792 --level 9 --frames 2 -q"
  "S|listen --connect tcp://localhost:PORT|listen --connect tcp://localhost:45792 --frames 2 -q"
  "S|relay --connect nonsense|relay --connect nonsense --duration 0.1"
  "S|record from no server|record --connect tcp://127.0.0.1:45793 --out $tmp/empty.mcap --duration 1"
  "S|inspect a 30-byte file|inspect $tmp/30bytes.mcap"
  "S|inspect the take record left|inspect $tmp/empty.mcap"
  "S|play --start past the end|play $tmp/take.mcap --start 100 --bind tcp://127.0.0.1:*"
  "S|play --bind tcp://*:PORT (no CURVE)|play $tmp/take.mcap --bind tcp://*:45795 --end 0.5"
  "S|play a 30-byte file|play $tmp/30bytes.mcap --bind tcp://127.0.0.1:*"
  "S|keygen over an existing pair|keygen $tmp/k"
  "S|calibrate (no command)|calibrate"
  "C|client --lights -5|--connect tcp://127.0.0.1:45792 --lights -5 --headless --frames 1 --width 64 --height 48"
  "C|client --lights 0|--connect tcp://127.0.0.1:45792 --lights 0 --headless --frames 1 --width 64 --height 48"
  "C|client --lights abc|--connect tcp://127.0.0.1:45792 --lights abc --headless --frames 1"
  "C|client --level 9 (5 levels)|--connect tcp://127.0.0.1:45792 --level 9 --headless --frames 1 --width 64 --height 48"
  "C|client --format exr --tonemap reinhard|--connect tcp://127.0.0.1:45792 --format exr --tonemap reinhard --headless --frames 1"
)
"$S" keygen "$tmp/k" > /dev/null 2>&1
echo "| command and bad input | exit | stderr lines | first line |"
echo "|---|---|---|---|"
for row in "${rows[@]}"; do
  IFS='|' read -r prog label args <<< "$row"
  exe=$S; [ "$prog" = C ] && exe=$C
  [ -x "$exe" ] || continue
  # shellcheck disable=SC2086
  timeout 20 "$exe" $args < /dev/null > "$tmp/out" 2> "$tmp/err"
  status=$?
  lines=$(grep -c . "$tmp/err")
  first=$(grep -v ': warning: ' "$tmp/err" | head -n 1 | sed "s|$tmp|TMP|g; s|$data|DATA|g" | cut -c1-150 | sed 's/|/\\|/g')
  echo "| \`$label\` | $status | $lines | $first |"
done
