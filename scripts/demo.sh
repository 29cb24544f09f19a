#!/usr/bin/env bash
# The main job: encode a volume at keep 7 and losslessly, decode it, summarize, and render
# the keep-7 file with the skin and bone presets.
# Usage: scripts/demo.sh BUILD_DIR [VOLUME]   (default: the built-in CT head phantom)
set -euo pipefail
build=${1:?build dir}
input=${2:-}
bin="$build/cli"
out=out/demo
mkdir -p "$out"

if [[ -z $input ]]; then
  input="$out/phantom.nrrd"
  "$bin/wvol" phantom -o "$input" -f
fi
name=$(basename "$input")
name=${name%.*}

echo "== encode (keep 7%, then lossless)"
"$bin/wvol-encode" "$input" -o "$out/$name.wvol" --keep 7 -f --json > "$out/$name.encode.json"
"$bin/wvol-encode" "$input" -o "$out/$name-lossless.wvol" --lossless -f --json > "$out/$name-lossless.encode.json"
echo "== info"
"$bin/wvol" info "$out/$name.wvol"
echo "== decode"
"$bin/wvol-decode" "$out/$name.wvol" -o "$out/$name-decoded.nrrd" -f
"$bin/wvol-decode" "$out/$name-lossless.wvol" -o "$out/$name-lossless-decoded.nrrd" -f
"$bin/wvol" check -q "$out/$name.wvol" "$out/$name-lossless.wvol"

echo "== quality summary"
field() { grep -o "\"$2\":[^,}]*" "$1" | head -1 | cut -d: -f2 | tr -d '"'; }
printf '%-10s %12s %9s %11s %10s %10s %8s %9s\n' mode bytes ratio bits/voxel PSNR_dB SNR_dB RMSE max_err
for mode in keep7 lossless; do
  json="$out/$name.encode.json"
  [[ $mode == lossless ]] && json="$out/$name-lossless.encode.json"
  num() { local v; v=$(field "$json" "$1"); [[ $v == inf ]] && echo inf || printf "%.${2}f" "$v"; }
  printf '%-10s %12s %9s %11s %10s %10s %8s %9s\n' "$mode" "$(field "$json" file_bytes)" "$(num ratio 2)" \
    "$(num bits_per_voxel 3)" "$(num psnr_db 2)" "$(num snr_db 2)" "$(num rmse 3)" "$(num max_abs_error 0)"
done
echo "== render (front view, 512x1024, from the keep-7 file)"
for tf in skin bone; do
  "$bin/wvol" render "$out/$name.wvol" -o "$out/$name-$tf.png" --tf "$tf" -f --stats | sed -n '2p;6p'
  echo "   image: $out/$name-$tf.png"
done
echo "outputs are in $out/"
