#!/usr/bin/env bash
# Smoke test of every `wvol bench` command and of the charts, on a small phantom: each
# runs to the end, writes what it says, and its JSON parses. Timings are not judged here
# (benchmarks make claims; tests do not). Needs gnuplot and VTK's Python (make test
# installs both); exits 77, saying why, where one is missing.
# Usage: bench_test.sh BIN_DIR SOURCE_DIR
set -uo pipefail
bin=$(cd "$1" && pwd)
src=$(cd "$2" && pwd)
here=$(cd "$(dirname "$0")" && pwd)
source "$here/lib.sh"

command -v gnuplot > /dev/null || skip_all "gnuplot is not on PATH (scripts/install-deps.sh bench)"
/usr/bin/python3 -c 'import vtk' 2> /dev/null || skip_all "VTK's Python is missing (scripts/install-deps.sh vtk)"
json_ok() { /usr/bin/python3 -c 'import json, sys; json.load(open(sys.argv[1]))' "$1"; }
# all_files NAME FILE...: every file exists and is not empty.
all_files() {
  local name=$1 f
  shift
  for f in "$@"; do [[ -s $f ]] || { bad "$name" "missing or empty: $f"; return; }; done
  ok "$name"
}

"$bin/wvol" phantom -o head.nrrd --size 48 -q
"$bin/wvol-encode" head.nrrd -o head.wvol -q

expect_ok "bench codec" "$bin/wvol" bench codec head.nrrd --keep 7 --threads 1 --repeat 1 --json
json_ok out.txt && grep -q '"keep 7%"' out.txt && grep -q '"lossless"' out.txt && ok "bench codec: JSON rows for keep 7 and lossless" ||
  bad "bench codec JSON" "$(head -c 300 out.txt)"

expect_ok "bench access" "$bin/wvol" bench access head.nrrd --keep 7 --repeat 1 --fetches 1000 --json
json_ok out.txt && grep -q '"wvol_7"' out.txt && ok "bench access: JSON with the keep-7 column" || bad "bench access JSON" "$(head -c 300 out.txt)"

expect_ok "bench render (with VTK)" "$bin/wvol" bench render head.nrrd --keep 7 --tf skin --size 32x48 --frames 5 -T 1 \
  --out images --vtk-script "$src/bench/vtk_render.py" --json
json_ok out.txt && [[ $(grep -c '"name"' out.txt) -eq 5 ]] && grep -q '"VTK' out.txt &&
  ok "bench render: five contenders, VTK among them" || bad "bench render JSON" "$(grep '"name"' out.txt)"
all_files "bench render images" images/reference-skin-front-32x48.png images/raw-skin-front-32x48.png \
  images/keep7-skin-front-32x48.png images/vtk-skin-front-32x48.png
expect_ok "bench render: two views and sizes" "$bin/wvol" bench render head.nrrd --keep 7 --tf bone --size 32x48,40x40 \
  --view front,oblique --frames 2 -T 1 --out images --no-vtk -f --json
json_ok out.txt && [[ $(grep -c '"name"' out.txt) -eq 13 ]] && grep -q '"oblique"' out.txt && grep -q '"40x40"' out.txt &&
  grep -q '"vs_raw"' out.txt && ok "bench render: 4 configurations, the first with brute force" ||
  bad "bench render views and sizes" "$(grep '"name"\|"view"\|"size"' out.txt | head -20)"
expect_fail "bench render --view takes front and oblique" 2 "front and oblique" "$bin/wvol" bench render head.nrrd \
  --view side
expect_fail "bench render --size takes WIDTHxHEIGHT" 2 "WIDTHxHEIGHT" "$bin/wvol" bench render head.nrrd --size 32,48

expect_ok "bench lod" "$bin/wvol" bench lod head.nrrd --sizes 32x32,48x48 --frames 1 -T 1 --csv lod.csv --charts charts \
  --script "$src/bench/lod.gp" --title head
all_files "bench lod CSV and charts" lod.csv charts/lod-head-skin.png charts/lod-head-bone.svg charts/lod-cells-head.png \
  charts/lod-coefficients-head.svg charts/lod-samples-head.png

expect_ok "bench scene" "$bin/wvol" bench scene head.nrrd --size 32x48 -T 1
grep -q '| skin | yes |' out.txt && grep -q '| bone | yes |' out.txt && ok "bench scene: a row per transfer function" ||
  bad "bench scene table" "$(cat out.txt)"

expect_fail "bench lod --lod-error takes pixel budgets" 2 "pixel budgets" "$bin/wvol" bench lod head.nrrd --lod-error 1,x \
  --csv lod2.csv --charts ''
expect_fail "render --budget-ms needs --lod auto" 2 "needs --lod auto" "$bin/wvol" render head.wvol -o b.png --budget-ms 50
expect_ok "render --lod auto --budget-ms over frames" "$bin/wvol" render head.wvol -o b.png --size 48x48 --lod auto \
  --budget-ms 50 --frames 3 --json
grep -q '"samples_at_level"' out.txt && grep -q '"budget_ms": 50' out.txt && ok "render --json: samples per level and the budget" ||
  bad "render --json LOD fields" "$(head -c 400 out.txt)"
expect_ok "render --json at tile 16" "$bin/wvol" render head.wvol -o r16.png --size 64x64 --tile 16 --json
mv out.txt run16.json
expect_ok "render --json at tile 32" "$bin/wvol" render head.wvol -o r32.png --size 64x64 --tile 32 --json
mv out.txt run32.json
expect_ok "bench mpi-model" "$bin/wvol" bench mpi-model run16.json run32.json --ranks 1,2,4 --tiles-at 4 --out mpi \
  --charts charts --script "$src/bench/mpi_model.gp"
all_files "bench mpi-model CSV and charts" mpi/mpi-model.csv mpi/mpi-model-tiles.csv charts/mpi-model-speedup.png \
  charts/mpi-model-efficiency.svg charts/mpi-model-time.png charts/mpi-model-tiles.svg
# Without --tiles-at, the tiles chart lists the largest count of --ranks (the default, 64, is not there).
expect_ok "bench mpi-model, tiles at the largest rank count" "$bin/wvol" bench mpi-model run16.json --ranks 1,2 \
  --out mpi2 --charts charts2 --script "$src/bench/mpi_model.gp"
all_files "bench mpi-model tiles chart without --tiles-at" charts2/mpi-model-tiles.svg
expect_fail "bench mpi-model --tiles-at not in --ranks" 2 "tiles-at must be one of" "$bin/wvol" bench mpi-model \
  run16.json --ranks 1,2 --tiles-at 3 --out mpi3 --charts ''

# The sweep's charts come from the script built into the binary (bench/charts.gp).
expect_ok "report --sweep with charts" "$bin/wvol" report head.nrrd --sweep 3,7 --out sweep --repeat 1 -q
all_files "sweep CSV, JSON and charts" sweep/results-head.csv sweep/results-head.json sweep/rd-head.png sweep/rd-head.svg \
  sweep/speed-head.png sweep/maxerr-head.svg
for svg in charts/*.svg sweep/*.svg; do
  grep -q '<svg' "$svg" || bad "chart $svg is an SVG"
done
no_temp_files "no temp files after the benchmarks"
finish
