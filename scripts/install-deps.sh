#!/usr/bin/env bash
# Installs every Debian 12 package nephele needs to build, test and run its demo.
# Idempotent: packages already present are left alone; `apt-get update` runs only when needed.
set -euo pipefail

packages=(
  build-essential cmake pkg-config git
  libgdal-dev gdal-bin              # satellite and plain images in (PNG, JPEG, GIF, GeoTIFF, NetCDF)
  libpng-dev                        # PNG out
  libopenexr-dev                    # EXR out (linear radiance)
  libtbb-dev                        # threads
  libcli11-dev                      # command line
  nlohmann-json3-dev                # model and report files
  libspdlog-dev libfmt-dev          # messages
  libeigen3-dev                     # least squares
  libopencv-dev                     # optical flow between frames (DIS)
  libtinyxml2-dev                   # SVG flow curves
  ffmpeg                            # H.264 video of animations
  gnuplot-nox                       # PNG plots (fit --plot, benchmarks)
  libopenvdb-dev libboost-iostreams-dev libopenvdb-tools  # OpenVDB export (vdb_print for tests)
  libgtest-dev libgmock-dev         # tests
  python3                           # tests: the bad-input catalogue (tests/bad)
  clang libclang-rt-14-dev          # fuzzing (libFuzzer) of the readers, scripts/fuzz.sh
  clang-format                      # the formatting check (scripts/check-format.sh, .clang-format)
  libbenchmark-dev                  # benchmarks
  pybind11-dev python3-dev python3-numpy python3-pytest  # the Python module (python/) and its tests
  python3-xarray python3-netcdf4    # its DataArray tests and docs/python.md's example (NetCDF through xarray)
  chromium                          # the browser viewer's tests (tests/viewer: headless, SwiftShader's WebGL2)
)
# The viewer's page is built with node and npm (web/: npm ci, esbuild): Debian's, unless a node is
# already on the PATH (a newer one installed by other means is used as it is).
command -v node >/dev/null 2>&1 || packages+=(nodejs npm)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages already installed"
  exit 0
fi

SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
echo "install-deps: installing ${missing[*]}"
# Update the package lists when they are absent or older than a day.
if [ -z "$(find /var/lib/apt/lists -maxdepth 1 -name '*Packages*' -mtime -1 2>/dev/null | head -n 1)" ]; then
  $SUDO apt-get update -q
fi
if ! $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"; then
  $SUDO apt-get update -q
  $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
fi
