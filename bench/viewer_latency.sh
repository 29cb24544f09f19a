#!/usr/bin/env bash
# `wvol view` latency in headless Chromium: vhm_head encoded at keep 7 (once, into
# BUILD_DIR/bench-cache/), skin and bone on a 768x768 canvas, 10 orbits and 10 wheel steps
# per slice axis each; prints a markdown table (median, p95, n) against the targets and
# writes it, with the raw figures as JSON, to bench/results/viewer-latency.{md,json}.
# Usage: bench/viewer_latency.sh [BUILD_DIR] [viewer_e2e.py options, e.g. --orbits 20
#        or --screenshot DIR for DIR/viewer-3d.png]
set -euo pipefail
build=${1:-build}
shift || true
data=../shared/data/vhm_head.nhdr
if [[ ! -f $data ]]; then
  echo "bench: $data not found, skipping the viewer latency benchmark" >&2
  exit 0
fi
if [[ ! -x $build/cli/wvol ]]; then
  echo "bench: no $build/cli/wvol (build it first)" >&2
  exit 1
fi
mkdir -p bench/results
set +e
/usr/bin/python3 tests/e2e/viewer_e2e.py "$build/cli/wvol" --bench --volume "$data" --keep 7 \
  --cache "$build/bench-cache" --size 768 --tf skin,bone \
  --json bench/results/viewer-latency.json "$@" | tee bench/results/viewer-latency.log
status=${PIPESTATUS[0]}
set -e
# The table alone (the lines from the heading to the end) for RESULTS.md.
sed -n '/^`wvol view` latency/,$p' bench/results/viewer-latency.log | grep -v '^viewer bench:' \
  > bench/results/viewer-latency.md || true
rm -f bench/results/viewer-latency.log
if [[ $status -eq 77 ]]; then
  echo "bench: skipped (see above)" >&2
  exit 0
fi
exit "$status"
