#!/usr/bin/env bash
# Installs every Debian 12 package lightstream needs to build, run and test.
# Run as root (or through sudo). Safe to run again: apt-get skips what is installed.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config git
  # ls_core
  libglm-dev libnanoflann-dev libliquid-dev
  # ls_io and the server
  libopencv-dev
  nlohmann-json3-dev
  # command lines and logging
  libcli11-dev libspdlog-dev libfmt-dev
  # camera backends (optional at build time, built in CI)
  libaravis-dev libusb-1.0-0-dev aravis-tools libcamera-dev
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev
  # wire format and network
  libprotobuf-dev protobuf-compiler libzmq3-dev cppzmq-dev
  # recordings (MCAP chunks compressed with zstd)
  libzstd-dev
  # the independent Python subscriber of the tests (Debian interpreter /usr/bin/python3)
  python3-zmq python3-protobuf
  # the render client: GL through libepoxy, a GLFW window or headless EGL (Mesa llvmpipe without
  # a GPU), scenes through assimp, PNG and OpenEXR output; xvfb for the window test
  libepoxy-dev libglfw3-dev libegl-dev libgl-dev libgl1-mesa-dri libegl-mesa0 libassimp-dev
  libpng-dev libopenexr-dev xvfb xauth
  # deployment: sd_notify, systemd-analyze, .deb packages (CPack), the report's plots, videos
  libsystemd-dev systemd dpkg-dev fakeroot python3-matplotlib python3-numpy ffmpeg
)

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
if ! command -v node >/dev/null; then missing+=(nodejs npm); fi
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps.sh: all ${#packages[@]} packages present"
else
  echo "install-deps.sh: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# The official TypeScript MCAP reader (@mcap/core, @mcap/nodejs, @mcap/support) at the versions
# of tests/js/package-lock.json. Without it the comparison test skips with a message; with node
# present a failing install is an error here, never a silent skip.
js_dir="$(cd "$(dirname "$0")/.." && pwd)/tests/js"
if command -v node >/dev/null && command -v npm >/dev/null; then
  echo "install-deps.sh: npm ci in $js_dir"
  (cd "$js_dir" && npm ci --no-audit --no-fund) || {
    echo "install-deps.sh: npm ci failed in $js_dir (offline? the MCAP reader test will skip)" >&2
    exit 1
  }
else
  echo "install-deps.sh: node/npm not available; tests/js not installed (its test will skip)" >&2
fi
