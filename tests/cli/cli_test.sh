#!/usr/bin/env bash
# The command line end to end: exit status 0 / 1 (bad input) / 2 (usage), messages that name
# the file or flag, and no output left behind by a failed run.
set -u
nephele=$1
samples=$2
frame="$samples/irma_goes13_ir_20170907_1215Z.png"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
passed=0
failed=0

# expect STATUS PATTERN -- COMMAND...: runs COMMAND, checks its status and that stderr matches.
expect() {
  local want=$1 pattern=$2
  shift 3
  local err status
  err=$("$@" 2>&1 >/dev/null)
  status=$?
  if [ "$status" -ne "$want" ] || ! grep -qE -- "$pattern" <<<"$err"; then
    echo "FAIL: $* -> status $status (want $want), stderr: $err (want /$pattern/)"
    failed=$((failed + 1))
  else
    passed=$((passed + 1))
  fi
}
no_file() {
  if [ -e "$1" ]; then echo "FAIL: $1 was left behind"; failed=$((failed + 1)); else passed=$((passed + 1)); fi
}

# Bad input files are in the catalogue (tests/bad/catalogue.txt); here: flags and outputs.
expect 1 "nodir/m.json: output folder .* does not exist" -- "$nephele" fit "$frame" -o "$tmp/nodir/m.json"
expect 1 "nodir/r.json" -- "$nephele" fit "$frame" -o "$tmp/m.json" --report "$tmp/nodir/r.json"
no_file "$tmp/m.json"
# Range checks are the library's (the Python module gives the same messages), made before any
# file is read: a bad value is a usage error even when the input is missing.
expect 2 "nephele fit: --threshold must be in \[0, 1\], got 1.5" -- "$nephele" fit "$frame" -o "$tmp/m.json" --threshold 1.5
expect 2 "nephele fit: --max-radius must be in \[1, 4096\], got 0" -- "$nephele" fit "$frame" -o "$tmp/m.json" --max-radius 0
expect 2 "--tolerance must be a positive number, got 0" -- "$nephele" fit "$tmp/missing.png" -o "$tmp/m.json" --tolerance 0
expect 2 "--lapse-rate must be in \[1, 20\], got 30" -- "$nephele" fit "$frame" -o "$tmp/m.json" --lapse-rate 30
expect 2 "--threads must be >= 0, got -1" -- "$nephele" fit "$frame" -o "$tmp/m.json" --threads -1
expect 2 "--memory-budget must be in \[0.001, 1e\+06\], got 0" -- "$nephele" fit "$frame" -o "$tmp/m.json" --memory-budget 0
expect 2 "--albedo must be in \[0, 1\], got 2" -- "$nephele" render "$tmp/missing.json" -o "$tmp/r.png" --albedo 2
expect 2 "--view must be satellite, oblique or globe, got 'side'" -- "$nephele" render "$tmp/missing.json" -o "$tmp/r.png" --view side
expect 2 "--voxel-size must be a positive number, got 0" -- "$nephele" export "$tmp/missing.json" -o "$tmp/v.vdb" --voxel-size 0
expect 2 "--frames-per-interval must be in \[1, 10000\], got 0" -- "$nephele" animate "$frame" "$frame" -o "$tmp/a0" --frames-per-interval 0
expect 2 "--fps must be a positive number, got -3" -- "$nephele" animate "$frame" "$frame" -o "$tmp/a0" --fps -3
no_file "$tmp/a0"
expect 2 "excludes|--background" -- "$nephele" fit "$frame" -o "$tmp/m.json" --background "$frame" --background-value 0.2
expect 2 "required" -- "$nephele" fit "$frame"
expect 2 "" -- "$nephele" nosuchcommand
expect 2 "" -- "$nephele"
no_file "$tmp/m.json"

# An image with no cloud pixel: a warning, exit 0 and a valid model without metaballs.
expect 0 "no pixel is brighter" -- "$nephele" fit "$frame" -o "$tmp/empty_model.json" --threshold 1 --quiet
if grep -q '"metaballs": \[\]' "$tmp/empty_model.json"; then passed=$((passed + 1)); else echo "FAIL: no-cloud model"; failed=$((failed + 1)); fi

