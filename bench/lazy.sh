#!/usr/bin/env bash
# Lazily opened files and memory against volume size (bench/RESULTS.md, "Lazily opened
# files"). For generated heads (`wvol phantom`) of 128 MiB to 16 GiB int16, encoded with
# --stream --keep 7: the peak resident size of the encode (in memory where it fits, and
# streamed), of open, render (skin, 512x1024, 2 threads) and decode, eagerly and lazily
# with a cache of CACHE (default 1 GB); and on the largest, lazy access times
# (bench/lazy_access.cpp: one voxel cold and warm, a random axial slice cold and warm).
# Writes bench/results/memory.csv and, with gnuplot, bench/charts/memory.{png,svg}.
# Usage: bench/lazy.sh [BUILD_DIR] [WORK_DIR] [CACHE] [SIZES...]
#   SIZES: XxYxZ (default 512x512x256 1024x1024x512 2048x2048x512 2048x2048x2048)
set -euo pipefail
build=${1:-build}
work=${2:-/tmp/wvol-lazy-bench}
cache=${3:-1000000000}
shift 3 || true
sizes=("$@")
[[ ${#sizes[@]} -gt 0 ]] || sizes=(512x512x256 1024x1024x512 2048x2048x512 2048x2048x2048)
wvol=$build/cli/wvol
mkdir -p "$work" bench/results bench/charts
# In-memory encodes above this many voxel bytes are left out: the encoder holds ~3.3x the
# volume, more than this machine's 24 GB leaves beside the page cache.
memory_encode_limit=$((2 << 30))
peak() {  # peak LABEL CMD...: prints the command's peak RSS in MB and wall seconds
  local out
  out=$( { /usr/bin/time -f "%M %e" "$@" > /dev/null 2> "$work/err"; } 2>&1 ) || { cat "$work/err" >&2; return 1; }
  tail -1 "$work/err" | awk '{ printf "%.1f %s\n", $1 / 1024, $2 }'
}
g++ -O2 -std=c++20 bench/lazy_access.cpp -Icodec/include "$build/codec/libwvol_codec.a" -lzstd -lxxhash \
  -lpthread -o "$work/lazy_access"
csv=bench/results/memory.csv
echo "volume_bytes,step,mode,peak_rss_mb,seconds" > "$work/memory.csv"
row() { echo "$1,$2,$3,$4,$5" >> "$work/memory.csv"; echo "$1 $2 $3: $4 MB, $5 s"; }
for s in "${sizes[@]}"; do
  IFS=x read -r nx ny nz <<< "$s"
  bytes=$((nx * ny * nz * 2))
  raw=$work/head$s.raw
  file=$work/head$s.wvol
  [[ -f $raw ]] || "$wvol" phantom -o "$raw" --size "$s" -q
  if ((bytes <= memory_encode_limit)); then
    read -r m t < <(peak "$wvol" encode "$raw" --dims "$nx" "$ny" "$nz" --type i16 -o "$work/m.wvol" -f -q --keep 7 -T 2)
    row "$bytes" encode eager "$m" "$t"
  fi
  read -r m t < <(peak "$wvol" encode "$raw" --dims "$nx" "$ny" "$nz" --type i16 -o "$file" -f -q --keep 7 -T 2 --stream)
  row "$bytes" encode lazy "$m" "$t"
  for mode in eager lazy; do
    c=0; [[ $mode == lazy ]] && c=$cache
    flags=(); [[ $mode == lazy ]] && flags=(--cache "$cache")
    read -r m t < <(peak "$work/lazy_access" "$file" "$c" 2)
    "$work/lazy_access" "$file" "$c" 2 > "$work/access-$mode-$s.txt"
    row "$bytes" open "$mode" "$(awk '/rss_after_open_mb/ { print $4 }' "$work/access-$mode-$s.txt")" \
      "$(awk '/rss_after_open_mb/ { print $2 }' "$work/access-$mode-$s.txt")"
    "$wvol" render "$file" -o "$work/r.png" -f --json -T 2 --size 512x1024 --frames 2 "${flags[@]}" > "$work/render-$mode-$s.json"
    # seconds: open plus the first frame (which expands every chunk it reads, when lazy).
    read -r m t frame < <(/usr/bin/python3 -c "import json; j = json.load(open('$work/render-$mode-$s.json')); \
s = j['seconds']; print(round(j['peak_rss_bytes'] / 2**20, 1), round(s['open'] + s['first_frame'], 3), s['frame_median'])")
    row "$bytes" render "$mode" "$m" "$t"
    echo "  frame after the first: $frame s"
    read -r m t < <(peak "$wvol" decode "$file" -o "$work/d.raw" -f -q -T 2 "${flags[@]}")
    row "$bytes" decode "$mode" "$m" "$t"
    rm -f "$work/d.raw"
  done
  cat "$work/access-lazy-$s.txt"
done
cp "$work/memory.csv" "$csv"
if command -v gnuplot > /dev/null; then
  gnuplot -e "csv='$csv'; outdir='bench/charts'" bench/memory.gp
else
  echo "bench/lazy.sh: gnuplot not found: chart skipped (scripts/install-deps.sh bench)" >&2
fi
