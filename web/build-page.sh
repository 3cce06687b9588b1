#!/usr/bin/env bash
# Builds the viewer's page (run by web/CMakeLists.txt): `npm ci` of web/package-lock.json into
# NPM_DIR (once per lock file), then esbuild bundles web/src into PAGE_DIR/viewer.js beside a copy
# of web/index.html. When npm cannot install (no registry, no cache) it warns and leaves the page
# unbuilt, so the rest of nephele still builds; `nephele view` then says the page is missing.
# Usage: build-page.sh WEB_DIR NPM_DIR PAGE_DIR
set -euo pipefail
web=$1 npm_dir=$2 page=$3
mkdir -p "$npm_dir" "$page"
if ! cmp -s "$web/package-lock.json" "$npm_dir/package-lock.json" || [ ! -x "$npm_dir/node_modules/.bin/esbuild" ]; then
  cp "$web/package.json" "$web/package-lock.json" "$npm_dir/"
  if ! npm ci --prefix "$npm_dir" --no-audit --no-fund --loglevel=error; then
    rm -f "$npm_dir/package-lock.json"
    echo "nephele viewer: warning: npm ci failed: the viewer's page (nephele view) is not built" >&2
    exit 0
  fi
fi
rm -f "$page/viewer.js"
NODE_PATH=$npm_dir/node_modules "$npm_dir/node_modules/.bin/esbuild" "$web/src/main.js" --bundle --minify \
  --format=iife --target=es2020 --outfile="$page/viewer.js" --log-level=warning
cp "$web/index.html" "$page/index.html"