# A frame of one value taken for the clear sky (the frame padded with ffmpeg's white, 235, as a
# disk whose off-disk corners are white): the fit warns. Not for the frame itself, nor for the
# padded one given a threshold and a background.
if ffmpeg -loglevel error -y -i "$frame" -vf "pad=1440:960:360:240:white" -pix_fmt gray "$tmp/white_frame.png"; then
  expect 0 "75% of the valid pixels have one value, 0.922, .* Mask it" -- "$nephele" fit "$tmp/white_frame.png" \
    -o "$tmp/white_frame.json" --max-metaballs 50 --quiet
  for args in "$frame" "$tmp/white_frame.png --threshold 0.5 --background-value 0.3"; do
    # shellcheck disable=SC2086
    err=$("$nephele" fit $args -o "$tmp/plain.json" --max-metaballs 50 --quiet 2>&1 >/dev/null)
    if grep -q "have one value" <<<"$err"; then echo "FAIL: warned for $args: $err"; failed=$((failed + 1)); else passed=$((passed + 1)); fi
  done
else
  echo "FAIL: ffmpeg could not pad the frame"; failed=$((failed + 1))
fi

# A real fit writes all four outputs and nothing else.
if "$nephele" fit "$frame" -o "$tmp/irma.json" --pixel-size 8 --max-metaballs 200 --report "$tmp/irma_report.json" \
     --synth "$tmp/irma_synth.png" --residual "$tmp/irma_residual.png" --quiet; then
  passed=$((passed + 1))
else
  echo "FAIL: real fit"; failed=$((failed + 1))
fi
for f in irma.json irma_report.json irma_synth.png irma_residual.png; do
  [ -s "$tmp/$f" ] && passed=$((passed + 1)) || { echo "FAIL: $f missing"; failed=$((failed + 1)); }
done
if ls "$tmp" | grep -q '\.tmp\.'; then echo "FAIL: temporary files left"; failed=$((failed + 1)); else passed=$((passed + 1)); fi
grep -q '"metaballs": 200' "$tmp/irma_report.json" && passed=$((passed + 1)) || { echo "FAIL: report count"; failed=$((failed + 1)); }

# Render: bad models and flags, then a real render of the fitted model.
expect 2 "--size" -- "$nephele" render "$tmp/irma.json" -o "$tmp/r.png" --size 12
expect 2 "--phase" -- "$nephele" render "$tmp/irma.json" -o "$tmp/r.png" --phase hg:1.5
expect 2 ".png|.exr" -- "$nephele" render "$tmp/irma.json" -o "$tmp/r.bmp"
expect 1 "nodir/r.png: output folder" -- "$nephele" render "$tmp/irma.json" -o "$tmp/nodir/r.png"
no_file "$tmp/r.png"
for out in r.png r.exr; do
  if "$nephele" render "$tmp/irma.json" -o "$tmp/$out" --size 160x90 --quiet && [ -s "$tmp/$out" ]; then
    passed=$((passed + 1))
  else
    echo "FAIL: render to $out"; failed=$((failed + 1))
  fi
done
"$nephele" render "$tmp/irma.json" -o "$tmp/sat.png" --view satellite --sun-elevation 90 --quiet && [ -s "$tmp/sat.png" ] \
  && passed=$((passed + 1)) || { echo "FAIL: satellite render"; failed=$((failed + 1)); }

# Animate: a frame range gives the same frames as the whole run; bad flow files and sequences.
f1="$samples/irma_goes13_ir_20170907_1115Z.png"
f2="$samples/irma_goes13_ir_20170907_1215Z.png"
f3="$samples/irma_goes13_ir_20170907_1315Z.png"
anim_flags=(--pixel-size 8 --max-metaballs 400 --frames-per-interval 2 --size 160x90 --quiet)
if "$nephele" animate "$f1" "$f2" "$f3" -o "$tmp/full" "${anim_flags[@]}" && [ -s "$tmp/full/frame_0004.png" ] && [ -s "$tmp/full/animation.json" ]; then
  passed=$((passed + 1))
else
  echo "FAIL: animate full run"; failed=$((failed + 1))
fi
"$nephele" animate "$f1" "$f2" "$f3" -o "$tmp/part" "${anim_flags[@]}" --frames 1:3 || { echo "FAIL: animate range"; failed=$((failed + 1)); }
for f in 1 2 3; do
  cmp -s "$tmp/full/frame_000$f.png" "$tmp/part/frame_000$f.png" && passed=$((passed + 1)) || { echo "FAIL: frame $f differs between full and range runs"; failed=$((failed + 1)); }
