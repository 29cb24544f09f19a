#!/usr/bin/env bash
# Distributed rendering on this machine, and the model beyond it.
# Usage: bench/mpi.sh [BUILD_DIR] [ROUNDS]
# On vhm_head at keep 7, skin, 512x1024 (the paper's image): 1 rank x 1 thread, 2 ranks x
# 1 thread and 1 rank x 2 threads, alternated ROUNDS times (median of 5 frames each, then
# the median over rounds); the communication/render ratio per rank; then per-tile times of
# one process at tiles 16 and 32 feed `wvol bench mpi-model` (bench/results/mpi-model*.csv,
# bench/charts/mpi-model-*.{png,svg}).
set -euo pipefail
build=${1:-build}
rounds=${2:-5}
wvol=$build/cli/wvol
data=../shared/data/vhm_head.nhdr
[[ -f $data ]] || { echo "bench/mpi.sh: $data not found: skipped (see ../shared/data/README)"; exit 0; }
command -v mpiexec > /dev/null || { echo "bench/mpi.sh: mpiexec not found (scripts/install-deps.sh mpi)"; exit 1; }
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_btl=self,vader

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$wvol" encode "$data" -o "$work/k7.wvol" --keep 7 -q

frame() {  # prints the median frame time of one run: frame ARGS...
  "$@" --frames 5 --json | /usr/bin/python3 -c 'import json, sys; print(json.load(sys.stdin)["seconds"]["frame_median"])'
}
common=("$work/k7.wvol" --tf skin --size 512x1024 -o "$work/x.png" -f)
declare -a a b c
for ((i = 0; i < rounds; ++i)); do
  a+=("$(frame "$wvol" render "${common[@]}" -T 1)")
  b+=("$(frame mpiexec --bind-to none -n 2 "$wvol" render "${common[@]}" -T 1)")
  c+=("$(frame "$wvol" render "${common[@]}" -T 2)")
done
/usr/bin/python3 - "${a[*]}" "${b[*]}" "${c[*]}" <<'EOF'
import statistics, sys
a, b, c = ([float(x) for x in s.split()] for s in sys.argv[1:4])
ma, mb, mc = statistics.median(a), statistics.median(b), statistics.median(c)
print("| layout | frame s (median of rounds) | runs |")
print("|---|---:|---|")
for name, m, v in (("1 rank x 1 thread", ma, a), ("2 ranks x 1 thread", mb, b), ("1 rank x 2 threads", mc, c)):
    print(f"| {name} | {m:.4f} | {' '.join(f'{x:.4f}' for x in v)} |")
print()
print(f"speed-up of 2 ranks over 1 rank (1 thread each): {ma / mb:.2f}x")
print(f"2 ranks x 1 thread against 1 rank x 2 threads: {mb / mc:.2f}x the time")
EOF

echo
echo "communication against render time per rank (last of 5 frames, 2 ranks x 1 thread):"
mpiexec --bind-to none -n 2 "$wvol" render "${common[@]}" -T 1 --frames 5 --json | /usr/bin/python3 -c '
import json, sys
j = json.load(sys.stdin)
for r, (t, rs, cs, q) in enumerate(zip(j["rank_tiles"], j["rank_render_s"], j["rank_comm_s"], j["rank_comm_ratio"])):
    print(f"  rank {r}: {t:.0f} tiles, render {rs:.4f} s, communication {cs:.6f} s, ratio {q:.2e}")
print("  replication (%s): %.4f s" % (j["replicate"], j["seconds"]["replicate"]))'

echo
for t in 16 32; do
  "$wvol" render "${common[@]}" -T 1 --tile "$t" --frames 3 --json > "$work/tiles$t.json"
done
"$wvol" bench mpi-model "$work/tiles16.json" "$work/tiles32.json" --out bench/results --charts bench/charts -f > /dev/null
echo "model: bench/results/mpi-model.csv, bench/charts/mpi-model-{speedup,efficiency,time,tiles}.png"
