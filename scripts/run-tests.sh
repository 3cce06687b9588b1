#!/usr/bin/env bash
# Installs what nephele needs, builds it with its tests, and runs the whole suite with ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh -DNEPHELE_BUILD_TESTS=ON
ctest --test-dir build --output-on-failure -j "$(nproc)"
