#!/usr/bin/env bash
# Writes the hand-made and generated seeds of fuzz/corpus/ (the golden test vectors in
# formats/testvectors/ are passed to the decode fuzzer as a second corpus, not copied).
# Usage: fuzz/make_seeds.sh BUILD_DIR   (needs the wvol tool; ../shared/data/headsq.nrrd
# for its crops, skipped with a note when absent)
set -euo pipefail
cd "$(dirname "$0")/.."
wvol=$1/cli/wvol
c=fuzz/corpus
mkdir -p $c/decode_fuzzer $c/access_fuzzer $c/roundtrip_fuzzer $c/nrrd_fuzzer $c/tf_fuzzer
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# Small encodes of headsq: a 24^3 crop, lossy and lossless, with several chunk sizes.
if [[ -f ../shared/data/headsq.nrrd ]]; then
  "$wvol" encode ../shared/data/headsq.nrrd -o "$work/headsq.wvol" --lossless -q -f
  "$wvol" decode "$work/headsq.wvol" -o "$work/crop.nrrd" --region 20:44,20:44,34:58 -q -f
  "$wvol" encode "$work/crop.nrrd" -o $c/decode_fuzzer/headsq-crop-keep7.wvol --keep 7 -q -f
  "$wvol" encode "$work/crop.nrrd" -o $c/decode_fuzzer/headsq-crop-lossless.wvol --lossless -q -f
  "$wvol" encode "$work/crop.nrrd" -o $c/decode_fuzzer/headsq-crop-keep3-zstd19.wvol --keep 3 --zstd-level 19 -q -f
  cp "$work/crop.nrrd" $c/nrrd_fuzzer/headsq-crop.nrrd
else
  echo "make_seeds: ../shared/data/headsq.nrrd not found: no headsq crops" >&2
fi

# The access fuzzer reads 8 bytes of query seed before the file.
for f in formats/testvectors/v2.0/*.wvol formats/testvectors/v1.0/*.wvol $c/decode_fuzzer/*.wvol; do
  [[ -f $f ]] || continue
  { printf '\x2a\x00\x00\x00\x00\x00\x00\x00'; cat "$f"; } > "$c/access_fuzzer/$(basename "$f")"
done

# Round trip: type, 3 sizes, keep byte, scene byte (and its voxel picks), then voxel bytes.
printf '\x01\x10\x10\x10\x06\x00\x00\x10\xff\x7f\x00\x80' > $c/roundtrip_fuzzer/i16-17cubed-keep7
printf '\x03\x05\x03\x02\x63\x00\x00\x00\xc0\x7f\x00\x00\x80\x7f\xff\xff\x7f\x7f\x01\x00\x00\x00' > $c/roundtrip_fuzzer/f32-nan-inf-max-keep100
printf '\x00\x27\x27\x27\xc8\x00\x01\x02\x03\x04\x05' > $c/roundtrip_fuzzer/u8-40cubed-lossless
printf '\x02\x00\x00\x00\x00\x00' > $c/roundtrip_fuzzer/u16-1x1x1
printf '\x03\x20\x01\x11\x31\x00\x00\x00\x80\x00\x01\x00\x00\x00' > $c/roundtrip_fuzzer/f32-subnormal-keep50
# Scenes on 40 x 16 x 16, three blocks across: rows of a ramp, 128s, 255s; [255, 255] hides
# the first (the rule looks at its neighbour too).
{ printf '\x00\xc7\x0f\x0f\x00\x80\x27\x00\x27\x00'; for i in $(seq 0 15); do printf "\\x$(printf %02x $i)"; done
  for i in $(seq 16); do printf '\x80'; done; for i in $(seq 8); do printf '\xff'; done; } > $c/roundtrip_fuzzer/u8-40x16x16-keep1-scene
# Two intervals, [0, 3] and [0, 0], and spend_on_visible; rows of 0 and 3, 1000s, 2000s:
# the third block is hidden.
{ printf '\x03\xc7\x0f\x0f\x31\x83\x00\x00\x01\x00\x00\x00\x00\x00'; for i in $(seq 8); do printf '\x00\x00\x00\x00\x00\x00\x40\x40'; done
  for i in $(seq 16); do printf '\x00\x00\x7a\x44'; done; for i in $(seq 8); do printf '\x00\x00\xfa\x44'; done; } > $c/roundtrip_fuzzer/f32-40x16x16-keep50-scene2-spend

# NRRD: what the writer makes, and hand-made headers.
"$wvol" phantom -o "$work/p.nrrd" --size 8 -q -f && cp "$work/p.nrrd" $c/nrrd_fuzzer/phantom-8.nrrd
printf 'NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n\n\x00\x01\x02\x03\x04\x05\x06\x07' > $c/nrrd_fuzzer/uchar-raw.nrrd
printf 'NRRD0005\n# comment\ntype: short\ndimension: 3\nsizes: 2 1 1\nendian: big\nspacings: 0.5 0.5 2\nencoding: raw\n\n\x01\x00\xff\xfe' > $c/nrrd_fuzzer/short-big-endian.nrrd
printf 'NRRD0004\ntype: float\ndimension: 3\nsizes: 1 1 1\nspace directions: (1,0,0) (0,1,0) (0,0,1)\nencoding: raw\n\n\x00\x00\x80\x3f' > $c/nrrd_fuzzer/float-space-directions.nrrd
{ printf 'NRRD0004\ntype: ushort\ndimension: 3\nsizes: 4 4 4\nencoding: gzip\n\n'; head -c 128 /dev/zero | gzip -c; } > $c/nrrd_fuzzer/ushort-gzip.nrrd
printf 'NRRD0004\ntype: uchar\ndimension: 3\nsizes: 100000 100000 100000\nencoding: raw\n\n\x00' > $c/nrrd_fuzzer/absurd-sizes.nrrd

# Transfer functions: ParaView JSON and Slicer XML.
cat > $c/tf_fuzzer/paraview.json <<'EOF'
[{"ColorSpace": "RGB", "Name": "CT-Bone-PV",
  "RGBPoints": [-16, 0.73, 0.25, 0.30, 641, 0.90, 0.82, 0.56],
  "Points": [-3024, 0, 0.5, 0, -16, 0, 0.49, 0.61, 641, 0.72, 0.5, 0, 3071, 0.71, 0.5, 0]}]
EOF
cat > $c/tf_fuzzer/single.json <<'EOF'
{"Name": "One", "RGBPoints": [0, 1, 0, 0], "Points": [0, 1, 0.5, 0]}
EOF
cat > $c/tf_fuzzer/slicer.xml <<'EOF'
<?xml version="1.0" encoding="utf-8"?>
<MRML>
  <VolumeProperty name="CT-Bone" specularPower="10" scalarOpacity="8 -3024 0 -16.4458 0 641.385 0.715686 3071 0.705882"
    specular="0.2" shade="1" ambient="0.1" diffuse="0.9" interpolation="1"
    colorTransfer="16 -3024 0 0 0 -16.4458 0.729412 0.254902 0.301961 641.385 0.905882 0.815686 0.552941 3071 1 1 1"/>
</MRML>
EOF
echo "make_seeds: $(find $c -type f | wc -l) seeds in $c"