done
no_file "$tmp/part/frame_0000.png"
no_file "$tmp/part/frame_0004.png"
# Coherent fits (the default): the models carry ids (version 3) and the match follows them; a farm's
# shard that reads the shared fit stage's model files renders the same bytes as the whole run.
grep -q '"fits": "coherent"' "$tmp/full/animation.json" && grep -q '"moved_by_id": [1-9]' "$tmp/full/animation.json" \
  && grep -q '"version": 3' "$tmp/full/irma_goes13_ir_20170907_1215Z.model.json" \
  && passed=$((passed + 1)) || { echo "FAIL: coherent fits"; failed=$((failed + 1)); }
M=("$tmp/full/irma_goes13_ir_20170907_1115Z.model.json" "$tmp/full/irma_goes13_ir_20170907_1215Z.model.json" "$tmp/full/irma_goes13_ir_20170907_1315Z.model.json")
"$nephele" animate "${M[@]}" -o "$tmp/farm" --frames-per-interval 2 --size 160x90 --quiet --frames 2:4 || { echo "FAIL: animate farm shard"; failed=$((failed + 1)); }
for f in 2 3 4; do
  cmp -s "$tmp/full/frame_000$f.png" "$tmp/farm/frame_000$f.png" && passed=$((passed + 1)) || { echo "FAIL: farm frame $f differs from the whole run"; failed=$((failed + 1)); }
done
"$nephele" animate "$f1" "$f2" -o "$tmp/indep" "${anim_flags[@]}" --independent \
  && grep -q '"fits": "independent"' "$tmp/indep/animation.json" && grep -q '"moved_by_id": 0' "$tmp/indep/animation.json" \
  && ! grep -q '"id"' "$tmp/indep/irma_goes13_ir_20170907_1215Z.model.json" \
  && passed=$((passed + 1)) || { echo "FAIL: animate --independent"; failed=$((failed + 1)); }
# --models and --vdb: each frame's interpolated model (it renders) and volume beside its PNG;
# frame 0's model is the first model's metaballs exactly.
"$nephele" animate "${M[0]}" "${M[1]}" -o "$tmp/mv" --frames-per-interval 2 --size 160x90 --models --vdb --quiet \
  && [ -s "$tmp/mv/frame_0001.vdb" ] && [ -s "$tmp/mv/frame_0002.json" ] \
  && "$nephele" render "$tmp/mv/frame_0001.json" -o "$tmp/mv/r.png" --size 80x45 --quiet \
  && [ "$(grep -c '"radius"' "$tmp/mv/frame_0000.json")" = "$(grep -c '"radius"' "${M[0]}")" ] \
  && passed=$((passed + 1)) || { echo "FAIL: animate --models --vdb"; failed=$((failed + 1)); }
# --times for names without stamps; a gap (a missing frame) is reported and gets frames in
# proportion to its hours (1 + 2 + the last: 4 frames), so time plays at one speed.
cp "${M[0]}" "$tmp/t0.json"; cp "${M[1]}" "$tmp/t1.json"; cp "${M[2]}" "$tmp/t2.json"
"$nephele" animate "$tmp/t0.json" "$tmp/t1.json" "$tmp/t2.json" -o "$tmp/tg" --times 20170907_1115Z,20170907_1215Z,20170907_1415Z \
  --frames-per-interval 1 --size 64x36 --quiet \
  && tr -d ' \n' < "$tmp/tg/animation.json" | grep -q '"gap":false,"hours":1.0' \
  && tr -d ' \n' < "$tmp/tg/animation.json" | grep -q '"gap":true,"hours":2.0' \
  && tr -d ' \n' < "$tmp/tg/animation.json" | grep -q '"frames":2,"from":"[^"]*t1.json","gap":true' \
  && [ -s "$tmp/tg/frame_0003.png" ] && [ ! -e "$tmp/tg/frame_0004.png" ] \
  && passed=$((passed + 1)) || { echo "FAIL: animate --times with a gap"; failed=$((failed + 1)); }
# fit --init: a coherent step from the model before.
"$nephele" fit "$f2" -o "$tmp/init.json" --init "$tmp/full/irma_goes13_ir_20170907_1115Z.model.json" --pixel-size 8 \
  --max-metaballs 400 --report "$tmp/init_report.json" --quiet && grep -q '"carried": [1-9]' "$tmp/init_report.json" \
  && passed=$((passed + 1)) || { echo "FAIL: fit --init"; failed=$((failed + 1)); }
