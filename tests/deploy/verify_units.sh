#!/usr/bin/env bash
# Every systemd unit of deploy/systemd passes `systemd-analyze verify` with nothing to say, and
# `systemd-analyze security` rates its sandbox at or below a threshold.
#
# Usage: verify_units.sh UNIT_DIR BIN_DIR CLIENT_BUILT(0|1) [MAX_EXPOSURE]
#   UNIT_DIR      configured units (build/deploy/systemd, or an extracted package's
#                 usr/lib/systemd/system)
#   BIN_DIR       where lightstream-server and lightstream-client are here
#   CLIENT_BUILT  1: lightstream-client must be in BIN_DIR; 0: the client unit is verified
#                 against a stand-in executable (its ExecStart= path is all that differs)
#   MAX_EXPOSURE  systemd's exposure rating (0.0 .. 10.0) a unit may have at most (2.5)
#
# What verify checks (systemd 252): every key and value parses (an unknown key, a bad value, a
# bad specifier is a warning, printed, exit status still 0: so any output fails here), the
# ExecStart= binaries exist and are executable, the units referenced (After=, Wants=, WantedBy=)
# exist, man pages named in Documentation= exist (--man=no: our docs are a file:// page). It
# does not read EnvironmentFile= or LoadCredential= files (they exist only on a deployed host).
# The ExecStart= paths name the install prefix, so each unit is verified in a copy whose
# lightstream-* paths point at BIN_DIR.
set -euo pipefail
unit_dir=$1 bin_dir=$2 client_built=$3 max_exposure=${4:-2.5}
# systemd-analyze takes the threshold in tenths (0..100).
threshold=$(awk -v x="$max_exposure" 'BEGIN { printf "%d", x * 10 }')
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$tmp/units" "$tmp/standin"

shopt -s nullglob
units=("$unit_dir"/lightstream-*.service)
[ ${#units[@]} -ge 4 ] || { echo "FAIL: expected 4 units in $unit_dir, found ${#units[@]}"; exit 1; }

client_bin="$bin_dir/lightstream-client"
if [ ! -x "$client_bin" ]; then
  if [ "$client_built" = 1 ]; then
    echo "FAIL: the client is built in this tree but $client_bin is missing"; exit 1
  fi
  # A server-only build: an executable at the ExecStart path, so verify checks the unit itself.
  client_bin="$tmp/standin/lightstream-client"
  printf '#!/bin/sh\nexit 0\n' > "$client_bin"
  chmod +x "$client_bin"
  echo "note: lightstream-client is not built here: its unit is verified against a stand-in"
fi
[ -x "$bin_dir/lightstream-server" ] || { echo "FAIL: $bin_dir/lightstream-server missing"; exit 1; }

for u in "${units[@]}"; do
  name=$(basename "$u")
  grep -q '^ExecStart=.*/lightstream-\(server\|client\)' "$u" ||
    { echo "FAIL: $name: no ExecStart= of a lightstream binary"; exit 1; }
  sed -E -e "s#[^ =\"']*/lightstream-server( |$)#$bin_dir/lightstream-server\1#g" \
         -e "s#[^ =\"']*/lightstream-client( |$)#$client_bin\1#g" "$u" > "$tmp/units/$name"
done

status=0
for u in "$tmp"/units/*.service; do
  name=$(basename "$u")
  out=$(systemd-analyze verify --man=no "$u" 2>&1) || { echo "$out"; echo "FAIL: $name: verify exit status"; status=1; continue; }
  if [ -n "$out" ]; then
    echo "$out"; echo "FAIL: $name: verify reported the lines above"; status=1; continue
  fi
  # The sandbox, as systemd rates it (0 = locked down .. 10 = fully exposed).
  sec=$(systemd-analyze security --offline=yes --threshold="$threshold" "$u" 2>&1) ||
    { echo "$sec" | tail -n 5; echo "FAIL: $name: exposure above $max_exposure"; status=1; continue; }
  level=$(echo "$sec" | grep -o 'Overall exposure level for .*' || true)
  echo "ok: $name verified; ${level:-exposure not rated}"
done

# The check must be able to fail: a copy with an unknown key and a missing binary.
bad="$tmp/units/lightstream-broken.service"
sed -e 's#^ExecStart=[^ ]*#ExecStart=/nonexistent/lightstream-server#' -e '/^\[Service\]/a NoSuchKey=1' \
  "$tmp/units/lightstream-serve.service" > "$bad"
out=$(systemd-analyze verify --man=no "$bad" 2>&1 || true)
if ! echo "$out" | grep -q "NoSuchKey" || ! echo "$out" | grep -q "nonexistent"; then
  echo "$out"; echo "FAIL: verify did not report a broken unit: this check would be blind"; status=1
else
  echo "ok: a broken unit is reported (negative control)"
fi
exit $status
