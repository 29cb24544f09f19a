#!/usr/bin/env bash
# Regenerates the codec tables of bench/RESULTS.md into bench/results/.
# Usage: bench/codec.sh BUILD_DIR [REPEAT]
set -euo pipefail
build=${1:-build}
repeat=${2:-5}
data=../shared/data
mkdir -p bench/results
for name in vhm_head cthead; do
  if [[ ! -f $data/$name.nhdr ]]; then
    echo "bench: $data/$name.nhdr not found, skipping $name" >&2
    continue
  fi
  "$build/cli/wvol" bench codec "$data/$name.nhdr" --repeat "$repeat" | tee "bench/results/codec-$name.md"
  # The lossless reference: zstd -19 on the same raw voxel bytes.
  tmp=$(mktemp -d /tmp/wvol-bench.XXXXXX)
  "$build/cli/wvol-encode" -q "$data/$name.nhdr" -o "$tmp/v.wvol" --lossless
  "$build/cli/wvol-decode" -q "$tmp/v.wvol" -o "$tmp/v.raw"
  raw_bytes=$(stat -c %s "$tmp/v.raw")
  zstd_bytes=$(zstd -19 -T2 -q -c "$tmp/v.raw" | wc -c)
  echo "zstd -19 -T2 on the raw bytes: $zstd_bytes bytes, ratio $(awk -v a="$raw_bytes" -v b="$zstd_bytes" 'BEGIN { printf "%.3f", a / b }')" \
    | tee -a "bench/results/codec-$name.md"
  rm -rf "$tmp"
done