# A coherent fit is the same bytes for any thread count, as an independent one.
for t in 1 2; do
  "$nephele" fit "$f2" -o "$tmp/init_t$t.json" --init "$tmp/full/irma_goes13_ir_20170907_1115Z.model.json" --pixel-size 8 \
    --max-metaballs 400 --threads $t --quiet
done
cmp -s "$tmp/init_t1.json" "$tmp/init_t2.json" && passed=$((passed + 1)) || { echo "FAIL: fit --init differs with --threads 1 and 2"; failed=$((failed + 1)); }
expect 1 "has 8 km pixels but .* has 1 km" -- "$nephele" fit "$f2" -o "$tmp/init2.json" --init "$tmp/full/irma_goes13_ir_20170907_1115Z.model.json" --quiet
# Resume: a second run keeps the frames already there (unless --force) and completes the rest.
touch -d '2000-01-01' "$tmp/part/frame_0002.png"
"$nephele" animate "$f1" "$f2" "$f3" -o "$tmp/part" "${anim_flags[@]}" || { echo "FAIL: animate resume"; failed=$((failed + 1)); }
[ "$(stat -c %Y "$tmp/part/frame_0002.png")" = "$(date -d '2000-01-01' +%s)" ] && passed=$((passed + 1)) || { echo "FAIL: resume re-rendered a kept frame"; failed=$((failed + 1)); }
cmp -s "$tmp/full/frame_0004.png" "$tmp/part/frame_0004.png" && passed=$((passed + 1)) || { echo "FAIL: resumed frame 4 differs"; failed=$((failed + 1)); }
grep -q '"kept": 3' "$tmp/part/animation.json" && passed=$((passed + 1)) || { echo "FAIL: kept count"; failed=$((failed + 1)); }
"$nephele" animate "$f1" "$f2" "$f3" -o "$tmp/part" "${anim_flags[@]}" --frames 2:2 --force || true
[ "$(stat -c %Y "$tmp/part/frame_0002.png")" != "$(date -d '2000-01-01' +%s)" ] && passed=$((passed + 1)) || { echo "FAIL: --force kept the frame"; failed=$((failed + 1)); }
printf '{"format": "nephele.flow", "version": 1, "curves": [[[0,0],[1' > "$tmp/bad_flow.json"
expect 1 "bad_flow.json: not valid JSON" -- "$nephele" animate "$tmp/full/irma_goes13_ir_20170907_1115Z.model.json" "$tmp/full/irma_goes13_ir_20170907_1215Z.model.json" -o "$tmp/a1" --flow "$tmp/bad_flow.json" --quiet
printf '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 720 480"><rect width="5" height="5"/></svg>' > "$tmp/nopath.svg"
expect 1 "nopath.svg: the SVG has no <path>" -- "$nephele" animate "$tmp/full/irma_goes13_ir_20170907_1115Z.model.json" "$tmp/full/irma_goes13_ir_20170907_1215Z.model.json" -o "$tmp/a2" --flow "$tmp/nopath.svg" --quiet
printf '{"format": "nephele.flow", "version": 1, "curves": [[[0,0],[10,0],[20,0],[99999,0]]]}' > "$tmp/outside.json"
expect 1 "outside.json: a curve point .* far outside" -- "$nephele" animate "$tmp/full/irma_goes13_ir_20170907_1115Z.model.json" "$tmp/full/irma_goes13_ir_20170907_1215Z.model.json" -o "$tmp/a3" --flow "$tmp/outside.json" --quiet
expect 1 "r.png: is 160x90 pixels but" -- "$nephele" animate "$f1" "$tmp/r.png" -o "$tmp/a4" --pixel-size 8 --max-metaballs 50 --quiet
expect 2 "--frames" -- "$nephele" animate "$tmp/full/irma_goes13_ir_20170907_1115Z.model.json" "$tmp/full/irma_goes13_ir_20170907_1215Z.model.json" -o "$tmp/a5" --frames 3:99 --quiet
expect 2 "at least two" -- "$nephele" animate "$f1" -o "$tmp/a6" --quiet
# A curve file drawn over the frame moves the clouds along it.
printf '{"format": "nephele.flow", "version": 1, "curves": [[[300,300],[350,300],[400,300],[450,300]]]}' > "$tmp/curve.json"
"$nephele" animate "$tmp/full/irma_goes13_ir_20170907_1115Z.model.json" "$tmp/full/irma_goes13_ir_20170907_1215Z.model.json" -o "$tmp/a7" \
  --flow "$tmp/curve.json" --flow-influence 80 --size 160x90 --frames-per-interval 2 --quiet && [ -s "$tmp/a7/frame_0002.png" ] \
  && passed=$((passed + 1)) || { echo "FAIL: animate with curves"; failed=$((failed + 1)); }

