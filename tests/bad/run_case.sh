#!/usr/bin/env bash
# Runs one case of tests/bad/catalogue.txt: run_case.sh NEPHELE ROOT NAME.
# Passes when nephele exits with the expected status, its messages match the expected regex,
# no sanitizer or uncaught-exception report appears, and a failed run leaves no file behind
# (a successful one no temporary file).
set -uo pipefail
nephele=$1 root=$2 name=$3
catalogue=$root/tests/bad/catalogue.txt
line=$(grep -E "^${name} \| " "$catalogue") || { echo "no case '$name' in $catalogue"; exit 1; }
IFS='|' read -r _ expect regex options args <<<"$line"
trim() { local s=$1; s=${s#"${s%%[![:space:]]*}"}; echo "${s%"${s##*[![:space:]]}"}"; }
expect=$(trim "$expect") regex=$(trim "$regex") options=$(trim "$options") args=$(trim "$args")

out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
args=${args//@BAD@/$root/tests/data/bad}
args=${args//@S@/$root/data/samples}
args=${args//@OUT@/$out}
fsize=unlimited
for opt in ${options//,/ }; do
  case $opt in
    fsize=*) fsize=${opt#fsize=} ;;
    large) python3 "$root/tests/bad/make_bad_inputs.py" --large "$out" || exit 1 ;;
    -) ;;
    *) echo "unknown option '$opt'"; exit 1 ;;
  esac
done

# shellcheck disable=SC2086  # the arguments are words
log=$( (trap '' XFSZ; ulimit -f "$fsize"; exec timeout 300 "$nephele" $args) 2>&1 )
status=$?
echo "nephele $args"
echo "$log" | head -40
fail=0
if [ "$status" != "$expect" ]; then echo "FAIL: exit status $status, expected $expect"; fail=1; fi
if [ -n "$regex" ] && ! grep -Eq -- "$regex" <<<"$log"; then echo "FAIL: no message matching: $regex"; fail=1; fi
if grep -Eq "Sanitizer|runtime error:|terminate called|Segmentation" <<<"$log"; then echo "FAIL: crash report"; fail=1; fi
left=$(find "$out" -type f ! -name million_metaballs.json)
if [ "$status" != 0 ] && [ -n "$left" ]; then echo "FAIL: a failed run left files:"; echo "$left"; fail=1; fi
if grep -q "\.tmp" <<<"$left"; then echo "FAIL: temporary files left:"; echo "$left"; fail=1; fi
exit $fail
