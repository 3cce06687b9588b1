#!/usr/bin/env bash
# Fuzzes each reader with libFuzzer (clang, AddressSanitizer + UBSan): scripts/fuzz.sh [SECONDS]
# runs every target for SECONDS (default 60), seeded from fuzz/corpus (crops of the real
# satellite images, a real model, real flow curves), the bad-input catalogue and the kept
# regressions. NEPHELE_FUZZ_SEED=N fixes libFuzzer's random seed (CI uses 1, so a run there
# repeats, as a prefix, one checked here); unset, every run explores anew.
# Resident memory is capped at 2 GiB, and any single allocation over 3 GiB fails (returns
# NULL, as malloc does on a machine without the memory or overcommit), the same on every
# machine: a library that then crashes is a crash found (libnetcdf did: netcdf_header.h).
# A crash input is copied to fuzz/regressions/TARGET/ (commit it with the fix: the replay tests
# run it ever after) and the script exits 1; a timeout or out-of-memory input is kept and
# reported without failing. Prints executions per target.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
cmake --preset fuzz >/dev/null
cmake --build --preset fuzz -j "$(nproc)"
status=0
summary=""
for t in fuzz_model fuzz_flow_json fuzz_svg fuzz_image; do
  work=build-fuzz/corpus/$t crashes=build-fuzz/crashes/$t
  # A seeded run starts from the seeds alone, so it repeats exactly; otherwise the corpus of
  # earlier runs here is kept and grown.
  if [ -n "${NEPHELE_FUZZ_SEED:-}" ]; then rm -rf "$work"; fi
  mkdir -p "$work" "$crashes"
  cp fuzz/corpus/$t/* "$work/"
  # Crash inputs seed the run; the kept timeout / out-of-memory ones would end it at once
  # (ctest replays them all, without the fuzzer's limits).
  find fuzz/regressions/$t -type f ! -name .keep ! -name 'oom-*' ! -name 'timeout-*' -exec cp {} "$work/" \;
  case $t in
    fuzz_model) cp tests/data/bad/model_*.json "$work/" ;;
    fuzz_flow_json) cp tests/data/bad/flow_*.json "$work/" ;;
    fuzz_svg) cp tests/data/bad/flow_*.svg "$work/" ;;
    fuzz_image) cp tests/data/bad/*.png tests/data/bad/*.tif tests/data/bad/*.nc "$work/" ;;
  esac
  log=build-fuzz/$t.log
  echo "fuzz: $t for $seconds s"
  set +e
  ASAN_OPTIONS=allocator_may_return_null=1:max_allocation_size_mb=3072:detect_leaks=0 \
  build-fuzz/fuzz/$t "$work" -max_total_time="$seconds" -timeout=30 -rss_limit_mb=2048 -max_len=65536 -reload=0 \
    ${NEPHELE_FUZZ_SEED:+-seed="$NEPHELE_FUZZ_SEED"} -print_final_stats=1 -artifact_prefix="$crashes/" >"$log" 2>&1
  rc=$?
  set -e
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  crashed=$(find "$crashes" -type f ! -name 'timeout-*' ! -name 'oom-*' ! -name 'slow-unit-*' | wc -l)
  slow=$(find "$crashes" -type f \( -name 'timeout-*' -o -name 'oom-*' \) | wc -l)
  summary+=$(printf '%-15s %10s executions in %s s, %s crash inputs, %s timeout/out-of-memory inputs' \
    "$t" "${runs:-?}" "$seconds" "$crashed" "$slow")$'\n'
  if [ "$crashed" != 0 ] || { [ "$rc" != 0 ] && [ "$slow" = 0 ]; }; then
    status=1
    tail -40 "$log"
  elif [ "$slow" != 0 ]; then
    # A unit over 30 s or 2 GiB resident (docs/reliability.md). Reported and kept, not failed:
    # replay it in a normal build to judge.
    echo "fuzz: $t: timeout or out-of-memory input (kept in fuzz/regressions/$t); see $log"
    grep -m3 -E "SUMMARY|==ERROR" "$log" || true
  fi
  find "$crashes" -type f -exec cp {} fuzz/regressions/$t/ \;
done
printf '%s' "$summary"
exit $status