# Background: a composite of the sequence, and a clear error for a frame of another size.
"$nephele" background "$f1" "$f2" "$f3" -o "$tmp/bg.png" --quiet && [ -s "$tmp/bg.png" ] && passed=$((passed + 1)) || { echo "FAIL: background"; failed=$((failed + 1)); }
expect 1 "r.png: is 160x90 pixels but" -- "$nephele" background "$f1" "$tmp/r.png" -o "$tmp/bg2.png"
no_file "$tmp/bg2.png"
"$nephele" fit "$f2" -o "$tmp/withbg.json" --background "$tmp/bg.png" --pixel-size 8 --max-metaballs 100 --quiet && [ -s "$tmp/withbg.background.png" ] \
  && passed=$((passed + 1)) || { echo "FAIL: fit with the composite background"; failed=$((failed + 1)); }
# --background local: the image's own clear-sky surface, written beside the model as its background.
"$nephele" fit "$f2" -o "$tmp/localbg.json" --background local --pixel-size 8 --max-metaballs 100 --report "$tmp/localbg_r.json" \
  --quiet && [ -s "$tmp/localbg.background.png" ] && grep -q '"source": "local' "$tmp/localbg_r.json" && [ ! -e local ] \
  && passed=$((passed + 1)) || { echo "FAIL: fit --background local"; failed=$((failed + 1)); }

# Cloud-top heights from infrared: units are never guessed; a missing variable is named.
nc="$samples/../../tests/data/real/goes16_abi_ir_bt_latlon_20200918_1950Z.nc"
expect 1 "states no temperature units: give --bt-units" -- "$nephele" fit "NETCDF:\"$nc\":Infrared" -o "$tmp/goes.json" --heights ir
expect 1 "Nope" -- "$nephele" fit "NETCDF:\"$nc\":Nope" -o "$tmp/goes.json" --heights ir --bt-units C
no_file "$tmp/goes.json"
if "$nephele" fit "NETCDF:\"$nc\":Infrared" -o "$tmp/goes.json" --heights ir --bt-units C --max-metaballs 300 --report "$tmp/goes_report.json" --quiet \
   && grep -q '"mode": "ir"' "$tmp/goes_report.json"; then passed=$((passed + 1)); else echo "FAIL: fit with ir heights"; failed=$((failed + 1)); fi
expect 2 "--ir goes with --heights ir" -- "$nephele" fit "$f1" -o "$tmp/x.json" --ir "$f1"
# The tropopause cap: latitude from the NetCDF, the tops' percentiles in the report; the flag and its opposite exclude each other.
grep -q '"tropopause": "zonal mean at latitudes 28.4 to 1.6' "$tmp/goes_report.json" && grep -q '"p99"' "$tmp/goes_report.json" \
  && passed=$((passed + 1)) || { echo "FAIL: report's tropopause and top percentiles"; failed=$((failed + 1)); }
expect 2 "excludes" -- "$nephele" fit "$f1" -o "$tmp/x.json" --tropopause-km 12 --no-tropopause-cap
if "$nephele" fit "$f1" -o "$tmp/trop.json" --max-metaballs 300 --tropopause-km 3 --report "$tmp/trop_report.json" --quiet \
   && grep -q '"tropopause": "--tropopause-km 3"' "$tmp/trop_report.json"; then passed=$((passed + 1)); else echo "FAIL: --tropopause-km"; failed=$((failed + 1)); fi

# Export: an OpenVDB file that OpenVDB's own vdb_print reads.
expect 2 ".vdb" -- "$nephele" export "$tmp/irma.json" -o "$tmp/irma.txt"
if "$nephele" export "$tmp/irma.json" -o "$tmp/irma.vdb" --quiet && [ -s "$tmp/irma.vdb" ]; then passed=$((passed + 1)); else echo "FAIL: export"; failed=$((failed + 1)); fi
if command -v vdb_print >/dev/null 2>&1; then
  vdb_print "$tmp/irma.vdb" | grep -q "density.*float" && passed=$((passed + 1)) || { echo "FAIL: vdb_print cannot read the export"; failed=$((failed + 1)); }
