#!/usr/bin/env bash
# OpenVDB's own renderer reads nephele's export: `nephele export --voxel-size KM` gives cubic
# voxels (vdb_render's VolumeRayIntersector takes only uniform voxels) holding extinction in
# 1/km. Renders the Irma frame's clouds from above and checks that vdb_render succeeds and that
# the picture is not empty. Skipped (exit 77) when vdb_render (libopenvdb-tools) is not installed.
set -u
nephele=$1
samples=$2
if ! command -v vdb_render >/dev/null 2>&1; then
  echo "SKIPPED: vdb_render is not installed (apt-get install libopenvdb-tools to run this test)"
  exit 77
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
frame="$samples/irma_goes13_ir_20170907_1215Z.png"
"$nephele" mask "$frame" -o "$tmp/mask.png" --palette-indices 0-9 --bottom-rows 13 --quiet || exit 1
"$nephele" fit "$frame" -o "$tmp/irma.json" --mask "$tmp/mask.png" --pixel-size 8 --max-metaballs 400 --quiet || exit 1
"$nephele" export "$tmp/irma.json" -o "$tmp/irma.vdb" --voxel-size 4 --quiet || exit 1
# The field is 5760 x 3840 km (y north is negative: the image's rows run south); look down at it.
# (vdb_render takes the file type from the first dot of the whole path, and mktemp's folder has
# one: run it inside the folder.)
if ! (cd "$tmp" && vdb_render irma.vdb irma.ppm -camera ortho -frame 5760 -translate 2880,-1920,500 \
  -lookat 2880,-1920,0 -up 0,1,0 -res 240x160 -absorb 0,0,0 -scatter 1,1,1 -light 0.3,0.3,1,1,1,1 -step 1 \
  -shadowstep 2 -cpus 2 >log 2>&1); then
  cat "$tmp/log"
  echo "FAIL: vdb_render failed on the export"
  exit 1
fi
python3 - "$tmp/irma.ppm" <<'PY'
import sys
data = open(sys.argv[1], "rb").read()
# P6 header: magic, width, height, maxval, then one whitespace byte.
fields, pos = [], 0
while len(fields) < 4:
    while data[pos:pos + 1].isspace():
        pos += 1
    start = pos
    while not data[pos:pos + 1].isspace():
        pos += 1
    fields.append(data[start:pos])
pixels = data[pos + 1:]
width, height = int(fields[1]), int(fields[2])
assert fields[0] == b"P6" and len(pixels) >= width * height * 3, "not a P6 picture"
lit = sum(1 for i in range(0, width * height * 3, 3) if pixels[i] > 8)
print(f"vdb_render: {width}x{height}, {lit} of {width * height} pixels show cloud")
if lit < width * height // 50:
    print("FAIL: the vdb_render picture is empty")
    sys.exit(1)
PY
