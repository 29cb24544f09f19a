#!/usr/bin/env bash
# Runs every fuzz target for SECONDS each (libFuzzer, ASan+UBSan; as many at once as there
# are cores, FUZZ_JOBS to choose), from the seeds in
# fuzz/corpus/TARGET (and the golden vectors for decode_fuzzer). New inputs go to a
# scratch corpus in BUILD/corpus/TARGET; crashes to fuzz/crashes/TARGET/ (then: minimize,
# fix, commit the file: ctest replays it from then on). Limits make a decompression bomb
# or a runaway allocation a finding: -malloc_limit_mb, -rss_limit_mb, -timeout.
# Usage: fuzz/run.sh BUILD_DIR SECONDS
set -uo pipefail
cd "$(dirname "$0")/.."
build=$1
seconds=${2:-60}
targets="${FUZZ_TARGETS:-decode_fuzzer access_fuzzer roundtrip_fuzzer model_fuzzer nrrd_fuzzer tf_fuzzer metaimage_fuzzer nifti_fuzzer dicom_fuzzer}"
summary=$build/fuzz-summary.txt
: > "$summary"
rm -f "$build"/fuzz-*.result
parallel=${FUZZ_JOBS:-$(nproc)}  # targets fuzzed at once, each on one core

run_one() {  # TARGET: fuzz it, then write its summary line to BUILD/fuzz-TARGET.result
  local t=$1
  mkdir -p "$build/corpus/$t" "fuzz/crashes/$t"
  local seeds=(fuzz/corpus/$t)
  [[ $t == decode_fuzzer ]] && seeds+=(formats/testvectors/v[0-9]* formats/testvectors/must-fail)
  local log=$build/fuzz-$t.log
  # GDCM's own codecs leak on damaged streams (fuzz/lsan-gdcm.supp).
  [[ $t == dicom_fuzzer ]] && export LSAN_OPTIONS=suppressions=$PWD/fuzz/lsan-gdcm.supp
  # Round trips: edges only. Hit-count features reward ever larger volumes, each new loop
  # count a "feature", and the corpus drifted to 27-block inputs at under half the speed.
  # And schedule inputs by their run time too (cheap ones up to 30x as often): from the same
  # corpus side by side, 1.42x the executions at the same edge coverage (fuzz/README.md).
  local extra=()
  [[ $t == roundtrip_fuzzer ]] && extra+=(-use_counters=0 -entropic_scale_per_exec_time=1)
  "$build/fuzz/$t" "$build/corpus/$t" "${seeds[@]}" "${extra[@]}" -max_total_time="$seconds" -timeout=10 \
    -rss_limit_mb=2048 -malloc_limit_mb=1024 -artifact_prefix="fuzz/crashes/$t/" -print_final_stats=1 \
    > "$log" 2>&1
  local rc=$?
  local runs cov ft
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$')
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*')
  ft=$(grep -o 'ft: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*')
  echo "$t: ${runs:-?} executions in ${seconds} s, coverage ${cov:-?} edges, ${ft:-?} features, exit $rc" \
    > "$build/fuzz-$t.result"
  return $rc
}

for t in $targets; do
  while (( $(jobs -rp | wc -l) >= parallel )); do wait -n || true; done
  run_one "$t" &
done
wait
failed=0
for t in $targets; do
  line=$(cat "$build/fuzz-$t.result" 2> /dev/null || echo "$t: no result, exit 1")
  echo "$line" | tee -a "$summary"
  if [[ $line != *"exit 0" ]]; then
    failed=1
    grep -E "ERROR|invariant|SUMMARY|Test unit written" "$build/fuzz-$t.log" | head -5
  fi
done
exit $failed
