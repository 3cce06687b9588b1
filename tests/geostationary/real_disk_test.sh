#!/usr/bin/env bash
# The real MTG-I1 disk (data/samples), fitted with --colour-table geoips-infrared and
# --projection geostationary, rendered on the globe from the satellite's own position: the
# render, looked up along each pixel's line of sight, correlates >= 0.9 with the disk's
# intensities (scripts/geostationary_correlation.py; docs/geostationary.md). Skipped (77)
# without numpy or ffmpeg.
# shellcheck source=mtg_disk_common.sh
source "$(dirname "$0")/mtg_disk_common.sh"
# The disk's limb is 488 px from its centre (FCI's fixed grid over 1000 px; its alpha stops
# short, at 79 degrees of satellite zenith: docs/geostationary.md, "Landmarks").
"$nephele" fit "$disk" --colour-table geoips-infrared --projection geostationary --sub-lon 0 --heights ir \
    --disk 500,500,488 --background local --max-metaballs 6000 -o "$tmp/mtg.json" -q
grep -q '"type": "geostationary"' "$tmp/mtg.json"
# The camera at the satellite (0 N 0 E, 35,786 km), the disk's 488 px radius over 500 px:
# fov = 2 atan(500 tan(asin(6371 / 42157)) / 488) = 17.805 degrees; the sun over the disk.
"$nephele" render "$tmp/mtg.json" --view globe --eye-latlon 0,0 --altitude 35786 --sun-latlon 0,0 \
    --size 500x500 --fov 17.805 --extinction 25 --exposure -2 -o "$tmp/globe.png" -q
out=$($python "$root/scripts/geostationary_correlation.py" "$disk" "$tmp/globe.png" 0 500,500,488 17.805)
echo "$out"
$python -c "import sys; c = float('$out'.split()[1]); sys.exit(0 if c >= 0.9 else 1)" || {
  echo "FAIL: correlation below 0.9"
  exit 1
}
# The flat satellite view of the model is the disk in its own pixels.
"$nephele" render "$tmp/mtg.json" --view satellite --size 250x250 -o "$tmp/sat.png" -q
echo "PASS"
