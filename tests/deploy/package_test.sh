#!/usr/bin/env bash
# The .deb packages (cmake/Packaging.cmake) build with cpack, extract with dpkg-deb -x, and
# their binaries run (--help) with the libraries the package depends on; the packaged units
# point at the packaged binaries and pass verify_units.sh.
#
# Usage: package_test.sh BUILD_DIR CLIENT_BUILT(0|1)
#   CLIENT_BUILT 1: the lightstream-client target exists, so its package must exist and hold it;
#                0: only the server package is expected (and a client package must not appear).
set -euo pipefail
build=$1 client_built=$2
here=$(cd "$(dirname "$0")" && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# The packages' install prefix (/usr unless the build chose another).
prefix=$(sed -n 's/^set(CPACK_PACKAGING_INSTALL_PREFIX "\(.*\)")$/\1/p' "$build/CPackConfig.cmake")
[ -n "$prefix" ] || { echo "FAIL: no CPACK_PACKAGING_INSTALL_PREFIX in $build/CPackConfig.cmake"; exit 1; }
echo "cpack in $tmp (prefix $prefix)"
(cd "$tmp" && cpack --config "$build/CPackConfig.cmake" -B "$tmp/out" > "$tmp/cpack.log" 2>&1) ||
  { cat "$tmp/cpack.log"; echo "FAIL: cpack"; exit 1; }

check_package() {  # component package-name binary
  local component=$1 name=$2 binary=$3
  shopt -s nullglob
  local debs=("$tmp"/out/"$name"_*.deb)
  [ ${#debs[@]} -eq 1 ] || { ls "$tmp/out"; echo "FAIL: expected one ${name}_*.deb"; exit 1; }
  local deb=${debs[0]} root="$tmp/root-$component"
  echo "== $(basename "$deb") ($(stat -c %s "$deb") bytes)"
  dpkg-deb --info "$deb" > "$tmp/info-$component"
  local depends
  depends=$(sed -n 's/^ Depends: //p' "$tmp/info-$component")
  echo "Depends: $depends"
  # dpkg-shlibdeps found the shared libraries (libc at least), and systemd for the units.
  grep -q 'libc6' <<< "$depends" || { echo "FAIL: $name: no libc6 in Depends"; exit 1; }
  grep -q 'systemd' <<< "$depends" || { echo "FAIL: $name: no systemd in Depends"; exit 1; }
  grep -q "^ Package: $name\$" "$tmp/info-$component" || { echo "FAIL: package name"; exit 1; }
  local control
  control=$(dpkg-deb --ctrl-tarfile "$deb" | tar -t)  # whole, not cut short by grep -q (pipefail)
  for script in postinst prerm postrm conffiles; do
    grep -qx "\./$script" <<< "$control" || { echo "FAIL: $name: no $script in control"; exit 1; }
  done
  dpkg-deb -x "$deb" "$root"
  local exe="$root$prefix/bin/$binary"
  [ -x "$exe" ] || { find "$root" -type f; echo "FAIL: $name: no $prefix/bin/$binary"; exit 1; }
  local libs
  libs=$(ldd "$exe")
  if grep -q "not found" <<< "$libs"; then
    grep "not found" <<< "$libs"; echo "FAIL: $binary: missing shared libraries"; exit 1
  fi
  local help
  help=$("$exe" --help 2>&1) || { echo "$help"; echo "FAIL: $binary --help exit status"; exit 1; }
  sed -n 1,3p <<< "$help"
  # The packaged units name the packaged binary (the prefix of the package).
  local units=("$root$prefix"/lib/systemd/system/lightstream-*.service)
  [ ${#units[@]} -ge 1 ] || { echo "FAIL: $name: no systemd units"; exit 1; }
  for u in "${units[@]}"; do
    grep -q "^ExecStart=.*$prefix/bin/$binary " "$u" ||
      { grep ExecStart "$u"; echo "FAIL: $(basename "$u") does not start $prefix/bin/$binary"; exit 1; }
    echo "unit: $(basename "$u")"
  done
  for c in $(dpkg-deb --ctrl-tarfile "$deb" | tar -xO ./conffiles); do
    [ -f "$root$c" ] || { echo "FAIL: conffile $c not in the package"; exit 1; }
  done
}

check_package server lightstream-server lightstream-server
grep -q "serve" <<< "$("$tmp/root-server$prefix/bin/lightstream-server" --help)" ||
  { echo "FAIL: lightstream-server --help lists no serve"; exit 1; }
if [ "$client_built" = 1 ]; then
  check_package client lightstream-client lightstream-client
  client_bin="$tmp/root-client$prefix/bin"
  # The packaged client renders its built-in scene from the packaged model (--data-dir, as its
  # unit passes it), headless, from a light list: one frame, no GL errors.
  share="$tmp/root-client$prefix/share/lightstream"
  [ -s "$share/models/bunny.glb" ] || { echo "FAIL: no models/bunny.glb in the client package"; exit 1; }
  grep -q -- "--data-dir $prefix/share/lightstream " "$tmp/root-client$prefix/lib/systemd/system/lightstream-client.service" ||
    { echo "FAIL: the client unit does not pass --data-dir $prefix/share/lightstream"; exit 1; }
  printf '{"lights": [{"direction": [0.6, 0.0, 0.8], "rgb": [1, 1, 1]}]}' > "$tmp/one.json"
  "$client_bin/lightstream-client" --lights-json "$tmp/one.json" --headless --frames 1 \
    --width 32 --height 24 --data-dir "$share" --out "$tmp/frame" --stats "$tmp/frame.json" -q ||
    { echo "FAIL: the packaged client did not render"; exit 1; }
  [ -s "$tmp/frame/frame-000000.png" ] || { echo "FAIL: the packaged client wrote no frame"; exit 1; }
  grep -q '"gl_errors": 0' "$tmp/frame.json" || { cat "$tmp/frame.json"; echo "FAIL: GL errors"; exit 1; }
  echo "ok: the packaged client rendered its built-in scene from $prefix/share/lightstream"
else
  stray=("$tmp"/out/lightstream-client_*.deb)  # nullglob: empty when there is none
  if [ ${#stray[@]} -gt 0 ]; then
    echo "FAIL: a client package without a client target"; exit 1
  fi
  echo "note: no lightstream-client target in this build: client package not expected"
  client_bin=""
fi

# The packaged units, verified against the packaged binaries.
mkdir -p "$tmp/units" "$tmp/bin"
cp "$tmp"/root-*"$prefix"/lib/systemd/system/lightstream-*.service "$tmp/units/"
cp "$tmp/root-server$prefix/bin/lightstream-server" "$tmp/bin/"
[ -n "$client_bin" ] && cp "$client_bin/lightstream-client" "$tmp/bin/"
if [ "$client_built" = 0 ]; then
  # The client unit is not in a package yet: take the configured one from the build.
  cp "$build/deploy/systemd/lightstream-client.service" "$tmp/units/"
fi
bash "$here/verify_units.sh" "$tmp/units" "$tmp/bin" "$client_built"
echo "ok: packages built, extracted and run"
