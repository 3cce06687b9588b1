#!/usr/bin/env bash
# GOES-R ABI NetCDF (issue 19): `nephele fit 'NETCDF:"file.nc":CMI' --projection geostationary`
# with no --sub-lon, --sweep or --disk takes the satellite and the disk from the file's
# goes_imager_projection and its int16-packed x/y scan angles, and clouds at known latitudes
# and longitudes land there (docs/geostationary.md). The files are written by
# make_goesr_netcdf.py in NOAA's layout; goesr_check.py asserts the model's "projection" and
# pixel_size_km, maps the markers' metaballs back through the model's fixed grid and checks that
# a wrong sub-satellite longitude, sweep, disk centre or scale would have been caught.
# Skipped (77) without numpy and netCDF4 for /usr/bin/python3.
set -euo pipefail
nephele=$1 root=$2
python=/usr/bin/python3
here=$root/tests/geostationary
$python -c "import numpy, netCDF4" 2>/dev/null || { echo "no numpy/netCDF4 for $python: skipped"; exit 77; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# run NAME GRID MARKERS...: write the file, fit it, check the model.
run() {
  local name=$1 grid=$2
  shift 2
  local markers=()
  for m in "$@"; do markers+=("--marker=$m"); done
  echo "== $name ($grid; markers: $*)"
  # shellcheck disable=SC2086  # the grid is words
  $python "$here/make_goesr_netcdf.py" "$tmp/$name.nc" $grid "${markers[@]}"
  "$nephele" fit "NETCDF:\"$tmp/$name.nc\":CMI" --projection geostationary --heights ir -o "$tmp/$name.json" \
    --tolerance 1e-9 --max-metaballs 300 -q
  # shellcheck disable=SC2086
  $python "$here/goesr_check.py" "$tmp/$name.json" $grid "${markers[@]}"
}

# The 2 km full disk coarsened 8 times (678 x 678 pixels of 16 km): 25 N 80 W, and clouds toward
# the four quarters of the disk (50 N 30 W, near its corner, is where the sweeps differ most).
run full_disk "--coarsen 8" 25,-80,220 -30,-100,240 50,-30,250 10,-20,250 -45,-40,255
# A 240 x 240 window of the 2 km grid itself (scale_factor 5.6e-05, its own add_offset, as the
# CONUS and mesoscale sectors are): the disk's centre is off the image, at (-1000, 2012).
run window_2km "--coarsen 1 --window 3712,700,240,240" 40,-45,255,7 38,-47,260,7

# L1b radiances (Rad, fill 4095): the same projection, read without --heights ir.
$python "$here/make_goesr_netcdf.py" "$tmp/rad.nc" --coarsen 24 --variable Rad --marker=25,-80,220
"$nephele" fit "NETCDF:\"$tmp/rad.nc\":Rad" --projection geostationary -o "$tmp/rad.json" -q
$python - "$tmp/rad.json" <<'EOF'
import json, math, sys
p = json.load(open(sys.argv[1]))["projection"]
step = float.fromhex((5.6e-05 * 24).hex())
want = [113.0, 113.0, math.asin(6378.137 / (6378.137 + 35786.023)) / step]
ok = p["sub_lon"] == -75 and p["sweep"] == "x" and abs(p["satellite_height_km"] - 35786.023) < 1e-6 \
    and all(abs(a - b) < 1e-3 for a, b in zip(p["disk"], want))
print("ok   Rad:" if ok else "FAIL Rad:", p, "want disk", want)
sys.exit(0 if ok else 1)
EOF

# The file is NOAA's own navigation too: with the markers placed by the Product User Guide's
# formulas on the GRS80 ellipsoid, GDAL's geotransform and spatial reference (PROJ's geos on the
# ellipsoid) put the marker's pixel at 25 N 80 W (skipped without gdaltransform).
if command -v gdaltransform >/dev/null; then
  out=$($python "$here/make_goesr_netcdf.py" "$tmp/ell.nc" --coarsen 1 --window 2300,1200,400,400 \
    --navigation ellipsoid --marker=25,-80,220,1 --print-markers)
  pixel=$(awk '{print $7, $8}' <<<"$out")
  lonlat=$(gdaltransform "NETCDF:\"$tmp/ell.nc\":CMI" -t_srs "+proj=longlat +ellps=GRS80" <<<"$pixel")
  echo "GDAL: pixel $pixel of the ellipsoid's 25 N 80 W is $lonlat (lon lat)"
  $python -c "import sys; lon, lat = map(float, '$lonlat'.split()[:2]); sys.exit(0 if abs(lon + 80) < 1e-6 and abs(lat - 25) < 1e-6 else 1)" || {
    echo "FAIL: GDAL does not put the marker at 25 N 80 W"
    exit 1
  }
fi
echo "PASS"