else
  echo "note: vdb_print not installed (libopenvdb-tools): the export was not read back by OpenVDB's tool"
fi

# The fit's plot (gnuplot) when gnuplot is installed.
if command -v gnuplot >/dev/null 2>&1; then
  "$nephele" fit "$f2" -o "$tmp/plotted.json" --pixel-size 8 --max-metaballs 200 --plot "$tmp/fit_plot.png" --quiet && [ -s "$tmp/fit_plot.png" ] \
    && passed=$((passed + 1)) || { echo "FAIL: fit --plot"; failed=$((failed + 1)); }
fi
expect 1 "nodir/p.png" -- "$nephele" fit "$f2" -o "$tmp/p.json" --plot "$tmp/nodir/p.png"

# Ctrl-C: a long animation stops within a second with status 130, frames written are whole
# and no temporary file is left.
"$nephele" animate "$tmp/full/irma_goes13_ir_20170907_1115Z.model.json" "$tmp/full/irma_goes13_ir_20170907_1215Z.model.json" \
  -o "$tmp/int" --frames-per-interval 400 --size 320x180 --quiet &
pid=$!
sleep 3
kill -INT "$pid"
start=$(date +%s%N)
wait "$pid"
status=$?
elapsed_ms=$(( ($(date +%s%N) - start) / 1000000 ))
if [ "$status" -eq 130 ] && [ "$elapsed_ms" -lt 2000 ]; then passed=$((passed + 1)); else echo "FAIL: Ctrl-C gave status $status after ${elapsed_ms} ms"; failed=$((failed + 1)); fi
if ls "$tmp/int" | grep -q '\.tmp\.'; then echo "FAIL: temporary files left after Ctrl-C"; failed=$((failed + 1)); else passed=$((passed + 1)); fi
for f in "$tmp"/int/frame_*.png; do
  [ -e "$f" ] || continue
  "$nephele" background "$f" "$f" -o "$tmp/check.png" --quiet 2>/dev/null || { echo "FAIL: $f unreadable after Ctrl-C"; failed=$((failed + 1)); }
done

# The globe: a whole-Earth map (halved) fitted on the sphere, rendered from space, the sun moving.
map="$samples/global_clouds_xplanetclouds_2048x1024.png"
gdal_translate -q -outsize 512 256 "$map" "$tmp/map.png"
if "$nephele" fit "$tmp/map.png" --projection equirectangular -o "$tmp/earth.json" --max-metaballs 500 --quiet \
   && grep -q '"equirectangular"' "$tmp/earth.json"; then passed=$((passed + 1)); else echo "FAIL: equirectangular fit"; failed=$((failed + 1)); fi
if "$nephele" render "$tmp/earth.json" --view globe --eye-latlon 10,-40 --sun-latlon 0,-80 --size 128x128 \
     --ground "$samples/background_nasa_bmng_august_2048x1024.png" -o "$tmp/earth.png" --quiet && [ -s "$tmp/earth.png" ]; then
  passed=$((passed + 1)); else echo "FAIL: globe render"; failed=$((failed + 1)); fi
expect 2 "--view globe needs a model on the sphere" -- "$nephele" render "$tmp/irma.json" --view globe -o "$tmp/g.png"
expect 2 "--eye-latlon and --sun-latlon go with --view globe" -- "$nephele" render "$tmp/earth.json" --eye-latlon 0,0 -o "$tmp/g.png"
expect 2 "--sun-latlon must be LAT,LON" -- "$nephele" render "$tmp/earth.json" --view globe --sun-latlon 100,0 -o "$tmp/g.png"
expect 1 "seen with --view globe or --view satellite" -- "$nephele" render "$tmp/earth.json" -o "$tmp/g.png"
expect 2 "--pixel-size does not go with --projection equirectangular" -- "$nephele" fit "$tmp/map.png" --projection equirectangular --pixel-size 4 -o "$tmp/x.json"
expect 1 "2:1" -- "$nephele" fit "$frame" --projection equirectangular -o "$tmp/x.json"
expect 2 "--sun-path goes with --view globe" -- "$nephele" animate "$tmp/earth.json" --sun-path 0,0:0,-90 -o "$tmp/sun"
expect 2 "--sun-path must be" -- "$nephele" animate "$tmp/earth.json" --view globe --sun-path 0,0 -o "$tmp/sun"
if "$nephele" animate "$tmp/earth.json" --view globe --sun-path 10,20:10,-160 --frames-per-interval 3 --size 64x64 -o "$tmp/sun" --quiet \
   && [ "$(ls "$tmp"/sun/frame_*.png | wc -l)" = 3 ] && grep -q sun_path "$tmp/sun/animation.json"; then
  passed=$((passed + 1)); else echo "FAIL: sun-path animation"; failed=$((failed + 1)); fi

