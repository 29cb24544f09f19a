#!/usr/bin/env bash
# Two builds of wvol side by side, interleaved run by run: whether their files, voxels and
# images are identical, and the median time of each step with the ratio B/A. For checking
# that a change which should not move behaviour or speed does not.
# Usage: bench/compare.sh WVOL_A WVOL_B [VOLUME] [RUNS]
#   e.g. bench/compare.sh /tmp/before/build/cli/wvol build/cli/wvol ../shared/data/vhm_head.nhdr 7
set -euo pipefail
a=$1 b=$2
volume=${3:-../shared/data/vhm_head.nhdr}
runs=${4:-5}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# Seconds one command takes (its output discarded).
seconds() {
    local t0
    t0=$(date +%s.%N)
    "$@" > /dev/null 2>&1
    echo "$(date +%s.%N) - $t0" | bc
}
median() { printf '%s\n' "$@" | sort -g | awk '{v[NR] = $1} END {print v[int((NR + 1) / 2)]}'; }

steps=(encode-keep7-T1 encode-keep7-T2 encode-lossless-T2 decode-T2 render-skin-T2 render-bone-T2)
# Step s of build `bin` (named `who`); the outputs land in $work/who.*.
run_step() {
    local who=$1 bin=$2 step=$3
    case $step in
        encode-keep7-T1) seconds "$bin" encode "$volume" -o "$work/$who.wvol" --keep 7 -T 1 -f -q ;;
        encode-keep7-T2) seconds "$bin" encode "$volume" -o "$work/$who.wvol" --keep 7 -T 2 -f -q ;;
        encode-lossless-T2) seconds "$bin" encode "$volume" -o "$work/$who-lossless.wvol" --lossless -T 2 -f -q ;;
        decode-T2) seconds "$bin" decode "$work/$who.wvol" -o "$work/$who.raw" -T 2 -f -q ;;
        render-skin-T2) seconds "$bin" render "$work/$who.wvol" -o "$work/$who-skin.png" --tf skin -T 2 -f ;;
        render-bone-T2) seconds "$bin" render "$work/$who.wvol" -o "$work/$who-bone.png" --tf bone -T 2 -f ;;
    esac
}

declare -A times
for ((r = 0; r < runs; ++r)); do
    for step in "${steps[@]}"; do
        times[A,$step]+="$(run_step A "$a" "$step") "
        times[B,$step]+="$(run_step B "$b" "$step") "
    done
done

echo "$volume, $runs runs each, interleaved"
for f in .wvol -lossless.wvol .raw -skin.png -bone.png; do
    cmp -s "$work/A$f" "$work/B$f" && same=identical || same=DIFFERENT
    echo "  $f: $same"
done
printf '%-20s %10s %10s %8s\n' step "A s" "B s" B/A
for step in "${steps[@]}"; do
    # shellcheck disable=SC2086  # the lists are space-separated on purpose
    ta=$(median ${times[A,$step]}) tb=$(median ${times[B,$step]})
    printf '%-20s %10.3f %10.3f %8.2f\n' "$step" "$ta" "$tb" "$(echo "$tb / $ta" | bc -l)"
done
