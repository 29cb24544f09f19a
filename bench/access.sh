#!/usr/bin/env bash
# Regenerates the random-access table of bench/RESULTS.md into bench/results/.
# Usage: bench/access.sh BUILD_DIR [REPEAT]
set -euo pipefail
build=${1:-build}
repeat=${2:-5}
data=../shared/data/vhm_head.nhdr
if [[ ! -f $data ]]; then
  echo "bench: $data not found, skipping the access benchmark" >&2
  exit 0
fi
mkdir -p bench/results
"$build/cli/wvol" bench access "$data" --repeat "$repeat" | tee bench/results/access-vhm_head.md
"$build/cli/wvol" bench access "$data" --repeat "$repeat" --keep 7 --json > bench/results/access-vhm_head.json
