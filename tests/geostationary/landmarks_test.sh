#!/usr/bin/env bash
# The coasts of the Blue Marble ground as nephele puts it on the sphere line up with the real
# MTG-I1 disk (issue 19): a geostationary model with no metaballs (a threshold above every
# pixel) rendered from the satellite is looked up along each pixel's line of sight, and on 8
# cloud-free coasts the shift of the ground against the disk (cross-correlation of gradient
# magnitudes) is within 1 px of zero (the fixed grid on WGS84, its points at their geodetic
# latitudes on nephele's sphere)
# (scripts/geostationary_landmarks.py; docs/geostationary.md). A negative control: the ground
# rolled 3 map pixels (59 km) east must fail. Skipped (77) without numpy or ffmpeg.
# shellcheck source=mtg_disk_common.sh
source "$(dirname "$0")/mtg_disk_common.sh"
ground=$root/data/samples/background_nasa_bmng_august_2048x1024.png
# The disk is FCI's full fixed grid (+-5568 km of h x scan angle) resampled to 1000 px: 11.136
# km a pixel, the limb of WGS84 asin(6378.137 / 42164.137) / (11.136 / 35786) = 488.0 px
# from the centre. Its alpha stops at 479 px (GeoIPS masks the view beyond ~80 degrees of
# satellite zenith), so the disk is given, not found.
circle=500,500,488
"$nephele" fit "$disk" --colour-table geoips-infrared --projection geostationary --sub-lon 0 --disk $circle \
    --threshold 1 --detail none -o "$tmp/ground.json" -q
grep -q '"type": "geostationary"' "$tmp/ground.json"
grep -q '"metaballs": \[\]' "$tmp/ground.json"
fov=$($python -c "import sys; sys.path.insert(0, '$root/scripts'); import geostationary_correlation as g; print(f'{g.fov_for_disk(1000, 488):.6f}')")
render() {  # GROUND OUT: the ground alone from the satellite, the sun overhead, flat light
  "$nephele" render "$tmp/ground.json" --view globe --eye-latlon 0,0 --altitude 35786 --sun-latlon 0,0 \
      --size 1000x1000 --fov "$fov" --ground "$1" --ambient 1 --no-atmosphere -o "$2" -q
}
render "$ground" "$tmp/globe.png"
$python "$root/scripts/geostationary_landmarks.py" "$disk" "$tmp/globe.png" $circle "$fov" || {
  echo "FAIL: the ground's coasts are off the disk's"
  exit 1
}
# The negative control: the Blue Marble rolled 3 columns east.
ffmpeg -v error -y -i "$ground" -filter_complex \
    "[0]split[a][b];[a]crop=3:ih:iw-3:0[l];[b]crop=iw-3:ih:0:0[r];[l][r]hstack" "$tmp/rolled.png"
render "$tmp/rolled.png" "$tmp/rolled_globe.png"
if $python "$root/scripts/geostationary_landmarks.py" "$disk" "$tmp/rolled_globe.png" $circle "$fov" >"$tmp/rolled.txt"; then
  cat "$tmp/rolled.txt"
  echo "FAIL: a ground rolled 3 map pixels east passes too"
  exit 1
fi
echo "PASS (and the rolled ground fails: $(grep -c '^FAIL' "$tmp/rolled.txt") landmarks off)"
