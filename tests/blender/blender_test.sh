#!/usr/bin/env bash
# Imports a nephele OpenVDB export into Blender headless and checks that Cycles renders the
# cloud. Skipped (exit 77) when Blender is not installed.
set -u
nephele=$1
samples=$2
script=$3
if ! command -v blender >/dev/null 2>&1; then
  echo "SKIPPED: blender is not installed (apt-get install blender to run this test)"
  exit 77
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
frame="$samples/irma_goes13_ir_20170907_1215Z.png"
"$nephele" mask "$frame" -o "$tmp/mask.png" --palette-indices 0-9 --bottom-rows 13 --quiet || exit 1
"$nephele" fit "$frame" -o "$tmp/irma.json" --mask "$tmp/mask.png" --pixel-size 8 --max-metaballs 800 --quiet || exit 1
"$nephele" export "$tmp/irma.json" -o "$tmp/irma.vdb" --quiet || exit 1
blender -b --factory-startup --python "$script" -- "$tmp/irma.vdb" "$tmp/irma_blender.png" --check 2>&1 | grep "nephele volume"
status=${PIPESTATUS[0]}
[ -s "$tmp/irma_blender.png" ] || { echo "FAIL: no render"; exit 1; }
exit "$status"
