#!/usr/bin/env bash
# Volumes larger than memory (bench/RESULTS.md, "Streaming encode"): a generated head of
# SIZE^3 int16 (default 2048: 16 GiB) written by `wvol phantom`, then encoded with
# `wvol-encode --stream --keep 7`, with peak RSS and time; and the speed of --stream
# against the in-memory encoder on vhm_head (raw, 1 thread, ROUNDS rounds alternated).
# Usage: bench/stream.sh [BUILD_DIR] [SIZE] [WORK_DIR] [ROUNDS]
set -euo pipefail
build=${1:-build}
size=${2:-2048}
work=${3:-/tmp/wvol-stream-bench}
rounds=${4:-5}
wvol=$build/cli/wvol
mkdir -p "$work"
big=$work/head$size.raw
timed() {  # timed LABEL CMD...: one line "LABEL wall_s peak_rss_kb"
  local label=$1
  shift
  /usr/bin/time -f "$label %e %M" "$@" 2>&1 > /dev/null | tail -1
}
if [[ ! -f $big ]]; then
  timed "phantom-$size" "$wvol" phantom -o "$big" --size "$size" -q
fi
timed "stream-encode-$size" "$wvol" encode "$big" --dims "$size" "$size" "$size" --type i16 -o "$work/head$size.wvol" -f -q --stream --keep 7
ls -l "$work/head$size.wvol" | awk '{ print "file-bytes", $5 }'

data=../shared/data/vhm_head.raw.gz
[[ -f $data ]] || { echo "bench/stream.sh: $data not found: the in-memory comparison skipped"; exit 0; }
gzip -dc "$data" > "$work/vhm.raw"
for ((i = 0; i < rounds; ++i)); do
  timed memory "$wvol" encode "$work/vhm.raw" --dims 512 512 245 --type i16 -o "$work/m.wvol" -f -q --keep 7 -T 1
  timed stream "$wvol" encode "$work/vhm.raw" --dims 512 512 245 --type i16 -o "$work/s.wvol" -f -q --keep 7 -T 1 --stream
done
cmp "$work/m.wvol" "$work/s.wvol" && echo "vhm_head: the same file"
