#!/usr/bin/env bash
# Installs the Debian 12 packages lightstream needs. Run as root (or through sudo). Safe to run
# again: only what is missing is installed.
#
# Usage: deploy/install-deps.sh [--main | --all]
#   --main  what the main job (deploy/demo.sh) builds and runs: compilers, the libraries of
#           lightstream-server and lightstream-client, the demo report's Python modules
#   --all   (default) also what the tests need: GoogleTest, Google Benchmark, the camera SDKs,
#           xvfb, the independent judges (Python ZeroMQ/protobuf, node + the npm MCAP reader),
#           packaging tools, ffmpeg (the demo's MP4s)
set -euo pipefail

set_name=all
case ${1:-} in
  --main) set_name=main ;;
  --all | "") set_name=all ;;
  -h | --help) sed -n '2,11p' "$0"; exit 0 ;;
  *) echo "install-deps.sh: unknown option '$1' (--main or --all)" >&2; exit 2 ;;
esac

main_packages=(
  build-essential cmake ninja-build pkg-config
  # ls_core
  libglm-dev libnanoflann-dev libliquid-dev
  # ls_io and the server (image I/O, the fisheye model)
  libopencv-dev
  nlohmann-json3-dev
  # command lines and logging
  libcli11-dev libspdlog-dev libfmt-dev
  # wire format and network
  libprotobuf-dev protobuf-compiler libzmq3-dev cppzmq-dev
  # recordings (MCAP chunks compressed with zstd)
  libzstd-dev
  # sd_notify for the systemd units
  libsystemd-dev
  # the render client: GL through libepoxy, a GLFW window or headless EGL (Mesa llvmpipe without
  # a GPU), scenes through assimp, PNG and OpenEXR output
  libepoxy-dev libglfw3-dev libegl-dev libgl-dev libgl1-mesa-dri libegl-mesa0 libassimp-dev
  libpng-dev libopenexr-dev
  # the demo's report (contact sheet, errors against the reference)
  python3-numpy python3-matplotlib
)
test_packages=(
  git
  # camera backends (optional at build time, built and tested in CI)
  libaravis-dev libusb-1.0-0-dev aravis-tools libcamera-dev
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev
  # the independent Python subscriber of the tests (Debian interpreter /usr/bin/python3)
  python3-zmq python3-protobuf
  # the window test
  xvfb xauth
  # deployment tests: systemd-analyze, .deb packages (CPack); the demo's videos
  systemd dpkg-dev fakeroot ffmpeg
)

packages=("${main_packages[@]}")
[ "$set_name" = all ] && packages+=("${test_packages[@]}")

if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null; then exec sudo -E bash "$0" "$@"; fi
  echo "install-deps.sh: must run as root (apt-get); try: sudo bash $0" >&2
  exit 1
fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
# The independent MCAP reader of the tests (tests/js) runs on node: Debian's nodejs and npm,
# unless a node is already installed (e.g. from NodeSource).
if [ "$set_name" = all ] && ! command -v node >/dev/null; then missing+=(nodejs npm); fi
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps.sh: all ${#packages[@]} packages ($set_name) present"
else
  echo "install-deps.sh: installing ${#missing[@]} packages ($set_name): ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  log=/tmp/lightstream-apt.log
  echo "install-deps.sh: apt-get update"
  apt-get update -qq
  # Progress: one line per 10 % of the download and of the installation (apt's status lines);
  # apt's own output goes to $log, and is shown if it fails.
  if ! apt-get install -y --no-install-recommends -o APT::Status-Fd=3 "${missing[@]}" \
         3>&1 >"$log" 2>&1 |
       awk -F: '/^(dlstatus|pmstatus)/ {
                  step = ($1 == "dlstatus") ? "download" : "install"; p = int($3)
                  if (step != last_step) { last = -10; last_step = step }
                  if (p >= last + 10) { printf "install-deps.sh: %s %3d%%\n", step, p; last = p; fflush() }
                }'; then
    tail -n 20 "$log" >&2
    echo "install-deps.sh: apt-get install failed (whole log: $log)" >&2
    exit 1
  fi
  echo "install-deps.sh: installed"
fi

[ "$set_name" = all ] || exit 0
# The official TypeScript MCAP reader (@mcap/core, @mcap/nodejs, @mcap/support) at the versions
# of tests/js/package-lock.json. Without it the comparison test skips with a message; with node
# present a failing install is an error here, never a silent skip.
js_dir="$(cd "$(dirname "$0")/.." && pwd)/tests/js"
if command -v node >/dev/null && command -v npm >/dev/null; then
  if [ -d "$js_dir/node_modules" ] && [ "$js_dir/node_modules/.package-lock.json" -nt "$js_dir/package-lock.json" ]; then
    echo "install-deps.sh: $js_dir/node_modules is up to date"
  else
    echo "install-deps.sh: npm ci in $js_dir"
    (cd "$js_dir" && npm ci --no-audit --no-fund) || {
      echo "install-deps.sh: npm ci failed in $js_dir (offline? the MCAP reader test will skip)" >&2
      exit 1
    }
  fi
else
  echo "install-deps.sh: node/npm not available; tests/js not installed (its test will skip)" >&2
fi