# A sequence of global maps animates on the globe (Sect. 4 with the sun moving).
if "$nephele" animate "$tmp/earth.json" "$tmp/earth.json" --view globe --sun-path 0,0:0,-30 --frames-per-interval 2 \
     --size 64x64 -o "$tmp/seq" --quiet && [ "$(ls "$tmp"/seq/frame_*.png | wc -l)" = 3 ]; then
  passed=$((passed + 1)); else echo "FAIL: globe sequence"; failed=$((failed + 1)); fi

# Determinism: the same input and flags give byte-identical files with any --threads.
for t in 1 2; do
  "$nephele" fit "$frame" -o "$tmp/det$t.json" --max-metaballs 400 --synth "$tmp/det$t.png" --threads $t --quiet
  "$nephele" render "$tmp/det1.json" -o "$tmp/detr$t.png" --size 320x180 --threads $t --quiet
  "$nephele" render "$tmp/det1.json" -o "$tmp/detr$t.exr" --size 320x180 --threads $t --quiet
  "$nephele" export "$tmp/det1.json" -o "$tmp/det$t.vdb" --threads $t --quiet
done
for pair in "det1.json det2.json" "det1.png det2.png" "detr1.png detr2.png" "detr1.exr detr2.exr" "det1.vdb det2.vdb"; do
  set -- $pair
  if cmp -s "$tmp/$1" "$tmp/$2"; then passed=$((passed + 1)); else echo "FAIL: $1 and $2 differ (--threads 1 vs 2)"; failed=$((failed + 1)); fi
done

# A large fit too: the global map, 8000 metaballs, whose parallel sweeps run hundreds of tiles a
# colour (before they worked on private windows, 1 to 3 runs in 8 differed in the last digits;
# built with -fassociative-math, 5 in 8 did after one refactor: docs/reliability.md).
globe_map="$samples/global_clouds_xplanetclouds_2048x1024.png"
for m in refined mp; do
  "$nephele" fit "$globe_map" --projection equirectangular --method $m --max-metaballs 8000 -o "$tmp/big_$m.1.json" --threads 1 --quiet
  for run in 2a 2b 3; do
    "$nephele" fit "$globe_map" --projection equirectangular --method $m --max-metaballs 8000 -o "$tmp/big_$m.$run.json" --threads "${run%[ab]}" --quiet
    if cmp -s "$tmp/big_$m.1.json" "$tmp/big_$m.$run.json"; then passed=$((passed + 1));
    else echo "FAIL: global map $m fit differs with --threads ${run%[ab]} (run $run)"; failed=$((failed + 1)); fi
  done
done

# Help for every command.
for c in fit render animate export background mask demo view; do
  "$nephele" help "$c" | grep -q "$c" && passed=$((passed + 1)) || { echo "FAIL: help $c"; failed=$((failed + 1)); }
  "$nephele" "$c" --help >/dev/null && passed=$((passed + 1)) || { echo "FAIL: $c --help"; failed=$((failed + 1)); }
done

# The help says what the flags do: the four fit methods, the paper's Eq. 3-5 alone, the step limit.
"$nephele" fit --help | grep -q "grid (the same greedy fit" && passed=$((passed + 1)) || { echo "FAIL: fit --help lacks grid"; failed=$((failed + 1)); }
"$nephele" fit --help | tr -s ' \n' ' ' | grep -q "at most 4096 steps a metaball" && passed=$((passed + 1)) || { echo "FAIL: fit --help lacks the step limit"; failed=$((failed + 1)); }
"$nephele" render --help | tr -s ' \n' ' ' | grep -q "Eq. 3-5 alone is --octaves 1 --ambient 0 --no-atmosphere" && passed=$((passed + 1)) ||
  { echo "FAIL: render --help does not say what --octaves 1 leaves on"; failed=$((failed + 1)); }
