#!/usr/bin/env bash
# Installs what nephele needs, checks the library's layering (scripts/check-layers.py) and the
# formatting (scripts/check-format.sh), builds it with its tests, the Python module and warnings
# as errors, and runs the whole suite with ctest (the pytest suite of tests/python included);
# then the same suite built with AddressSanitizer and UndefinedBehaviorSanitizer (the
# `sanitize` preset); then a short fuzzing run of every reader (scripts/fuzz.sh,
# NEPHELE_FUZZ_SECONDS each, default 60, seed NEPHELE_FUZZ_SEED, default 1). NEPHELE_SKIP_SANITIZE=1 and NEPHELE_SKIP_FUZZ=1 skip them.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
python3 scripts/check-layers.py
bash scripts/check-format.sh
# With the Python module (Debian's python3, not another one first on PATH) and its pytest suite;
# the sanitize and fuzz presets below leave it off (an extension under ASan needs LD_PRELOAD).
bash scripts/build.sh -DNEPHELE_BUILD_TESTS=ON -DNEPHELE_WERROR=ON -DNEPHELE_BUILD_PYTHON=ON \
  -DPython_EXECUTABLE=/usr/bin/python3
ctest --test-dir build --output-on-failure -j "$(nproc)"
if [ "${NEPHELE_SKIP_SANITIZE:-0}" != 1 ]; then
  cmake --preset sanitize
  cmake --build --preset sanitize -j "$(nproc)"
  ctest --preset sanitize -j "$(nproc)"
fi
if [ "${NEPHELE_SKIP_FUZZ:-0}" != 1 ]; then
  NEPHELE_FUZZ_SEED=${NEPHELE_FUZZ_SEED:-1} bash scripts/fuzz.sh "${NEPHELE_FUZZ_SECONDS:-60}"
fi
