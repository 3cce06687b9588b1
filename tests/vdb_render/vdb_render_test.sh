#!/usr/bin/env bash
# OpenVDB's own renderer reads nephele's export: `nephele export --voxel-size KM` gives cubic
# voxels (vdb_render's VolumeRayIntersector takes only uniform voxels) holding extinction in
# 1/km. Renders the Irma frame's clouds from above and checks that the file's voxels are cubic,
# that vdb_render succeeds, and that its picture shows cloud where the model has it (a mirrored
# or shifted picture fails). Skipped (exit 77) when vdb_render (libopenvdb-tools) is not installed.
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
# The voxels are cubic in the file itself (vdb_print's transform).
if ! vdb_print -l "$tmp/irma.vdb" | grep -q "^  voxel size: 4$"; then
  vdb_print -l "$tmp/irma.vdb" | grep -A1 "Transform"
  echo "FAIL: the export's voxels are not 4 km cubes"
  exit 1
fi
# The picture shows cloud where the model has it: pixel (i, j) looks down at the model's pixel
# ((i + 0.5) 3, (j + 0.5) 3) (24 km = 3 pixels of 8 km); its column of Eq. 6's metaball sum
# (sum of density F(b, R), DESIGN.md) decides where cloud must be (the densest columns) and where
# none may be (no metaball reaches it).
python3 - "$tmp/irma.ppm" "$tmp/irma.json" <<'PY'
import json
import math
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
width, height = int(fields[1]), int(fields[2])
pixels = data[pos + 1:]
assert fields[0] == b"P6" and len(pixels) >= width * height * 3, "not a P6 picture"
lit = [[pixels[3 * (j * width + i)] > 8 for i in range(width)] for j in range(height)]
count = sum(map(sum, lit))
print(f"vdb_render: {width}x{height}, {count} of {width * height} pixels show cloud")
if count < width * height // 50:
    print("FAIL: the vdb_render picture is empty")
    sys.exit(1)
column = [[0.0] * width for _ in range(height)]
for ball in json.load(open(sys.argv[2]))["metaballs"]:
    (cx, cy, _), r = ball["center"], ball["radius"]
    for j in range(max(0, math.floor((cy - r) / 3)), min(height, math.ceil((cy + r) / 3) + 1)):
        for i in range(max(0, math.floor((cx - r) / 3)), min(width, math.ceil((cx + r) / 3) + 1)):
            eta2 = 1 - (((i + 0.5) * 3 - cx) ** 2 + ((j + 0.5) * 3 - cy) ** 2) / r ** 2
            if eta2 > 0:
                column[j][i] += ball["density"] * r * (16 / 945) * eta2 ** 2.5 * (35 + 24 * eta2)
peak = max(map(max, column))
cells = [(lit[j][i], column[j][i]) for j in range(height) for i in range(width)]
dense = [shown for shown, c in cells if c > 0.3 * peak]
stray = sum(1 for shown, c in cells if shown and c == 0)
seen = sum(dense) / len(dense)
print(f"vdb_render: {100 * seen:.1f}% of the {len(dense)} densest columns lit, "
      f"{stray} lit pixels where no metaball is")
if seen < 0.9 or stray > 0.02 * count:
    print("FAIL: the vdb_render picture does not show the cloud where the model has it")
    sys.exit(1)
PY
