#!/usr/bin/env bash
# The paper's scale (bench/RESULTS.md, "The paper's scale"): a 512x512x1877 int16 volume,
# the Visible Man's full height, made by stacking vhm_head's 245 slices seven and a half
# times, every other copy mirrored in z so that each join repeats a slice instead of
# jumping from the top of the head to the neck; encoded with --stream at keep 7 and
# rendered with skin at 512x1024 on 2 threads, beside VTK's fixed-point ray caster on the
# same voxels. Usage: bench/paper_scale.sh [BUILD_DIR] [WORK_DIR] [FRAMES]
set -euo pipefail
build=${1:-build}
work=${2:-/tmp/wvol-paper-scale}
frames=${3:-5}
wvol=$build/cli/wvol
data=../shared/data/vhm_head.raw.gz
[[ -f $data ]] || { echo "bench/paper_scale.sh: $data not found: skipped (see ../shared/data/README)"; exit 0; }
mkdir -p "$work"
if [[ ! -f $work/vm1877.raw ]]; then
  gzip -dc "$data" | /usr/bin/python3 -c '
import sys
import numpy as np
head = np.frombuffer(sys.stdin.buffer.read(), dtype="<i2").reshape(245, 512, 512)
out = open(sys.argv[1], "wb")
for k in range(1877):
    j, i = divmod(k, 245)
    out.write(head[i if j % 2 == 0 else 244 - i].tobytes())
' "$work/vm1877.raw"
  printf 'NRRD0004\ntype: short\ndimension: 3\nsizes: 512 512 1877\nspacings: 1 1 1\nendian: little\nencoding: raw\ndata file: vm1877.raw\n' > "$work/vm1877.nhdr"
fi
/usr/bin/time -f "encode wall %e s, peak RSS %M KB" "$wvol" encode "$work/vm1877.nhdr" -o "$work/vm1877.wvol" -f -q --stream --keep 7 -T 2 --json |
  /usr/bin/python3 -c 'import json, sys; j = json.load(sys.stdin); print("file", j["file_bytes"], "bytes, ratio %.2f, PSNR %.2f dB, encode %.2f s" % (j["ratio"], j["psnr_db"], j["encode_seconds"]))'
"$wvol" render "$work/vm1877.wvol" --tf skin --size 512x1024 -T 2 --frames "$frames" -o "$work/vm1877-skin.png" -f --json |
  /usr/bin/python3 -c 'import json, sys; j = json.load(sys.stdin); s = j["seconds"]; print("wvol render: open %.2f s, first frame %.3f s, frame median %.3f s" % (s.get("open", float("nan")), s.get("first_frame", float("nan")), s["frame_median"]))'
/usr/bin/python3 bench/vtk_render.py "$work/vm1877.nhdr" --preset skin --width 512 --height 1024 --threads 2 --frames "$frames" \
  --out "$work/vm1877-vtk.png" -f | /usr/bin/python3 -c 'import json, sys; j = json.load(sys.stdin); print("vtk:", {k: v for k, v in j.items() if "second" in k or "frame" in k})'
