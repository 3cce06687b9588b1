#!/usr/bin/env bash
# Runs one case of tests/bad/catalogue.txt: run_case.sh NEPHELE ROOT NAME.
# Passes when nephele exits with the expected status, its messages match the expected regex,
# no sanitizer or uncaught-exception report appears, and a failed run leaves no file behind
# (a successful one no temporary file). With the option "inputs", @IN@ is a folder of input
# files (made below, with a symbolic and a hard link) whose names and bytes must be the same
# after the run: a refused run may neither change nor add a file there. With "goesr", @IN@ holds
# the GOES-R NetCDF files of make_goesr_netcdf.py --bad-set (the case skips, 77, without netCDF4).
set -uo pipefail
nephele=$1 root=$2 name=$3
catalogue=$root/tests/bad/catalogue.txt
line=$(grep -E "^${name} \| " "$catalogue") || { echo "no case '$name' in $catalogue"; exit 1; }
IFS='|' read -r _ expect regex options args <<<"$line"
trim() { local s=$1; s=${s#"${s%%[![:space:]]*}"}; echo "${s%"${s##*[![:space:]]}"}"; }
expect=$(trim "$expect") regex=$(trim "$regex") options=$(trim "$options") args=$(trim "$args")

out=$(mktemp -d)
in=$(mktemp -d)
trap 'rm -rf "$out" "$in"' EXIT
args=${args//@BAD@/$root/tests/data/bad}
args=${args//@IN@/$in}
args=${args//@S@/$root/data/samples}
args=${args//@OUT@/$out}
fsize=unlimited
for opt in ${options//,/ }; do
  case $opt in
    fsize=*) fsize=${opt#fsize=} ;;
    large) python3 "$root/tests/bad/make_bad_inputs.py" --large "$out" || exit 1 ;;
    inputs)
      s=$root/data/samples b=$root/tests/data/bad
      mkdir -p "$in/seq" "$in/samples"
      cp "$s/irma_goes13_ir_20170907_1215Z.png" "$in/a.png"
      cp "$s/irma_goes13_ir_20170907_1115Z.png" "$in/b.png"
      ln -s a.png "$in/link.png"
      ln "$in/a.png" "$in/hard.png"
      cp "$b/m.json" "$b/m.background.png" "$in/"
      ln -s m.json "$in/m_link.vdb"
      cp "$b/flow_good.json" "$in/animation.json"
      cp "$s/irma_goes13_ir_20170907_1115Z.png" "$in/seq/frame_0000.png"
      cp "$s/irma_goes13_ir_20170907_1215Z.png" "$in/seq/frame_0004.png"
      cp "$s/irma_goes13_ir_20170907_1315Z.png" "$in/seq/a.png"
      cp "$s/irma_goes13_ir_20170907_1215Z.png" "$s/global_clouds_xplanetclouds_2048x1024.png" \
         "$s/background_nasa_bmng_august_2048x1024.png" "$in/samples/" ;;
    goesr)
      # GOES-R ABI NetCDF files, each with one thing wrong (make_goesr_netcdf.py --bad-set);
      # skipped (77) without netCDF4 for python.
      /usr/bin/python3 -c "import netCDF4, numpy" 2>/dev/null || { echo "no netCDF4 for python: skipped"; exit 77; }
      /usr/bin/python3 "$root/tests/geostationary/make_goesr_netcdf.py" --bad-set "$in" || exit 1 ;;
    -) ;;
    *) echo "unknown option '$opt'"; exit 1 ;;
  esac
done

# Names, link targets and bytes of every input, to compare after the run.
snapshot() { (cd "$in" && find . \( -type f -o -type l \) -printf '%p %l\n' | sort && find . -type f -print0 | sort -z | xargs -0 -r sha256sum); }
before=$(snapshot)
# shellcheck disable=SC2086  # the arguments are words
log=$( (trap '' XFSZ; ulimit -f "$fsize"; exec timeout 300 "$nephele" $args) 2>&1 )
status=$?
echo "nephele $args"
echo "$log" | head -40
fail=0
if [ "$status" != "$expect" ]; then echo "FAIL: exit status $status, expected $expect"; fail=1; fi
if [ -n "$regex" ] && ! grep -Eq -- "$regex" <<<"$log"; then echo "FAIL: no message matching: $regex"; fail=1; fi
if grep -Eq "Sanitizer|runtime error:|terminate called|Segmentation" <<<"$log"; then echo "FAIL: crash report"; fail=1; fi
if [ "$(snapshot)" != "$before" ]; then echo "FAIL: the run changed or added files among its inputs:"; diff <(echo "$before") <(snapshot); fail=1; fi
left=$(find "$out" -type f ! -name million_metaballs.json)
if [ "$status" != 0 ] && [ -n "$left" ]; then echo "FAIL: a failed run left files:"; echo "$left"; fail=1; fi
if grep -q "\.tmp" <<<"$left"; then echo "FAIL: temporary files left:"; echo "$left"; fail=1; fi
exit $fail
