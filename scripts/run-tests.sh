#!/usr/bin/env bash
# Installs what nephele needs, builds it with its tests, and runs the whole suite with ctest;
# then the same suite built with AddressSanitizer and UndefinedBehaviorSanitizer (the
# `sanitize` preset). NEPHELE_SKIP_SANITIZE=1 skips the second pass.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh -DNEPHELE_BUILD_TESTS=ON
ctest --test-dir build --output-on-failure -j "$(nproc)"
if [ "${NEPHELE_SKIP_SANITIZE:-0}" != 1 ]; then
  cmake --preset sanitize
  cmake --build --preset sanitize -j "$(nproc)"
  ctest --preset sanitize -j "$(nproc)"
fi