# --method grid and --method paper give different models of the same frame (the grid is not the walk).
"$nephele" fit "$samples/irma_goes13_ir_20170907_1215Z.png" --method paper --max-metaballs 200 -o "$tmp/walk.json" --quiet
"$nephele" fit "$samples/irma_goes13_ir_20170907_1215Z.png" --method grid --max-metaballs 200 -o "$tmp/grid.json" --quiet
grep -q '"method": "grid"' "$tmp/grid.json" && ! cmp -s "$tmp/walk.json" "$tmp/grid.json" && passed=$((passed + 1)) ||
  { echo "FAIL: --method grid"; failed=$((failed + 1)); }

# The heap on transparent huge pages (apps/nephele/huge_pages.h): where the kernel's mode is
# madvise, nephele runs itself again with glibc.malloc.hugetlb=1 and says so at --verbose; a
# user's own hugetlb setting is kept; and what nephele starts (here a gnuplot that writes its
# environment down) sees the user's environment, not the one nephele ran itself with.
thp_mode=$(sed -n 's/.*\[\(.*\)\].*/\1/p' /sys/kernel/mm/transparent_hugepage/enabled 2>/dev/null)
mkdir -p "$tmp/fakebin"
printf '#!/bin/sh\nenv > "%s/child_env.txt"\nexit 1\n' "$tmp" >"$tmp/fakebin/gnuplot"
chmod +x "$tmp/fakebin/gnuplot"
# thp_run TUNABLES: the fit with --plot and --verbose, GLIBC_TUNABLES set to TUNABLES ("-": unset).
thp_run() {
  rm -f "$tmp/child_env.txt"
  local set=(-u GLIBC_TUNABLES)
  [ "$1" != "-" ] && set=(GLIBC_TUNABLES="$1")
  env "${set[@]}" PATH="$tmp/fakebin:$PATH" NEPHELE_TEST_VALUE=kept "$nephele" fit "$frame" --max-metaballs 20 \
    -o "$tmp/thp.json" --plot "$tmp/thp_plot.png" --verbose 2>&1 >/dev/null
}
thp_check() {  # NAME COMMAND...: counts COMMAND's success
  local name=$1
  shift
  if "$@"; then passed=$((passed + 1)); else echo "FAIL: huge pages: $name"; failed=$((failed + 1)); fi
}
if [ "$thp_mode" = madvise ]; then thp_want="malloc on transparent huge pages \(glibc.malloc.hugetlb=1\)"
else thp_want="malloc on the kernel's default pages \(transparent huge pages: "; fi
err=$(thp_run -)
thp_check "unset: says '$thp_want'" grep -qE "$thp_want" <<<"$err"
thp_check "unset: the child sees the user's variables" grep -q "^NEPHELE_TEST_VALUE=kept$" "$tmp/child_env.txt"
thp_check "unset: the child has no GLIBC_TUNABLES" bash -c "! grep -q '^GLIBC_TUNABLES=' '$tmp/child_env.txt'"
thp_check "unset: the child has no marker" bash -c "! grep -q '^NEPHELE_GLIBC_TUNABLES_BEFORE=' '$tmp/child_env.txt'"
err=$(thp_run glibc.malloc.tcache_count=5)
thp_check "another tunable: says '$thp_want'" grep -qE "$thp_want" <<<"$err"
thp_check "another tunable: the child's GLIBC_TUNABLES is the user's" grep -q "^GLIBC_TUNABLES=glibc.malloc.tcache_count=5$" "$tmp/child_env.txt"
err=$(thp_run "")
thp_check "set but empty: says '$thp_want'" grep -qE "$thp_want" <<<"$err"
thp_check "set but empty: the child's GLIBC_TUNABLES is empty" grep -q "^GLIBC_TUNABLES=$" "$tmp/child_env.txt"
err=$(thp_run glibc.malloc.hugetlb=0)
thp_check "hugetlb=0 is kept" grep -qE "malloc as GLIBC_TUNABLES says \(glibc.malloc.hugetlb=0\)" <<<"$err"
thp_check "hugetlb=0: the child's GLIBC_TUNABLES is the user's" grep -q "^GLIBC_TUNABLES=glibc.malloc.hugetlb=0$" "$tmp/child_env.txt"

echo "cli: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
