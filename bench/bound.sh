#!/usr/bin/env bash
# Size against a guaranteed maximum error: wvol's --max-error (both entropy stages) beside
# zfp's fixed-accuracy mode, which also bounds every voxel's error, at tolerances 1..64.
# Usage: bench/bound.sh [BUILD_DIR] [NAME ...]   (default: vhm_head cthead)
# Writes bench/results/bound-NAME.csv and, when gnuplot is there, bench/charts/bound-NAME.{png,svg}.
# Each wvol file is re-verified voxel by voxel with `wvol check --against` before it counts.
set -euo pipefail
build=${1:-build}
shift || true
names=("$@")
[[ ${#names[@]} -gt 0 ]] || names=(vhm_head cthead)
bounds=(1 2 4 8 16 32 64)
encode=$build/cli/wvol-encode
wvol=$build/cli/wvol
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p bench/results bench/charts

for name in "${names[@]}"; do
  nhdr=../shared/data/$name.nhdr
  [[ -f $nhdr ]] || { echo "bench/bound.sh: $nhdr not found: $name skipped (see ../shared/data/README)" >&2; continue; }
  csv=bench/results/bound-$name.csv
  echo "method,bound,bytes,max_error,rmse,keep_percent,encode_s" > "$work/out.csv"
  for stage in model zstd; do
    method=wvol; [[ $stage == zstd ]] && method=wvol_zstd
    for e in "${bounds[@]}"; do
      "$encode" "$nhdr" -o "$work/b.wvol" -f -q --json --max-error "$e" --entropy "$stage" > "$work/b.json"
      "$wvol" check "$work/b.wvol" --against "$nhdr" > /dev/null
      /usr/bin/python3 -c '
import json, sys
j = json.load(open(sys.argv[1]))
print("%s,%s,%d,%g,%.4f,%.3g,%.2f" % (sys.argv[2], sys.argv[3], j["file_bytes"], j["max_abs_error"],
                                      j["rmse"], j["keep_percent"], j["encode_seconds"]))' \
        "$work/b.json" "$method" "$e" >> "$work/out.csv"
      echo "bench/bound.sh: $name $method bound $e: $(tail -1 "$work/out.csv")" >&2
    done
  done
  # zfp reads raw voxels: the input through a lossless .wvol, so every input format works.
  "$encode" "$nhdr" -o "$work/l.wvol" -f -q --lossless
  "$build/cli/wvol-decode" "$work/l.wvol" -o "$work/raw.raw" -f -q
  read -r dims type < <("$wvol" info "$work/l.wvol" --json | /usr/bin/python3 -c '
import json, sys
j = json.load(sys.stdin)
print("x".join(map(str, j["dims"])), {"i16": "int16", "u16": "uint16", "u8": "uint8", "f32": "float32"}[j["type"]])')
  /usr/bin/python3 bench/zfp_tolerance.py "$work/raw.raw" "$dims" "$type" "${bounds[@]}" | tail -n +2 |
    awk -F, '{ printf "zfp,%s,%s,%s,%s,,\n", $1, $2, $3, $4 }' >> "$work/out.csv"
  mv "$work/out.csv" "$csv"
  echo "bench/bound.sh: $csv" >&2
  if command -v gnuplot > /dev/null; then
    gnuplot -e "csv='$csv'; outdir='bench/charts'; dataset='$name'" bench/bound.gp
  else
    echo "bench/bound.sh: gnuplot not found: chart skipped (scripts/install-deps.sh bench)" >&2
  fi
done
