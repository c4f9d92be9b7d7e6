#!/usr/bin/env bash
# The main job, shortened (deploy/demo.sh --no-install --no-build, 40 frames, free ports): it
# exits 0, its summary passes demo_report.py check (every node got frames, the replay matched the
# recording, errors within their bounds) and it wrote what it says: the take, and with a render
# client the contact sheet, the reference and (with ffmpeg) an MP4 per node.
#
# Usage: demo_test.sh SOURCE_DIR OUT_DIR
set -euo pipefail
src=$1 out=$2
rm -rf "$out"
rc=0
bash "$src/deploy/demo.sh" --no-install --no-build --frames 40 --port 0 --out "$out" \
  > "$out.log" 2>&1 || rc=$?
cat "$out.log"
[ "$rc" = 0 ] || { echo "FAIL: demo.sh exit status $rc"; exit 1; }
/usr/bin/python3 "$src/tools/demo/demo_report.py" check "$out/summary.json" ||
  { echo "FAIL: the summary does not pass the check"; exit 1; }
[ -s "$out/take.mcap" ] || { echo "FAIL: no take"; exit 1; }
grep -q '^| node-24 ' "$out/summary.md" || { echo "FAIL: no summary table"; exit 1; }
if /usr/bin/python3 -c 'import json,sys; sys.exit(0 if json.load(open(sys.argv[1]))["client_built"] else 1)' \
     "$out/summary.json"; then
  for f in contact-sheet.png reference/frame-000000.png; do
    [ -s "$out/$f" ] || { echo "FAIL: no $f"; exit 1; }
  done
  [ "$(head -c 4 "$out/contact-sheet.png" | tail -c 3)" = PNG ] || { echo "FAIL: contact sheet is no PNG"; exit 1; }
  if command -v ffmpeg > /dev/null; then
    for n in node-24 node-216 node-replay; do
      [ -s "$out/$n.mp4" ] || { echo "FAIL: no $n.mp4 although ffmpeg is here"; exit 1; }
    done
  fi
  grep -q "contact sheet  $out/contact-sheet.png" "$out.log" || { echo "FAIL: paths not printed"; exit 1; }
else
  echo "note: no render client in this build: the listen-based demo was checked"
fi
echo "ok: the shortened demo ran and its summary passes"
