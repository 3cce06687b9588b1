#!/usr/bin/env bash
# Installs what nephele needs, builds it, and runs `nephele demo` on the bundled Irma frames.
# Usage: bash scripts/run-demo.sh [OUTPUT_DIR]   (default: nephele-demo)
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
./build/apps/nephele/nephele demo -o "${1:-nephele-demo}"
